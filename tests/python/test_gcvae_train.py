"""Smoke test of tools/gcvae/train.py (issue 13): a few epochs of SVAE on a
tiny synthetic graph with the arrays `c3d model export-data` writes, then
the ONNX export, checked against PyTorch and for its operators."""
import json
import pathlib
import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch")
onnx = pytest.importorskip("onnx")
ort = pytest.importorskip("onnxruntime")

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools" / "gcvae"))
import train  # noqa: E402


def grid_levels(side):
    """A side x side grid halved in each direction per level down to 2 x 2,
    then one node per segment (left and right half)."""
    levels = []
    s = side
    while s >= 2:
        idx = np.arange(s * s).reshape(s, s)
        edges = [(idx[y, x], idx[y, x + 1]) for y in range(s) for x in range(s - 1)]
        edges += [(idx[y, x], idx[y + 1, x]) for y in range(s - 1) for x in range(s)]
        edges += [(idx[y, x], idx[y + 1, x + 1]) for y in range(s - 1) for x in range(s - 1)]
        segment = (np.arange(s * s) % s >= s // 2).astype(np.int64)
        levels.append((s, np.array(edges, np.int64), segment))
        s //= 2
    out = {}
    for level, (s, edges, segment) in enumerate(levels):
        out[f"level{level}_edges"] = edges
        out[f"level{level}_segment"] = segment
    # The last level: one node per segment.
    last = len(levels)
    out[f"level{last}_edges"] = np.array([[0, 1]], np.int64)
    out[f"level{last}_segment"] = np.array([0, 1], np.int64)
    for level, (s, _, segment) in enumerate(levels):
        if level + 1 < len(levels):
            c = s // 2
            unpool = np.array([(y // 2) * c + x // 2 for y in range(s) for x in range(s)], np.int64)
        else:
            unpool = segment.copy()
        members = [np.flatnonzero(unpool == k) for k in range(unpool.max() + 1)]
        width = max(len(m) for m in members)
        pool = np.array([np.concatenate([m, np.full(width - len(m), m[0])]) for m in members], np.int64)
        out[f"level{level}_unpool"] = unpool
        out[f"level{level}_pool"] = pool
    side_faces = []
    idx = np.arange(side * side).reshape(side, side)
    for y in range(side - 1):
        for x in range(side - 1):
            side_faces.append((idx[y, x], idx[y, x + 1], idx[y + 1, x + 1]))
            side_faces.append((idx[y, x], idx[y + 1, x + 1], idx[y + 1, x]))
    out["graph_faces"] = np.array(side_faces, np.int64)
    # A second topology, as the skirt topology is to the body's: the grid's
    # first and last columns joined (a tube), carried up the levels through
    # the same pooling.
    idx = np.arange(side * side).reshape(side, side)
    wrap = [(idx[y, 0], idx[y, side - 1]) for y in range(side)]
    edges = np.concatenate([out["level0_edges"], np.array(wrap, np.int64)])
    for level in range(last + 1):
        out[f"level{level}_skirt_edges"] = edges
        if level < last:
            up = out[f"level{level}_unpool"][edges]
            edges = np.unique(np.sort(up[up[:, 0] != up[:, 1]], axis=1), axis=0)
    out["skirt_faces"] = np.concatenate([out["graph_faces"], [(idx[y, 0], idx[y, side - 1], idx[y + 1, side - 1])
                                                              for y in range(side - 1)]])
    return out


def fixture(tmp_path, rows=12, side=8):
    rng = np.random.default_rng(3)
    data = grid_levels(side)
    n = side * side
    xy = np.stack(np.meshgrid(np.arange(side), np.arange(side)), axis=-1).reshape(-1, 2) * 0.05
    body = np.concatenate([xy, np.zeros((n, 1))], axis=1)[None].repeat(rows, 0).astype(np.float32)
    shape = rng.normal(size=(rows, 10)).astype(np.float32)
    tight = rng.uniform(-1.5, 0.5, size=(rows, 2)).astype(np.float32)
    # A garment lifts the grid along +z by an amount its tightness sets,
    # over a half that its type chooses.
    garment = np.arange(rows) % 2
    mask = np.zeros((rows, n), np.uint8)
    for r in range(rows):
        mask[r] = (xy[:, 0] < 0.2) if garment[r] == 0 else (xy[:, 0] >= 0.15)
    offsets = np.zeros((rows, n, 3), np.float32)
    offsets[..., 2] = mask * (0.02 - 0.005 * tight[:, :1])
    data.update(offsets=offsets, mask=mask, body=body, shape=shape, gender=(np.arange(rows) % 3 == 0).astype(np.int64),
                tightness=tight, garment=garment, split=(np.arange(rows) >= rows - 3).astype(np.int64),
                sample=np.arange(rows) // 2, topology=(garment == 1).astype(np.int64))
    path = tmp_path / "data.npz"
    np.savez(path, **data)
    return path


def test_svae_trains_a_few_epochs_and_exports_onnx_that_matches_torch(tmp_path):
    out = tmp_path / "model"
    metrics = train.main([str(fixture(tmp_path)), str(out), "--epochs", "12", "--batch", "3", "--threads", "1",
                          "--base", "8", "--gamma-steps", "50"])
    # It learns: the offsets' loss falls over the epochs.
    first = json.loads((out / "metrics.json").read_text())
    assert first["rows"] == "static" and first["train_rows"] == 9 and first["test_rows"] == 3
    assert first["samples"] == 6
    assert metrics["levels"] == [64, 16, 4, 2]
    for name in ("svae_decoder.onnx", "svae_encoder.onnx", "svae_decoder.json"):
        assert (out / name).exists(), name
    for name in ("svae_decoder.onnx", "svae_encoder.onnx"):
        ops = {n.op_type for n in onnx.load(str(out / name)).graph.node}
        assert "ScatterElements" not in ops and "ScatterND" not in ops and ops <= train.ALLOWED_OPS, ops
        assert {"Gather", "ReduceSum"} <= ops, ops
    assert "ReduceMax" in {n.op_type for n in onnx.load(str(out / "svae_encoder.onnx")).graph.node}
    # The stored reference is onnxruntime's output on the stored input.
    ref = json.loads((out / "svae_decoder.json").read_text())
    session = ort.InferenceSession(str(out / "svae_decoder.onnx"), providers=["CPUExecutionProvider"])
    z = np.array(ref["z"]["data"], np.float32).reshape(ref["z"]["shape"])
    cvar = np.array(ref["cvar"]["data"], np.float32).reshape(ref["cvar"]["shape"])
    assert ref["topology"]["data"] == [1.0]
    offsets, mask = session.run(["offsets", "mask"], {"z": z, "cvar": cvar, "topology": np.ones((1, 1), np.float32)})
    assert offsets.shape == (1, 64, 3) and mask.shape == (1, 64)
    assert np.abs(offsets.ravel() - np.array(ref["offsets"]["data"])).max() < 1e-7
    # The topology input picks the neighbours: the joined columns change
    # what the decoder makes there.
    body_offsets, _ = session.run(["offsets", "mask"], {"z": z, "cvar": cvar, "topology": np.zeros((1, 1), np.float32)})
    assert np.abs(body_offsets - offsets).max() > 1e-6
    assert ((mask >= 0) & (mask <= 1)).all()
    assert metrics["onnx_vs_torch_max_abs"]["offsets"] < 1e-7 and metrics["onnx_vs_torch_max_abs"]["mask"] < 1e-6
    hist = metrics["last_epoch"]
    assert hist["offsets"] < 1.0, hist
    test = metrics["test"]["all"]
    assert test["rows"] == 3 and 0 <= test["mask_iou"] <= 1 and test["surface_mm"] >= 0


def test_training_loss_falls(tmp_path):
    data = fixture(tmp_path)
    short = train.main([str(data), str(tmp_path / "a"), "--epochs", "1", "--batch", "3", "--threads", "1",
                        "--base", "8", "--gamma-steps", "10"])
    long = train.main([str(data), str(tmp_path / "b"), "--epochs", "25", "--batch", "3", "--threads", "1",
                       "--base", "8", "--gamma-steps", "10"])
    assert long["last_epoch"]["offsets"] < 0.7 * short["last_epoch"]["offsets"], (short["last_epoch"], long["last_epoch"])
    assert long["last_epoch"]["mask"] < short["last_epoch"]["mask"]


def dynamic_fixture(tmp_path, frames=4):
    """The static fixture plus dynamic rows: each static garment over
    `frames` frames, lifted further by an amount the clip's last pose sets,
    so DVAE can only fit it through its condition."""
    path = fixture(tmp_path)
    data = dict(np.load(path))
    rows = len(data["offsets"])
    rng = np.random.default_rng(5)
    static = np.repeat(np.arange(rows), frames)
    clip = rng.normal(scale=0.5, size=(len(static), 4, 72)).astype(np.float32)
    lift = 0.01 * np.tanh(clip[:, 3, 3])[:, None]
    offsets = data["offsets"][static].copy()
    offsets[..., 2] += data["mask"][static] * lift
    data.update(frame_offsets=offsets, frame_mask=data["mask"][static], frame_body=data["body"][static],
                frame_pose=clip[:, 3], frame_clip_pose=clip, frame_static=static,
                frame_index=np.tile(np.arange(frames), rows))
    np.savez(path, **data)
    return path


def test_dvae_trains_on_the_frames_with_svae_codes_and_exports_onnx(tmp_path):
    data = dynamic_fixture(tmp_path)
    svae = tmp_path / "svae"
    train.main([str(data), str(svae), "--epochs", "3", "--batch", "3", "--threads", "1", "--base", "8",
                "--gamma-steps", "10"])
    out = tmp_path / "dvae"
    short = train.main([str(data), str(tmp_path / "dvae1"), "--svae", str(svae), "--epochs", "1", "--batch", "4",
                        "--threads", "1", "--base", "8", "--gamma-steps", "50"])
    metrics = train.main([str(data), str(out), "--svae", str(svae), "--epochs", "15", "--batch", "4",
                          "--threads", "1", "--base", "8", "--gamma-steps", "50"])
    assert metrics["model"] == "DVAE" and metrics["train_rows"] == 36 and metrics["test_rows"] == 12
    for name in ("dvae_decoder.onnx", "dvae_encoder.onnx", "dvae_decoder.json", "dvae_metrics.json",
                 "dvae_model_card.md"):
        assert (out / name).exists(), name
    assert not (out / "metrics.json").exists()
    for name in ("dvae_decoder.onnx", "dvae_encoder.onnx"):
        ops = {n.op_type for n in onnx.load(str(out / name)).graph.node}
        assert ops <= train.ALLOWED_OPS, ops
    # (z, cvar) → offsets alone; cvar is β, gender, γ, the 4 × 72 clip and z_s.
    ref = json.loads((out / "dvae_decoder.json").read_text())
    assert ref["cvar"]["shape"] == [1, 13 + 4 * 72 + 128] and "mask" not in ref
    session = ort.InferenceSession(str(out / "dvae_decoder.onnx"), providers=["CPUExecutionProvider"])
    assert [o.name for o in session.get_outputs()] == ["offsets"]
    z = np.array(ref["z"]["data"], np.float32).reshape(ref["z"]["shape"])
    cvar = np.array(ref["cvar"]["data"], np.float32).reshape(ref["cvar"]["shape"])
    (offsets,) = session.run(["offsets"], {"z": z, "cvar": cvar, "topology": np.ones((1, 1), np.float32)})
    assert np.abs(offsets.ravel() - np.array(ref["offsets"]["data"])).max() < 1e-7
    # z_s is SVAE's encoder mean of the frame's static garment: the same for
    # every frame of it, and not all garments alike.
    codes = train.garment_codes(dict(np.load(data)), svae / "svae_encoder.onnx")
    assert codes.shape == (12, 128) and np.abs(codes[0] - codes[1]).max() > 1e-4
    assert np.allclose(ref["cvar"]["data"][-128:], codes[0], atol=1e-6)
    assert metrics["last_epoch"]["offsets"] < 0.7 * short["last_epoch"]["offsets"]
    assert metrics["test"]["all"]["rows"] == 12 and metrics["test"]["all"]["surface_mm"] >= 0
    assert "mask_iou" not in metrics["test"]["all"]
    # The baselines, by hand: the fixture's frames lift the static garment
    # by |0.01 tanh(θ)| over its mask, so carrying the static offsets onto
    # the frame errs by exactly that, and the body alone by the whole offset.
    d = dict(np.load(data))
    held = [r for r in range(len(d["frame_static"])) if d["split"][d["frame_static"][r]] == 1]
    lift = [abs(0.01 * np.tanh(d["frame_clip_pose"][r, 3, 3])) * 1000 for r in held]
    base = metrics["baselines"]["all"]
    assert abs(base["static_offsets_mm"] - np.mean(lift)) < 1e-3, (base, np.mean(lift))
    assert base["zero_offsets_mm"] > base["static_offsets_mm"]
    assert "body alone" in (out / "dvae_model_card.md").read_text()
