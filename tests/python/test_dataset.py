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


def obj_uvs(path):
    """The OBJ's texture coordinates and, per face, the vt index of each corner."""
    lines = open(path).read().splitlines()
    uvs = np.array([l.split()[1:3] for l in lines if l.startswith("vt ")], dtype=np.float64)
    corners = [[int(c.split("/")[1]) - 1 for c in l.split()[1:]] for l in lines if l.startswith("f ")]
    return uvs, corners


def obj_faces(path):
    return [[int(c.split("/")[0]) - 1 for c in l.split()[1:]] for l in open(path) if l.startswith("f ")]


def projected_area(corners):
    """The area in px² of a triangle given by its three projected corners."""
    (a, b, c) = corners
    return 0.5 * abs((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))


def camera_pixels(cam_loc, points):
    """The kit's camera: P = K [R | -R camLoc], R taking world (x, y, z) to
    camera (y, -z, -x); 640 x 480, a 50 mm lens on a 36 mm sensor."""
    f = 50.0 / 36.0 * 640
    k = np.array([[f, 0, 320], [0, f, 240], [0, 0, 1]])
    r = np.array([[0, 1, 0], [0, 0, -1], [-1, 0, 0]], dtype=np.float64)
    p = k @ np.hstack([r, -(r @ cam_loc)[:, None]])
    h = p @ np.vstack([points.T, np.ones(len(points))])
    assert (h[2] > 0).all(), "everything in front of the camera"
    return (h[:2] / h[2]).T


def png_pixels(path):
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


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
        # CLOTH3D's conventions: an integer gender, zrot in (-pi, pi], and a
        # camLoc on +X at the body's height, where the kit's camera sees it.
        assert isinstance(info["gender"], (int, np.integer)) and int(info["gender"]) in (0, 1), type(info["gender"])
        assert -np.pi < zrot <= np.pi
        cam = info["camLoc"]
        assert cam.shape == (3,) and cam[0] >= 4.3 and cam[2] == 1.0, cam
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
            else:
                assert "data" not in g.texture._fieldnames
                # The kit colours vertices from <Garment>.png through the UVs.
                image = png_pixels(d / f"{name}.png")
                uvs, corners = obj_uvs(d / f"{name}.obj")
                h, w, _ = image.shape
                rows = ((1 - uvs[:, 1]) * (h - 1)).round().astype(int)
                cols = (uvs[:, 0] * (w - 1)).round().astype(int)
                assert len(np.unique(image[rows, cols].reshape(-1, 3), axis=0)) == 2, "both colours of the print"
            uvs, corners = obj_uvs(d / f"{name}.obj")
            assert ((0 <= uvs) & (uvs <= 1)).all() and all(len(c) == 3 for c in corners)
            assert max(max(c) for c in corners) < len(uvs)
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
                px = camera_pixels(cam, np.vstack([world, rz @ trans[:, f]]))
                assert ((px >= 0) & (px < [640, 480])).all(), (name, f, px.min(axis=0), px.max(axis=0))
            # The rest OBJ is in the PC16's frame (relative to the root, not
            # rotated by zrot), and this motion stands facing -Y: frame 0 is
            # the rest garment, barely moved sideways. It may have settled
            # lower: the rest garment is made for β + γ, and a loose one (a
            # negative γ: up to 12 cm taller and wider) hangs lower on β
            # after the shape transition (this draw's loose jumpsuit: 10 cm).
            # A garment in another frame is off by the root's height, 0.8 m.
            assert np.abs(rest.mean(axis=0)).max() < 0.6
            shift = rest.mean(axis=0) - pc[0].mean(axis=0)
            assert np.linalg.norm(shift[:2]) < 0.05 and abs(shift[2]) < 0.2, shift
            a, b = rest[:, :2] - rest[:, :2].mean(axis=0), pc[0, :, :2] - pc[0, :, :2].mean(axis=0)
            turn = np.arctan2((a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum(), (a * b).sum())
            assert abs(turn) < np.radians(10), np.degrees(turn)
            # Its width runs along x and its depth along y, as in real samples.
            extent = rest.max(axis=0) - rest.min(axis=0)
            assert extent[0] > extent[1], extent

        # The renders from camLoc: projected with P = K [R | -R camLoc] in
        # numpy, the root joint and every garment vertex land inside the
        # frame on pixels the segmentation marks as the person (a vertex at
        # the back is hidden by the body, not off it; one on a silhouette
        # may round a pixel out, so its 3 x 3 neighbourhood is read).
        rendered = tmp_path / "render" / e["sample"]
        r = subprocess.run(
            [C3D, "render", str(d), "--no-video", "--modes", "segm,depth", "--out", str(rendered)],
            capture_output=True,
            text=True,
        )
        assert r.returncode == 0, r.stderr
        from PIL import Image

        names = list(info["outfit"]._fieldnames)
        faces = {name: obj_faces(d / f"{name}.obj") for name in names}
        for f in range(n):
            segm = np.asarray(Image.open(rendered / "segm" / f"{f + 1:04}.png"))
            assert segm.shape == (480, 640) and set(np.unique(segm)) == set(range(len(names) + 2)), np.unique(segm)
            depth = np.asarray(Image.open(rendered / "depth" / f"{f + 1:04}.png")).astype(np.float64)
            assert ((depth > 0) == (segm > 0)).all(), "depth where the person is, 0 elsewhere"
            root = camera_pixels(cam, (rz @ trans[:, f])[None, :])[0]
            assert segm[int(root[1]), int(root[0])] > 0, ("the root joint's pixel", root)
            for k, name in enumerate(names):
                world = (rz @ (read_pc16(d / f"{name}.pc16")[f] + trans[:, f]).T).T
                q = camera_pixels(cam, world)
                px = np.floor(q).astype(int)
                near = np.zeros(len(px), dtype=bool)
                for du in (-1, 0, 1):
                    for dv in (-1, 0, 1):
                        u, v = np.clip(px[:, 0] + du, 0, 639), np.clip(px[:, 1] + dv, 0, 479)
                        near |= segm[v, u] > 0
                # The rasteriser lights a pixel whose centre a triangle
                # covers, so a rim seen edge-on (the collar of the open front
                # on frame 1 of this test's loose T-shirt: its two triangles project to
                # 0.03 px²) may reach a few pixels past the lit silhouette.
                # A vertex off the person must be on such slivers only.
                off = np.nonzero(~near)[0]
                assert len(off) <= max(1, len(px) // 1000), (name, f, len(off))
                if len(off):
                    lit = np.argwhere(segm > 0)[:, ::-1] + 0.5
                    for i in off:
                        assert np.hypot(*(lit - q[i]).T).min() < 4, (name, f, i, "over 4 px off the person")
                        fan = [c for c in faces[name] if i in c]
                        assert fan and all(projected_area(q[c]) < 0.5 for c in fan), (name, f, i, "off the person on a lit triangle")
                # The garment's own label covers some of its vertices' pixels.
                assert (segm[px[:, 1], px[:, 0]] == k + 2).mean() > 0.2, (name, f)
                # Depth in mm along the view axis: the surface at a vertex's
                # pixel is never behind it, and lies at it for the vertices
                # in view (a quarter to a half: the front, less what covers it).
                along = (cam[0] - world[:, 0]) * 1000.0
                at = depth[px[:, 1], px[:, 0]]
                nearest = np.full(len(px), np.inf)
                for du in (-1, 0, 1):
                    for dv in (-1, 0, 1):
                        u, v = np.clip(px[:, 0] + du, 0, 639), np.clip(px[:, 1] + dv, 0, 479)
                        nearest = np.minimum(nearest, np.where(depth[v, u] > 0, depth[v, u], np.inf))
                assert (nearest <= along + 15).mean() > 0.999, (name, f, (nearest > along + 15).sum())
                assert (np.abs(at - along) < 10).mean() > 0.2, (name, f)

    # The GCVAE's training arrays, read with numpy: each static row's
    # offsets, added to its body, land on that garment's rest OBJ, and the
    # OBJ's vertices lie near the points rebuilt from them.
    from scipy.spatial import cKDTree

    npz = tmp_path / "training.npz"
    r = subprocess.run([C3D, "model", "export-data", str(out), "--out", str(npz)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    t = np.load(npz)
    names = sorted((e["split"], e["sample"]) for e in done)
    rows = 0
    for k, (split, sample) in enumerate(names):
        info = scipy.io.loadmat(out / split / sample / "info.mat", struct_as_record=False, squeeze_me=True)
        for name in info["outfit"]._fieldnames:
            assert t["sample"][rows] == k and t["split"][rows] == (split == "test")
            m = t["mask"][rows].astype(bool)
            rebuilt = (t["body"][rows] + t["offsets"][rows])[m]
            rest = obj_vertices(out / split / sample / f"{name}.obj")
            assert m.sum() > 300
            to_garment = cKDTree(rest).query(rebuilt)[0]
            assert np.median(to_garment) < 0.01, (name, np.median(to_garment))
            if name not in ("Skirt", "Dress"):
                to_rebuilt = cKDTree(rebuilt).query(rest)[0]
                assert np.median(to_rebuilt) < 0.015, (name, np.median(to_rebuilt))
            assert np.allclose(t["shape"][rows], info["shape"]) and t["gender"][rows] == int(info["gender"])
            rows += 1
    assert rows == len(t["garment"]) and t["offsets"].shape == (rows, len(t["graph_vertices"]), 3)
    # The pooling hierarchy: each coarse node's row lists only its own
    # members, and the last level has one node per segment.
    for level in range(5):
        pool, unpool = t[f"level{level}_pool"], t[f"level{level}_unpool"]
        assert (unpool[pool] == np.arange(len(pool))[:, None]).all()
        assert len(np.unique(pool)) == len(unpool), "every node pools somewhere"
        seg = t[f"level{level}_segment"]
        assert (seg[pool] == t[f"level{level + 1}_segment"][:, None]).all(), "no pooling across segments"
    assert len(t["level5_segment"]) == 21 and sorted(t["level5_segment"]) == list(range(21))
