"""c3d's files read with numpy alone, the way CLOTH3D users read them.

The demo sheet's motion is analytic (c3d::demo::WaveSheet), so the values
numpy decodes are checked against the formula, not against c3d's reader.
"""
import os
import subprocess
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
C3D = os.environ.get("C3D_BIN", str(ROOT / "target" / "debug" / "c3d"))


def read_pc(path, dtype):
    header = np.fromfile(path, dtype=np.uint8, count=32)
    assert header[:12].tobytes() == b"POINTCACHE2\x00"
    version, points = header[12:20].view("<i4")
    start, rate = header[20:28].view("<f4")
    samples = header[28:32].view("<i4")[0]
    data = np.fromfile(path, dtype=dtype, offset=32)
    return (version, start, rate), data.reshape(samples, points, 3).astype(np.float64)


def read_obj_vertices(path):
    rows = [line.split()[1:4] for line in open(path) if line.startswith("v ")]
    return np.array(rows, dtype=np.float64)


def test_demo_sheet_matches_its_formula(tmp_path):
    subprocess.run([C3D, "pc16", "demo", str(tmp_path)], check=True, capture_output=True)
    (version, start, rate), frames = read_pc(tmp_path / "Sheet.pc16", "<f2")
    assert (version, start, rate) == (1, 0.0, 1.0)
    rest = read_obj_vertices(tmp_path / "Sheet.obj")
    assert frames.shape == (60, rest.shape[0], 3) == (60, 1681, 3)

    t = np.arange(60)[:, None] / 30.0
    x, y = rest[None, :, 0], rest[None, :, 1]
    z = 0.05 * np.sin(2 * np.pi * (x / 0.5 - 1.0 * t)) * (1.0 + y)
    # f16 keeps |v| <= 0.5 within 2^-12; f32 evaluation adds far less.
    assert np.abs(frames[:, :, 2] - z).max() <= 2.0**-12 + 1e-6
    assert np.abs(frames[:, :, :2] - rest[None, :, :2]).max() <= 2.0**-12


def test_pc2_conversion_is_f32_and_exact(tmp_path):
    subprocess.run([C3D, "pc16", "demo", str(tmp_path)], check=True, capture_output=True)
    pc16, pc2 = tmp_path / "Sheet.pc16", tmp_path / "Sheet.pc2"
    subprocess.run([C3D, "pc16", "convert", str(pc16), str(pc2)], check=True, capture_output=True)
    _, a = read_pc(pc16, "<f2")
    _, b = read_pc(pc2, "<f4")
    assert pc2.stat().st_size == 32 + 12 * 1681 * 60
    assert np.array_equal(a, b)
