#!/usr/bin/env bash
# The five-motion check of issue 11 from the CLI: every garment type on
# walk, run, jump, turn and dance, 60 frames each at the defaults, judged by
# quality.json's independent measure (no vertex deeper than 5 mm inside the
# body by winding number, max edge strain under 100 %). The same 20 runs
# (30 garments) as `every_garment_type_on_five_motions_at_the_defaults` in
# tests/garment.rs: the first female seed at tightness (0, 0) drawing each
# outfit (t-shirt and trousers 5, top and skirt 4, jumpsuit 2, dress 11;
# check with `c3d outfit sample --seed S --gender female --tightness 0,0`).
# The check is chaotic: a single rounding moves a spike to another frame or
# garment, so judge a change on all 30 and on the 6-sample table, not on
# one draw.
#
#   bash tools/quality/five_motions.sh OUT [MOTION:SEED ...]
#   SELF=1 bash tools/quality/five_motions.sh OUT   # as the dataset runs it
#   SIM_ARGS="--steps-per-frame 20" bash tools/quality/five_motions.sh OUT   # other settings
#
# By default the body is judged as posed (its thigh–shin contacts on `run`
# left alone). With SELF=1 each run passes `--solve-self-collisions`, as
# `c3d dataset generate` and the ignored test do, so the check sees the
# body its data is simulated on (its folds smoothed out where garments go).
#
# Builds the release binary, writes OUT/outfit<SEED> and OUT/<motion><seed>
# (each a `c3d simulate` sample), prints one line per garment, and exits 1
# if any fails. About 20 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:?usage: five_motions.sh OUT [MOTION:SEED ...]}
shift
cases=("$@")
if [ ${#cases[@]} -eq 0 ]; then
    for m in walk run jump turn dance; do
        for s in 5 4 2 11; do cases+=("$m:$s"); done
    done
fi
args=()
[ "${SELF:-0}" = 1 ] && args=(--solve-self-collisions)
# (Word-split on purpose: SIM_ARGS holds several flags.)
# shellcheck disable=SC2206
args+=(${SIM_ARGS:-})
cargo build --release -q -p c3d-cli
c3d=target/release/c3d
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
mkdir -p "$out"
for c in "${cases[@]}"; do
    m=${c%%:*} s=${c##*:}
    [ -d "$out/outfit$s" ] || $c3d outfit sample --seed "$s" --gender female --tightness 0,0 --out "$out/outfit$s" >/dev/null
    $c3d simulate --outfit "$out/outfit$s" --motion "$m" --frames 60 --gender female ${args[@]+"${args[@]}"} --out "$out/$m$s" >/dev/null 2>&1 \
        || { echo "$m seed $s: simulate failed (rerun: $c3d simulate --outfit $out/outfit$s --motion $m --frames 60 --gender female ${args[*]:-} --out $out/$m$s)"; continue; }
done
python3 - "$out" "${cases[@]}" <<'PY'
import json, sys
out, cases = sys.argv[1], sys.argv[2:]
failed = total = 0
for c in cases:
    m, s = c.split(":")
    try:
        q = json.load(open(f"{out}/{m}{s}/quality.json"))
    except OSError:
        print(f"{m} seed {s}: no quality.json"); failed += 1; total += 1
        continue
    for k, g in enumerate(q["garments"]):
        strain = max(f["garments"][k]["max_strain"] for f in q["quality"]) * 100
        deepest = max(f["garments"][k]["deepest_inside"] for f in q["quality"]) * 1e3
        bad = strain >= 100 or deepest > 5
        failed += bad; total += 1
        print(f"{m} seed {s} {g['name']}: max strain {strain:.0f} %, deepest {deepest:.1f} mm{'  FAIL' if bad else ''}")
print(f"{failed} of {total} garments fail")
sys.exit(1 if failed else 0)
PY
