#!/usr/bin/env python3
"""Strain table of a whole c3d dataset, per garment type, as issue 11 and the
README report it: numpy over each accepted sample's rest <Garment>.obj and
<Garment>.pc16 (strain.py's arithmetic), every frame.

    python3 tools/quality/table.py DATASET [--first N]

Prints a line per garment of each sample (its worst frame), then a Markdown
row per garment type: the range of the per-frame mean, p99, p99.9 and max
over every frame of every sample, with the median over samples of each
sample's worst frame in brackets, and the edges over 50 % per frame. Last,
the deepest vertex inside the body per garment, from each sample's
quality.json (c3d's winding number against the whole body).
"""
import argparse
import json
from pathlib import Path

import numpy as np

from strain import garment_strain


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dataset")
    ap.add_argument("--first", type=int, default=None, help="only the first N slots' samples")
    a = ap.parse_args()
    root = Path(a.dataset)
    entries = [json.loads(line) for line in open(root / "manifest.jsonl") if line.strip()]
    done = sorted((e for e in entries if e["status"] == "done"), key=lambda e: e["slot"])[: a.first]
    by_kind, every, deepest = {}, [], []
    for e in done:
        d = root / e["split"] / e["sample"]
        q = json.load(open(d / "quality.json"))
        for k, g in enumerate(q["garments"]):
            name = g["name"]
            r = garment_strain(d / f"{name}.obj", d / f"{name}.pc16", 1)
            by_kind.setdefault(name, []).append(r)
            every.append(r)
            deep = max(f["garments"][k]["deepest_inside"] for f in q["quality"])
            deepest.append(deep)
            print(f"{e['sample']:22} {name:9} {g['fabric']['name']:8} mean {100 * r[:, 1].max():5.1f}  "
                  f"p99 {100 * r[:, 2].max():5.1f}  p99.9 {100 * r[:, 3].max():6.1f}  max {100 * r[:, 4].max():7.1f}  "
                  f"deepest {1000 * deep:4.1f} mm")

    def row(name, rs):
        pooled = np.concatenate(rs)
        cell = lambda j: (f"{100 * pooled[:, j].min():.1f}–{100 * pooled[:, j].max():.1f} "
                          f"({100 * np.median([r[:, j].max() for r in rs]):.1f})")
        return (f"| {name} ({len(rs)}) | {cell(1)} | {cell(2)} | {cell(3)} | {cell(4)} | "
                f"{int(pooled[:, 5].min())}–{int(pooled[:, 5].max())} |")

    print("| garment (samples) | mean % | p99 % | p99.9 % | max % | edges > 50 % |")
    print("|---|---|---|---|---|---|")
    for name in sorted(by_kind):
        print(row(name, by_kind[name]))
    print(row("all", every))
    if deepest:
        print(f"deepest inside the body per garment: median {1000 * np.median(deepest):.1f} mm, "
              f"max {1000 * max(deepest):.1f} mm; {sum(x > 0.005 for x in deepest)} of {len(deepest)} deeper than 5 mm")


if __name__ == "__main__":
    main()
