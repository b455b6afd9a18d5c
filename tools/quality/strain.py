#!/usr/bin/env python3
"""Edge strain of a c3d (or CLOTH3D) sample, read the way a user reads it:
numpy over the rest <Garment>.obj and the <Garment>.pc16 (or .pc2) cache,
independent of c3d's own code. Strain s = |edge in frame| / |edge at rest| - 1
over every unique OBJ edge, on every `--every`-th frame.

    python3 tools/quality/strain.py SAMPLE_DIR [--every N] [--json]

Prints, per garment, the per-frame mean, p99, p99.9 and max strain (the
range over the frames read) and the edges over 50 % per frame. PC16 stores
f16, whose rounding alone moves a 1 cm edge's strain by up to a few percent;
CLOTH3D's own figures carry the same rounding.
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np


def read_cache(path):
    h = np.fromfile(path, dtype=np.uint8, count=32)
    if h[:12].tobytes() != b"POINTCACHE2\x00":
        sys.exit(f"error: {path}: not a point cache")
    points, samples = int(h[16:20].view("<i4")[0]), int(h[28:32].view("<i4")[0])
    dtype = "<f2" if path.suffix == ".pc16" else "<f4"
    data = np.fromfile(path, dtype=dtype, offset=32)
    if data.size != points * samples * 3:
        sys.exit(f"error: {path}: {data.size} values for {points} points x {samples} samples")
    return data.reshape(samples, points, 3).astype(np.float64)


def read_obj(path):
    verts, edges = [], set()
    for line in open(path):
        if line.startswith("v "):
            verts.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f "):
            idx = [int(t.split("/")[0]) - 1 for t in line.split()[1:]]
            for a, b in zip(idx, idx[1:] + idx[:1]):
                edges.add((min(a, b), max(a, b)))
    return np.array(verts), np.array(sorted(edges))


def garment_strain(obj, cache, every):
    rest, edges = read_obj(obj)
    frames = read_cache(cache)
    if frames.shape[1] != len(rest):
        sys.exit(f"error: {cache}: {frames.shape[1]} points, {obj} has {len(rest)} vertices")
    l0 = np.linalg.norm(rest[edges[:, 0]] - rest[edges[:, 1]], axis=1)
    keep = l0 > 0
    rows = []
    for f in range(0, len(frames), every):
        p = frames[f]
        s = np.linalg.norm(p[edges[:, 0]] - p[edges[:, 1]], axis=1)[keep] / l0[keep] - 1
        a = np.abs(s)
        rows.append([f, a.mean(), np.percentile(a, 99), np.percentile(a, 99.9), a.max(), int((s > 0.5).sum())])
    return np.array(rows)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("sample")
    ap.add_argument("--every", type=int, default=1)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    d = Path(a.sample)
    out = {}
    for obj in sorted(d.glob("*.obj")):
        cache = next((c for c in [obj.with_suffix(".pc16"), obj.with_suffix(".pc2")] if c.exists()), None)
        if cache is None:
            continue
        r = garment_strain(obj, cache, a.every)
        out[obj.stem] = {k: [float(r[:, j].min()), float(r[:, j].max())] for j, k in
                         [(1, "mean"), (2, "p99"), (3, "p99.9"), (4, "max"), (5, "over50")]}
        out[obj.stem]["frames"] = len(r)
    if a.json:
        print(json.dumps(out, indent=1))
        return
    print(f"{'garment':12} {'mean %':>13} {'p99 %':>13} {'p99.9 %':>13} {'max %':>15} {'edges>50%':>11}")
    for g, v in out.items():
        pct = lambda k: f"{100 * v[k][0]:5.1f}-{100 * v[k][1]:5.1f}"
        print(f"{g:12} {pct('mean'):>13} {pct('p99'):>13} {pct('p99.9'):>13} {pct('max'):>15} "
              f"{int(v['over50'][0]):>5}-{int(v['over50'][1]):<5}")


if __name__ == "__main__":
    main()
