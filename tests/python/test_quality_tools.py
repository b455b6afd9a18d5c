"""The independent quality tools (tools/quality) against known answers: a
sheet stretched by a known factor, and points inside and outside a closed
cube by winding number, with their depths."""
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools" / "quality"))
import penetration  # noqa: E402
import strain  # noqa: E402


def write_cache(path, frames):
    frames = np.asarray(frames, dtype=np.float32)
    header = b"POINTCACHE2\x00" + np.array([1, frames.shape[1]], "<i4").tobytes() \
        + np.array([0.0, 1.0], "<f4").tobytes() + np.array([frames.shape[0]], "<i4").tobytes()
    dtype = "<f2" if path.suffix == ".pc16" else "<f4"
    path.write_bytes(header + frames.astype(dtype).tobytes())


def write_obj(path, verts, faces):
    lines = [f"v {x} {y} {z}" for x, y, z in verts] + ["f " + " ".join(str(i + 1) for i in f) for f in faces]
    path.write_text("\n".join(lines) + "\n")


def test_strain_of_a_uniformly_stretched_sheet(tmp_path):
    n = 5
    verts = np.array([[x * 0.01, 0.0, z * 0.01] for z in range(n) for x in range(n)])
    faces = [[r * n + c, (r + 1) * n + c, r * n + c + 1] for r in range(n - 1) for c in range(n - 1)] + \
            [[r * n + c + 1, (r + 1) * n + c, (r + 1) * n + c + 1] for r in range(n - 1) for c in range(n - 1)]
    write_obj(tmp_path / "Sheet.obj", verts, faces)
    write_cache(tmp_path / "Sheet.pc2", [verts, verts * 1.1])
    rows = strain.garment_strain(tmp_path / "Sheet.obj", tmp_path / "Sheet.pc2", 1)
    assert np.allclose(rows[0, 1:5], 0, atol=1e-6)
    assert np.allclose(rows[1, 1:5], 0.1, atol=1e-5)
    out = subprocess.run([sys.executable, str(ROOT / "tools/quality/strain.py"), str(tmp_path)],
                         capture_output=True, text=True, check=True).stdout
    assert "Sheet" in out and "10.0" in out, out


def test_winding_number_finds_points_inside_a_cube_and_their_depth():
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    tris = np.array([[q[0], q[1], q[2]] for q in quads] + [[q[0], q[2], q[3]] for q in quads])
    tri = corners[tris]
    points = np.array([[0.5, 0.5, 0.5], [0.9, 0.5, 0.5], [1.5, 0.5, 0.5], [-0.01, 0.5, 0.5]])
    wn = penetration.winding(points, tri)
    assert np.allclose(np.abs(wn), [1, 1, 0, 0], atol=1e-6), wn
    depth = penetration.point_triangle_distance(points[:2], tri)
    assert np.allclose(depth, [0.5, 0.1], atol=1e-9), depth
