"""`c3d body export-model` writes the open body as an SMPL-layout pickle;
plain pickle and numpy load it, and SMPL's LBS written here in numpy poses
it to the same vertices `c3d body` writes (up to the grounding
translation c3d adds)."""
import json
import pickle
import subprocess

import numpy as np

from test_numpy_reads import C3D, read_obj_vertices


def rodrigues(r):
    angle = np.linalg.norm(r)
    if angle < 1e-12:
        return np.eye(3)
    k = r / angle
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


def lbs(m, betas, theta):
    """SMPL: shape, pose correctives, joints, then linear blend skinning."""
    v = m["v_template"] + m["shapedirs"][:, :, : len(betas)] @ betas
    joints = m["J_regressor"] @ v
    rots = [rodrigues(t) for t in theta]
    features = np.concatenate([(r - np.eye(3)).ravel() for r in rots[1:]])
    v = v + m["posedirs"] @ features
    parents = m["kintree_table"][0]
    world = [None] * 24
    for k in range(24):
        local = np.eye(4)
        local[:3, :3] = rots[k]
        local[:3, 3] = joints[k] - (joints[parents[k]] if k else 0)
        world[k] = local if k == 0 else world[parents[k]] @ local
    skin = np.stack([w - np.pad((w[:3, :3] @ joints[k])[:, None], ((0, 1), (3, 0))) for k, w in enumerate(world)])
    t = np.einsum("vj,jab->vab", m["weights"], skin)
    return np.einsum("vab,vb->va", t[:, :3, :3], v) + t[:, :3, 3]


def test_exported_model_poses_like_c3d_body(tmp_path):
    pkl = tmp_path / "model_f.pkl"
    subprocess.run([C3D, "body", "export-model", "--gender", "female", "--out", str(pkl)], check=True, capture_output=True)
    with open(pkl, "rb") as f:
        m = pickle.load(f)
    assert set(m) >= {"v_template", "shapedirs", "posedirs", "J_regressor", "weights", "kintree_table", "f"}
    v = m["v_template"].shape[0]
    assert m["shapedirs"].shape[:2] == (v, 3) and m["posedirs"].shape == (v, 3, 207)
    assert m["J_regressor"].shape == (24, v) and m["weights"].shape == (v, 24) and m["f"].shape[1] == 3
    assert np.allclose(m["weights"].sum(axis=1), 1, atol=1e-5)

    # One frame of an AMASS-style motion at 30 fps (no resampling), posed
    # by c3d and by the numpy LBS above.
    theta = np.zeros((24, 3))
    theta[0] = [np.pi / 2, 0, 0]  # upright
    theta[16] = [0, 0, -0.7]  # left shoulder down
    theta[17] = [0, 0, 0.7]
    theta[18] = [0, -0.6, 0]  # left elbow
    theta[4] = [0.5, 0, 0]  # left knee
    theta[3] = [0.1, 0.05, 0]  # spine
    poses = np.zeros((3, 156))
    poses[:, :72] = theta.ravel()
    motion = tmp_path / "pose.npz"
    np.savez(motion, poses=poses, trans=np.zeros((3, 3)), mocap_framerate=np.array(30.0), betas=np.zeros(16),
             gender=np.array("female"))
    betas = np.array([1.5, -0.5])
    out = tmp_path / "posed.obj"
    subprocess.run([C3D, "body", "--shape", "1.5,-0.5", "--motion", str(motion), "--frame", "1", "--out", str(out)],
                   check=True, capture_output=True)
    c3d = read_obj_vertices(out)
    ours = lbs(m, betas, theta)
    offset = (c3d - ours).mean(axis=0)
    assert np.abs(c3d - ours - offset).max() < 1e-5, np.abs(c3d - ours - offset).max()
    # The offset is the grounding: a translation only.
    assert np.linalg.norm(offset[:2]) < 1.0


def test_a_dataset_is_made_on_the_users_models(tmp_path):
    """The user's models (here the open body, exported and grown 1.5x, saved
    as SMPL's npz files) make the dataset: info.json names them, and the
    root stands at the grown body's height, above any open body's."""
    models = tmp_path / "models"
    models.mkdir()
    for gender, name in [("female", "SMPL_FEMALE.npz"), ("male", "SMPL_MALE.npz")]:
        pkl = tmp_path / f"{gender}.pkl"
        subprocess.run([C3D, "body", "export-model", "--gender", gender, "--out", str(pkl)], check=True,
                       capture_output=True)
        with open(pkl, "rb") as f:
            m = pickle.load(f)
        m["v_template"] = m["v_template"] * 1.5
        m["shapedirs"] = m["shapedirs"] * 1.5
        m["posedirs"] = m["posedirs"] * 1.5
        m["f"] = m["f"].astype(np.int64)
        np.savez(models / name, **m)
    out = tmp_path / "data"
    r = subprocess.run([C3D, "dataset", "generate", "--out", str(out), "--body-models", str(models), "--sequences", "1",
                        "--frames", "1", "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    (sample,) = [p for p in (out / "train").glob("*")] + [p for p in (out / "test").glob("*")]
    info = json.loads((sample / "info.json").read_text())
    assert info["body_model"] in ("SMPL_FEMALE.npz", "SMPL_MALE.npz"), info["body_model"]
    assert info["body_model"] == ("SMPL_MALE.npz" if info["gender"] == 1 else "SMPL_FEMALE.npz")
    # The open bodies' roots stand 0.75-1.0 m up; 1.5x grown, above 1.1 m.
    assert info["trans"][0][2] > 1.1, info["trans"][0]
    # A model file that is not one: a one-line error naming it.
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "SMPL_FEMALE.npz").write_bytes(b"not a zip")
    (bad / "SMPL_MALE.npz").write_bytes(b"not a zip")
    r = subprocess.run([C3D, "dataset", "generate", "--out", str(tmp_path / "x"), "--body-models", str(bad),
                        "--sequences", "1", "--frames", "1", "--quiet"], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "SMPL_FEMALE.npz" in r.stderr, r.stderr
