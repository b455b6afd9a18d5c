"""SMPL-layout body models and AMASS motions written by numpy, read by c3d.

The files are tiny synthetic ones built here, in the layouts numpy users
produce (float64, C order); no SMPL or AMASS data is involved.
"""
import subprocess
from pathlib import Path

import numpy as np

from test_numpy_reads import C3D, read_obj_vertices

PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21]


def tiny_smpl(path):
    """A 1 m tall 'body' of 6 vertices: a column along Y, skinned to pelvis and spine1."""
    v = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.5, 0], [0.1, 0.5, 0], [0, 1, 0], [0.1, 1, 0]], dtype=np.float64)
    shapedirs = np.zeros((6, 3, 10))
    shapedirs[:, 1, 0] = v[:, 1] * 0.1  # beta1 makes it taller
    reg = np.zeros((24, 6))
    reg[:, 0] = 1.0
    reg[3] = [0, 0, 1, 0, 0, 0]
    weights = np.zeros((6, 24))
    weights[[0, 1], 0] = 1
    weights[[2, 3, 4, 5], 3] = 1
    kintree = np.array([[4294967295] + PARENTS[1:], list(range(24))], dtype=np.int64)
    f = np.array([[0, 1, 2], [1, 3, 2], [2, 3, 4], [3, 5, 4]], dtype=np.int64)
    np.savez(path, v_template=v, shapedirs=shapedirs, J_regressor=reg, weights=weights, kintree_table=kintree, f=f)


def test_user_smpl_model_is_shaped_and_stood_upright(tmp_path):
    model, out = tmp_path / "tiny_smpl.npz", tmp_path / "body.obj"
    tiny_smpl(model)
    subprocess.run([C3D, "body", "--body-model", str(model), "--shape", "2", "--out", str(out)], check=True, capture_output=True)
    v = read_obj_vertices(out)
    assert v.shape == (6, 3)
    # Y-up model, Z-up world: 1 m column scaled by 1 + 0.2, standing on z = 0.
    assert abs(v[:, 2].max() - 1.2) < 1e-4 and abs(v[:, 2].min()) < 1e-6


def test_amass_npz_motion_is_read_and_resampled(tmp_path):
    n = 121  # 1 s at 120 fps
    poses = np.zeros((n, 156))
    poses[:, 0] = np.pi / 2  # upright
    poses[:, 4 * 3] = np.linspace(0, 1.0, n)  # left knee bends
    trans = np.stack([np.zeros(n), -np.linspace(0, 1, n), np.full(n, 0.9)], axis=1)
    path = tmp_path / "walkish.npz"
    np.savez(path, poses=poses, trans=trans, mocap_framerate=np.array(120.0), betas=np.zeros(16), gender=np.array("female"))
    out = subprocess.run([C3D, "motion", "show", str(path)], check=True, capture_output=True, text=True).stdout
    assert "frames    31 at 30 fps (1.00 s)" in out, out
    knee = next(line for line in out.splitlines() if line.startswith("left_knee"))
    assert abs(float(knee.split()[4]) - 1.0) < 1e-3, knee


def test_truncated_npz_is_one_line_error(tmp_path):
    path = tmp_path / "cut.npz"
    tiny_smpl(path)
    path.write_bytes(path.read_bytes()[:200])
    r = subprocess.run([C3D, "body", "--body-model", str(path), "--out", str(tmp_path / "x.obj")], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and str(path) in r.stderr, r.stderr
    assert "panicked" not in r.stderr
