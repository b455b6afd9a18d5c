"""A c3d dataset read the CLOTH3D way: scipy for info.mat, numpy for the
OBJ and PC16, world positions rebuilt with the rule in formats.md:
world = Rz(zrot) · (pc16[f] + trans[:, f]).

The motions folder holds one AMASS-style .npz (read) and one broken .bvh
(skipped, and named in the manifest).
"""
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import scipy.io

ROOT = Path(__file__).resolve().parents[2]
C3D = os.environ.get("C3D_BIN", str(ROOT / "target" / "debug" / "c3d"))


def read_pc16(path):
    header = np.fromfile(path, dtype=np.uint8, count=32)
    assert header[:12].tobytes() == b"POINTCACHE2\x00"
    points = int(header[16:20].view("<i4")[0])
    samples = int(header[28:32].view("<i4")[0])
    assert path.stat().st_size == 32 + 6 * points * samples
    data = np.fromfile(path, dtype="<f2", offset=32).astype(np.float64)
    return data.reshape(samples, points, 3)


def obj_vertices(path):
    return np.array([line.split()[1:4] for line in open(path) if line.startswith("v ")], dtype=np.float64)


def standing_npz(path):
    n = 121  # 2 s at 60 fps
    poses = np.zeros((n, 156))
    poses[:, 0] = np.pi / 2  # upright
    poses[:, 16 * 3 + 2] = -1.1  # left shoulder down
    poses[:, 17 * 3 + 2] = 1.1  # right shoulder down
    poses[:, 4 * 3] = 0.3 * np.sin(np.linspace(0, np.pi, n))  # a knee bends
    trans = np.stack([np.zeros(n), -np.linspace(0, 0.3, n), np.full(n, 0.95)], axis=1)
    np.savez(path, poses=poses, trans=trans, mocap_framerate=np.array(60.0), betas=np.zeros(16), gender=np.array("female"))


def test_dataset_reads_the_cloth3d_way(tmp_path):
    motions = tmp_path / "motions"
    motions.mkdir()
    standing_npz(motions / "stand.npz")
    (motions / "broken.bvh").write_text("HIERARCHY\nROOT Hips\n{\n  CHANNELS 1 Wobble\n")
    out = tmp_path / "data"
    r = subprocess.run(
        [C3D, "dataset", "generate", "--out", str(out), "--motions", str(motions), "--sequences", "2", "--frames", "3", "--quiet"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    entries = [json.loads(line) for line in open(out / "manifest.jsonl")]
    skipped = [e for e in entries if e["status"] == "skipped"]
    assert [Path(e["file"]).name for e in skipped] == ["broken.bvh"], entries
    assert "unknown channel" in skipped[0]["reason"]
    done = [e for e in entries if e["status"] == "done"]
    assert sorted(e["sample"] for e in done) == ["stand_s0", "stand_s0_v1"], done
    assert len({e["split"] for e in done}) == 1, "one sequence, one split"
    v = subprocess.run([C3D, "dataset", "verify", str(out)], capture_output=True, text=True)
    assert v.returncode == 0, v.stdout

    for e in done:
        d = out / e["split"] / e["sample"]
        info = scipy.io.loadmat(d / "info.mat", struct_as_record=False, squeeze_me=True)
        poses, trans, zrot = info["poses"], info["trans"], float(info["zrot"])
        n = poses.shape[1]
        assert poses.shape == (72, 3) and trans.shape == (3, 3), (poses.shape, trans.shape)
        assert info["shape"].shape == (10,) and info["tightness"].shape == (2,)
        assert int(info["gender"]) in (0, 1)
        assert info["camLoc"].shape == (3,)
        assert info["lights"].type == "sun" and float(info["lights"].data.pwr) > 0
        # The root is upright, as AMASS's first three values say.
        assert np.allclose(poses[:3, 0], [np.pi / 2, 0, 0], atol=1e-5)
        c, s = np.cos(zrot), np.sin(zrot)
        rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        meta = json.loads((d / "info.json").read_text())
        assert meta["sequence"] == "stand" and meta["frames"] == n
        for name in info["outfit"]._fieldnames:
            g = getattr(info["outfit"], name)
            assert g.fabric in ("cotton", "silk", "denim", "leather")
            assert g.texture.type in ("color", "pattern")
            if g.texture.type == "color":
                assert g.texture.data.shape == (3,) and ((0 <= g.texture.data) & (g.texture.data <= 1)).all()
            rest = obj_vertices(d / f"{name}.obj")
            pc = read_pc16(d / f"{name}.pc16")
            assert pc.shape == (n, len(rest), 3)
            assert np.abs(pc).max() < 2.0, "relative to the root, inside f16's safe range"
            for f in range(n):
                world = (rz @ (pc[f] + trans[:, f]).T).T
                # Cloth on a standing body: between the ankles and the head,
                # around the root.
                assert world[:, 2].min() > -0.1 and world[:, 2].max() < 2.2, (name, f)
                centre = (rz @ trans[:, f])[:2]
                assert np.linalg.norm(world[:, :2].mean(axis=0) - centre) < 0.3, (name, f)
            # The rest OBJ is relative to the root and already rotated by zrot:
            # its front (the body faces -Y before zrot) points along Rz·(0,-1).
            forward = rz @ np.array([0.0, -1.0, 0.0])
            spread = rest @ forward
            assert np.abs(rest.mean(axis=0)).max() < 0.6
            assert spread.max() - spread.min() < 0.8
