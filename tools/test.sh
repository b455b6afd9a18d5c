#!/usr/bin/env bash
# Installs what the tests need, then runs every test of the workspace.
# Usage: bash tools/test.sh        (from the repository root; no input needed)
set -euo pipefail
cd "$(dirname "$0")/.."

# Mesa's lavapipe: a software Vulkan device, so GPU tests run without a GPU.
if [ ! -e /usr/share/vulkan/icd.d/lvp_icd.x86_64.json ] || ! ldconfig -p | grep -q libvulkan.so.1; then
    sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    export DEBIAN_FRONTEND=noninteractive
    $sudo apt-get update -qq
    $sudo apt-get install -y -qq --no-install-recommends mesa-vulkan-drivers libvulkan1 </dev/null
fi
# ffmpeg: `c3d render` pipes frames to it for the videos, and the tests
# extract frames with it as CLOTH3D's kit does.
if ! command -v ffmpeg >/dev/null 2>&1; then
    sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    export DEBIAN_FRONTEND=noninteractive
    $sudo apt-get update -qq
    $sudo apt-get install -y -qq --no-install-recommends ffmpeg </dev/null
fi
# Silences a harmless Vulkan loader warning.
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"

# The Python side: numpy readers for the Python checks, and onnx with
# onnxruntime, whose wheel also carries the ONNX Runtime library that
# c3d-model loads at run time (Rust's tests run it through ORT_DYLIB_PATH).
# PyTorch (with onnxscript, its ONNX exporter) trains the GCVAE
# (tools/gcvae/); the tests run a few epochs of it on a tiny graph. PyPI's
# Linux wheel is the CUDA build (about 3 GB with its nvidia-* wheels; the
# CPU-only index is not reachable from here); it runs on the CPU when no
# GPU is present.
[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/pip install --quiet --disable-pip-version-check numpy pytest scipy pillow onnx onnxruntime==1.32.0 \
    torch==2.16.0 onnxscript==0.7.2
ORT_DYLIB_PATH="${ORT_DYLIB_PATH:-$(ls "$PWD"/.venv/lib/python3*/site-packages/onnxruntime/capi/libonnxruntime.so.1.32.0)}"
export ORT_DYLIB_PATH

# Style and lints, where the toolchain has them (rustup's default profile does).
if cargo fmt --version >/dev/null 2>&1; then cargo fmt --all --check; else echo "rustfmt missing: skipped"; fi
if cargo clippy --version >/dev/null 2>&1; then
    cargo clippy --workspace --all-targets --locked -- -D warnings
else
    echo "clippy missing: skipped"
fi
cargo build --workspace --all-targets --locked
echo "== GPU adapter used by the tests"
"${CARGO_TARGET_DIR:-target}/debug/c3d" device
cargo test --workspace --all-targets --locked
cargo test --workspace --doc --locked

# Independent readers: numpy decodes c3d's files as CLOTH3D users do.
echo "== Python checks (numpy, onnx, onnxruntime, PyTorch)"
.venv/bin/python -m pytest -q tests/python
