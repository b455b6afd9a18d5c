"""Render an OBJ to a PNG (front and side orthographic views), numpy only.

A development aid for looking at bodies and garments without Blender:
    python tools/preview/render_obj.py body.obj body.png [--up z|y]
Triangles are rasterised with a z-buffer and shaded by their normal.
"""
import argparse
import struct
import zlib

import numpy as np


def read_obj(path):
    v, f = [], []
    for line in open(path):
        t = line.split()
        if not t:
            continue
        if t[0] == "v":
            v.append([float(x) for x in t[1:4]])
        elif t[0] == "f":
            idx = [int(c.split("/")[0]) for c in t[1:]]
            idx = [i - 1 if i > 0 else len(v) + i for i in idx]
            for k in range(1, len(idx) - 1):
                f.append([idx[0], idx[k], idx[k + 1]])
    return np.array(v), np.array(f)


def raster(v2, depth, f, shade, size):
    img = np.full((size, size), 255.0)
    zbuf = np.full((size, size), -np.inf)
    for tri, s in zip(f, shade):
        p = v2[tri]
        lo = np.floor(p.min(axis=0)).astype(int).clip(0, size - 1)
        hi = np.ceil(p.max(axis=0)).astype(int).clip(0, size - 1)
        xs, ys = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1))
        (x0, y0), (x1, y1), (x2, y2) = p
        den = (y1 - y2) * (x0 - x2) + (x2 - x1) * (y0 - y2)
        if abs(den) < 1e-12:
            continue
        a = ((y1 - y2) * (xs - x2) + (x2 - x1) * (ys - y2)) / den
        b = ((y2 - y0) * (xs - x2) + (x0 - x2) * (ys - y2)) / den
        c = 1 - a - b
        inside = (a >= 0) & (b >= 0) & (c >= 0)
        z = a * depth[tri[0]] + b * depth[tri[1]] + c * depth[tri[2]]
        ys_i, xs_i, z_i = ys[inside], xs[inside], z[inside]
        closer = z_i > zbuf[ys_i, xs_i]
        zbuf[ys_i[closer], xs_i[closer]] = z_i[closer]
        img[ys_i[closer], xs_i[closer]] = s
    return img


def write_png(path, gray):
    h, w = gray.shape
    raw = b"".join(b"\x00" + bytes(row) for row in gray.astype(np.uint8))
    chunk = lambda tag, data: struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
    open(path, "wb").write(png)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("obj")
    ap.add_argument("png")
    ap.add_argument("--up", default="z", choices=["y", "z"])
    ap.add_argument("--size", type=int, default=400)
    a = ap.parse_args()
    v, f = read_obj(a.obj)
    if a.up == "y":  # to Z-up, facing -Y
        v = np.stack([v[:, 0], -v[:, 2], v[:, 1]], axis=1)
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-12
    centre, extent = (v.max(0) + v.min(0)) / 2, (v.max(0) - v.min(0)).max() * 1.05
    views = []
    for right, toward in ((np.array([1.0, 0, 0]), np.array([0, -1.0, 0])), (np.array([0, -1.0, 0]), np.array([-1.0, 0, 0]))):
        px = ((v - centre) @ right / extent + 0.5) * a.size
        py = (0.5 - (v[:, 2] - centre[2]) / extent) * a.size
        light = toward + np.array([0.3, 0.0, 0.5])
        shade = 40 + 200 * np.clip(n @ (light / np.linalg.norm(light)), 0, 1)
        views.append(raster(np.stack([px, py], 1), v @ toward, f, shade, a.size))
    write_png(a.png, np.concatenate(views, axis=1))


if __name__ == "__main__":
    main()
