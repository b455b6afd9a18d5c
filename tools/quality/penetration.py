#!/usr/bin/env python3
"""Garment vertices inside the body, by the generalized winding number of
the whole posed body mesh (Body.obj topology, Body.pc16 frames), with no use
of c3d's own contact candidates: a point is inside where the winding number's
magnitude exceeds 0.5 (either orientation). Depth is the distance from the
point to the body surface. It is brute force: about a minute per frame for
10k garment vertices against the 26k-triangle body on 2 cores, so it is for
spot checks, not for every frame of a dataset.

    python3 tools/quality/penetration.py SAMPLE_DIR [--every N] [--frames a,b,c]

Prints per garment and frame the count inside, the deepest (mm) and how many
are deeper than 5 mm.
"""
import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from strain import read_cache  # noqa: E402


def read_faces(path):
    faces = []
    for line in open(path):
        if line.startswith("f "):
            idx = [int(t.split("/")[0]) - 1 for t in line.split()[1:]]
            faces.extend([idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1))
    return np.array(faces)


def winding(points, tri, chunk=128):
    """Generalized winding number of each point w.r.t. triangles (T, 3, 3)."""
    out = np.empty(len(points))
    for s in range(0, len(points), chunk):
        q = points[s:s + chunk, None, None, :]
        v = tri[None] - q  # (P, T, 3, 3)
        a, b, c = v[:, :, 0], v[:, :, 1], v[:, :, 2]
        la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
        det = np.einsum("ptk,ptk->pt", a, np.cross(b, c))
        den = la * lb * lc + np.einsum("ptk,ptk->pt", a, b) * lc + np.einsum("ptk,ptk->pt", b, c) * la \
            + np.einsum("ptk,ptk->pt", c, a) * lb
        out[s:s + chunk] = (2 * np.arctan2(det, den)).sum(axis=1) / (4 * np.pi)
    return out


def segment_distance(q, x, y):
    """Distance from points q (P, 1, 3) to segments x-y (1, T, 3): (P, T)."""
    e = y - x
    t = np.einsum("ptk,ptk->pt", q - x, e) / np.maximum(np.einsum("ptk,ptk->pt", e, e), 1e-30)
    return np.linalg.norm(q - (x + np.clip(t, 0, 1)[..., None] * e), axis=-1)


def point_triangle_distance(p, tri):
    """Distance from each point (P, 3) to the nearest of triangles (T, 3, 3), brute force."""
    best = np.full(len(p), np.inf)
    for t in range(0, len(tri), 4096):
        a, b, c = (tri[t:t + 4096, k][None] for k in range(3))
        q = p[:, None]
        ab, ac, aq = b - a, c - a, q - a
        # Exact: the distance to the plane where the projection falls inside
        # the triangle (barycentrics), else the nearest of its three edges.
        n = np.cross(ab, ac)
        nn = np.maximum(np.einsum("ptk,ptk->pt", n, n), 1e-30)
        dplane = np.abs(np.einsum("ptk,ptk->pt", aq, n)) / np.sqrt(nn)
        u = np.einsum("ptk,ptk->pt", np.cross(aq, ac), n) / nn
        w = np.einsum("ptk,ptk->pt", np.cross(ab, aq), n) / nn
        # A degenerate triangle (zero area; the self-collision solve can
        # crush one) has no plane: only its edges count.
        inside = (u >= 0) & (w >= 0) & (u + w <= 1) & (nn > 1e-20)
        d = np.where(inside, dplane, np.inf)
        for x, y in ((a, b), (b, c), (c, a)):
            d = np.minimum(d, segment_distance(q, x, y))
        best = np.minimum(best, d.min(axis=1))
    return best


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("sample")
    ap.add_argument("--every", type=int, default=10)
    ap.add_argument("--frames", default=None)
    a = ap.parse_args()
    d = Path(a.sample)
    faces = read_faces(d / "Body.obj")
    body = read_cache(d / "Body.pc16")
    frames = [int(f) for f in a.frames.split(",")] if a.frames else list(range(0, len(body), a.every))
    print(f"{'garment':10} {'frame':>5} {'inside':>7} {'>5mm':>6} {'deepest mm':>11}")
    for obj in sorted(d.glob("*.obj")):
        if obj.stem == "Body" or not obj.with_suffix(".pc16").exists():
            continue
        cloth = read_cache(obj.with_suffix(".pc16"))
        for f in frames:
            tri = body[f][faces]
            wn = winding(cloth[f], tri)
            ins = np.nonzero(np.abs(wn) > 0.5)[0]
            depth = point_triangle_distance(cloth[f][ins], tri) if len(ins) else np.zeros(0)
            print(f"{obj.stem:10} {f:5d} {len(ins):7d} {(depth > 0.005).sum():6d} {1000 * depth.max(initial=0):11.1f}")


if __name__ == "__main__":
    main()
