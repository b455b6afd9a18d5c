#!/usr/bin/env bash
# Builds and runs the solver benches on a real GPU through Vulkan and writes
# the results to $OUT (for sessions lent a GPU machine). Needs the NVIDIA
# Vulkan driver there; Mesa's lavapipe is only a fallback.
#   OUT=/tmp/out bash scripts/gpu-bench.sh
set -euo pipefail
cd "$(dirname "$0")/.."
out="${OUT:?set OUT to a folder for the results}"
mkdir -p "$out"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}" WGPU_BACKEND=vulkan
cargo build --release --locked -p c3d-cli 2>&1 | tail -n 3
./target/release/c3d device | tee "$out/device.txt"
# The GPU must be a real one: refuse to report lavapipe figures as GPU figures.
if grep -q "type Cpu" "$out/device.txt"; then
    echo "no real GPU adapter (got a CPU one); results would not be GPU figures" >&2
    exit 1
fi
cargo bench --locked --bench solver -- --noplot 2>&1 | tee "$out/solver-bench.txt"
# The end-to-end figure: a 20k-vertex skirt on a 300-frame walk.
/usr/bin/time -v ./target/release/c3d simulate --fabric denim --skirt-spacing 0.005 --out "$out/sample" \
    > "$out/simulate.txt" 2>&1 || true
rm -rf "$out/sample"
grep -E "simulated|quality|Elapsed" "$out/simulate.txt" || true
