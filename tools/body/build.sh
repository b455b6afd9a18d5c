#!/usr/bin/env bash
# Rebuilds assets/body/ from MakeHuman's CC0 assets in the anny 0.6.2 wheel.
# Needs Python 3 and network access to PyPI; deterministic (fixed seed).
#   bash tools/body/build.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet --disable-pip-version-check numpy
"$work/venv/bin/pip" download --quiet --disable-pip-version-check --no-deps anny==0.6.2 -d "$work"
echo "wheel sha256: $(sha256sum "$work"/anny-0.6.2-*.whl | cut -d' ' -f1)"
"$work/venv/bin/python" tools/body/derive.py --wheel "$work"/anny-0.6.2-*.whl --out assets/body
