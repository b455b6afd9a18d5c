#!/usr/bin/env bash
# Retrains c3d's SVAE from a dataset in one command (issue 13):
#
#     bash tools/gcvae/train.sh DATASET OUT [train.py options, e.g. --epochs 30]
#
# and DVAE, on a dataset with motion, given a trained SVAE's folder:
#
#     EVERY=3 bash tools/gcvae/train.sh DATASET OUT --svae assets/models
#
# 1. `c3d model export-data DATASET --every $EVERY` (default 1) registers
#    every garment onto the body graph, and every EVERY-th frame of it
#    (OUT/data.npz);
# 2. tools/gcvae/train.py trains Γ, then SVAE, evaluates on the test split
#    and exports the decoder and encoder to ONNX (OUT/svae_*.onnx,
#    OUT/metrics.json).
# A `dataset generate --static` dataset gives the rows the paper trained
# SVAE on (outfits draped in the rest pose). Python comes from .venv (as
# tools/test.sh installs it: numpy, onnx, onnxruntime, torch, onnxscript)
# unless PYTHON names another; the c3d binary is C3D or a release build.
set -euo pipefail
if [ $# -lt 2 ]; then
    echo "usage: bash tools/gcvae/train.sh DATASET OUT [train.py options]" >&2
    exit 2
fi
dataset=$1
out=$2
shift 2
root="$(cd "$(dirname "$0")/../.." && pwd)"
python="${PYTHON:-$root/.venv/bin/python}"
[ -x "$python" ] || python=python3
c3d="${C3D:-$root/target/release/c3d}"
if [ ! -x "$c3d" ]; then
    (cd "$root" && cargo build --release -p c3d-cli)
fi
mkdir -p "$out"
"$c3d" model export-data "$dataset" --out "$out/data.npz" --every "${EVERY:-1}"
"$python" "$root/tools/gcvae/train.py" "$out/data.npz" "$out" --dataset "$(basename "$dataset")" "$@"
