"""Trains c3d's SVAE (tools/gcvae/gcvae.py) on `c3d model export-data`
arrays, evaluates it on the held-out split, and exports its decoder and
encoder to ONNX with onnxruntime's reference outputs beside them. With
--svae DIR it trains DVAE instead, on the dynamic rows, conditioned on
(β, gender, γ), θ over a 12-frame clip and the garment code z_s that
DIR/svae_encoder.onnx gives each row's static garment.

    python3 tools/gcvae/train.py DATA.npz OUT [--epochs N] [--batch B] [--seed S]
                                 [--threads T] [--base F] [--rows static|frames|auto]
                                 [--svae DIR]

Rows: `frames` are the draped frames (`frame_*` arrays; a `dataset generate
--static` dataset's are the outfits draped in the rest pose, which is what
the paper trained SVAE on), `static` the rest OBJs on the body of β + γ;
`auto` takes the frames when every frame's pose is the same (a static
dataset), else the static rows.

Writes OUT/svae_decoder.onnx ((z, cvar, topology) → (offsets, mask)),
OUT/svae_encoder.onnx ((offsets, body, cvar, topology) → (mu, logvar,
cvar_z)); topology (B × 1) is 1 for a skirt or dress on the skirt
topology, 0 on the body's;
OUT/svae_decoder.json (a z and cvar with onnxruntime's outputs, for the
Rust parity test), OUT/metrics.json (Tab. 3's measures on the test split)
and OUT/model_card.md; DVAE's are OUT/dvae_* ((z, cvar, topology) → offsets),
OUT/dvae_metrics.json (Tab. 4's measures) and OUT/dvae_model_card.md.
PyTorch runs on the CPU unless a GPU is present.
"""
import argparse
import json
import pathlib
import sys
import time

import numpy as np
import torch

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import gcvae  # noqa: E402

GARMENTS = ["Tshirt", "Top", "Trousers", "Skirt", "Jumpsuit", "Dress"]
# Operators the export may use (issue 13): no scatter, no sparse tensors.
ALLOWED_OPS = {"Gather", "Mul", "ReduceSum", "ReduceMax", "MatMul", "Gemm", "Add", "Sub", "Div", "Elu",
               "Sigmoid", "Reshape", "Concat", "Slice", "Squeeze", "Unsqueeze", "Transpose", "Shape",
               "Constant", "Identity", "Cast", "Expand"}
LAMBDA = {"normals": 1.0, "mask": 1.0, "collision": 1.0, "kl": 1e-3}


def topologies(data):
    """Per static row: 1 where it is on the skirt topology (none without
    the export's `topology` array)."""
    return np.asarray(data["topology"] if "topology" in data else np.zeros(len(data["garment"])), np.float32)


def faces_of(data):
    """The body graph's faces and the skirt topology's (the body's again
    where the data has none), as torch index tensors."""
    body = data["graph_faces"].astype(np.int64)
    skirt = data["skirt_faces"].astype(np.int64) if "skirt_faces" in data else body
    return torch.from_numpy(body), torch.from_numpy(skirt)


def rows(data, which, z_static=None):
    """(offsets, mask, body, cvar, split, garment, topology) as arrays of
    the chosen rows; `dynamic` rows (DVAE's) need each static row's garment
    code."""
    if which == "auto":
        poses = data["frame_pose"] if "frame_pose" in data else np.zeros((0, 72))
        which = "frames" if len(poses) and np.allclose(poses, poses[:1]) else "static"
    cvar_all = np.concatenate([data["shape"], data["gender"][:, None], data["tightness"]], axis=1)
    topo = topologies(data)
    if which == "dynamic":
        s = data["frame_static"].astype(np.int64)
        clip = data["frame_clip_pose"].reshape(len(s), -1)
        cvar = np.concatenate([cvar_all[s], clip, z_static[s]], axis=1)
        out = (data["frame_offsets"], data["frame_mask"], data["frame_body"], cvar,
               data["split"][s], data["garment"][s], topo[s])
    elif which == "frames":
        s = data["frame_static"].astype(np.int64)
        out = (data["frame_offsets"], data["frame_mask"], data["frame_body"], cvar_all[s],
               data["split"][s], data["garment"][s], topo[s])
    else:
        out = (data["offsets"], data["mask"], data["body"], cvar_all, data["split"], data["garment"], topo)
    return which, [np.asarray(a) for a in out]


def statistics(offsets, mask, body, cvar):
    m = mask.astype(bool)
    scale = float(np.abs(offsets[m]).mean()) if m.any() else 0.01
    return {
        "offset_scale": max(scale, 1e-3),
        "body_mean": body.reshape(-1, 3).mean(axis=0),
        "body_scale": float(body.reshape(-1, 3).std()) or 1.0,
        "cvar_mean": cvar.mean(axis=0),
        "cvar_std": np.maximum(cvar.std(axis=0), 1e-3),
    }


def normals_term(faces, pred, off, body, mask):
    """Per row: the summed L1 difference of face normals over the faces
    inside the mask, and how many faces that is."""
    keep = (mask[:, faces].min(dim=2).values > 0.5).float()
    n_pred = gcvae.face_normals(body + pred, faces)
    n_true = gcvae.face_normals(body + off, faces)
    return ((n_pred - n_true).abs().sum(dim=2) * keep).sum(dim=1), keep.sum(dim=1)


def losses(model, faces, off, mask, body, cvar, topo, gen=None):
    """The loss terms of Eqs. 2–4 on one batch (torch tensors, metres);
    `faces` are the body's and the skirt topology's, `topo` (B × 1) says
    which each row is on."""
    mu, logvar, cz_hat = model.encode(off, body, cvar, topo)
    eps = torch.randn(mu.shape, generator=gen)
    z = mu + eps * torch.exp(0.5 * logvar)
    pred, pmask = model.decode(z, cvar, topo)
    if pmask is None:  # DVAE: its static garment's mask
        pmask = mask
    with torch.no_grad():
        cz = model.gamma.code(model.normalise_cvar(cvar))
    scale = model.offset_scale
    t = topo[:, 0]
    (sb, nb), (ss, ns) = (normals_term(f, pred, off, body, mask) for f in faces)
    normals = ((1 - t) * sb + t * ss).sum() / ((1 - t) * nb + t * ns).sum().clamp_min(1.0)
    vn = gcvae.vertex_normals(body, faces[0])
    inward = torch.relu(-(pred / scale * vn).sum(dim=2)) * mask
    return {
        "offsets": ((pred - off) / scale).abs().mean(),
        "normals": normals,
        "mask": (pmask - mask).abs().mean(),
        "collision": inward.sum() / mask.sum().clamp_min(1.0),
        "cvar": (cz_hat - cz).abs().mean(),
        "kl": -0.5 * torch.mean(1 + logvar - mu**2 - logvar.exp()),
    }


def evaluate(model, faces, off, mask, body, cvar, garment, topo):
    """Tab. 3 on the given rows: surface error (mm, over the true mask),
    normals (rad, faces inside the true mask, of the row's topology), mask
    IoU, KL; overall and per garment type. z is the encoder's mean."""
    model.eval()
    per = []
    with torch.no_grad():
        for i in range(len(off)):
            o, m, b, c, t = (torch.from_numpy(a[i:i + 1]).float() for a in (off, mask, body, cvar, topo))
            mu, logvar, _ = model.encode(o, b, c, t)
            pred, pm = model.decode(mu, c, t)
            f = faces[int(topo[i, 0] > 0.5)]
            sel = m[0] > 0.5
            if pm is None:  # DVAE: no mask branch
                pm = m
            surface = ((pred - o)[0][sel].norm(dim=1).mean() * 1000).item() if sel.any() else 0.0
            keep = m[0][f].min(dim=1).values > 0.5
            a1, a2 = gcvae.face_normals(b + pred, f)[0][keep], gcvae.face_normals(b + o, f)[0][keep]
            angle = torch.arccos((a1 * a2).sum(dim=1).clamp(-1, 1)).mean().item() if keep.any() else 0.0
            pb = pm[0] > 0.5
            iou = ((pb & sel).sum() / (pb | sel).sum().clamp_min(1)).item()
            kl = (-0.5 * torch.mean(1 + logvar - mu**2 - logvar.exp())).item()
            per.append((int(garment[i]), surface, angle, iou, kl))
    model.train()

    def summary(items):
        a = np.array([p[1:] for p in items]) if items else np.zeros((0, 4))
        keys = ["surface_mm", "normals_rad", "mask_iou", "kl"]
        return {"rows": len(items), **{k: (float(a[:, j].mean()) if len(a) else None) for j, k in enumerate(keys)}}

    out = {"all": summary(per)}
    for g, name in enumerate(GARMENTS):
        items = [p for p in per if p[0] == g]
        if items:
            out[name] = summary(items)
    return out


def export(model, out, cvar_example, prefix="svae"):
    import onnx
    import onnxruntime as ort

    model.eval()
    n = model.graph.sizes[0]
    z = torch.from_numpy(np.random.default_rng(1).normal(size=(1, gcvae.LATENT)).astype(np.float32))
    cvar = torch.from_numpy(cvar_example[None].astype(np.float32))
    # The reference is on the skirt topology: the path only skirts take.
    topology = torch.ones(1, 1)
    body = model.body_mean.reshape(1, 1, 3).expand(1, n, 3).contiguous()
    offsets = torch.zeros(1, n, 3)
    paths = {}
    decoded = ["offsets"] if model.dynamic else ["offsets", "mask"]
    for name, module, args, inputs, outputs in [
        ("decoder", gcvae.Decoder(model).eval(), (z, cvar, topology), ["z", "cvar", "topology"], decoded),
        ("encoder", gcvae.Encoder(model).eval(), (offsets, body, cvar, topology),
         ["offsets", "body", "cvar", "topology"], ["mu", "logvar", "cvar_z"]),
    ]:
        path = out / f"{prefix}_{name}.onnx"
        prog = torch.onnx.export(module, args, dynamo=True, opset_version=18, input_names=inputs,
                                 output_names=outputs, external_data=False, verbose=False)
        prog.save(str(path), external_data=False)
        proto = onnx.load(str(path))
        onnx.checker.check_model(proto, full_check=True)
        ops = {node.op_type for node in proto.graph.node}
        assert ops <= ALLOWED_OPS, f"{path}: operators outside the allowed set: {sorted(ops - ALLOWED_OPS)}"
        session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
        got = session.run(outputs, {k: a.numpy() for k, a in zip(inputs, args)})
        with torch.no_grad():
            want = module(*args)
            want = [t.numpy() for t in (want if isinstance(want, tuple) else (want,))]
        # Issue 13: the decoder's offsets (m) agree within 1e-4 mm; its
        # mask probabilities within 1e-6; the encoder's codes (unit scale)
        # within 1e-5.
        tolerance = {"offsets": 1e-7, "mask": 1e-6}
        diffs = {k: float(np.abs(g - w).max()) for k, g, w in zip(outputs, got, want)}
        for k, d in diffs.items():
            assert d < tolerance.get(k, 1e-5), f"{path}: onnxruntime's {k} differs from PyTorch's by {d}"
        paths[name] = (path, diffs)
        if name == "decoder":
            reference = {
                "onnxruntime": ort.__version__,
                "torch": torch.__version__,
                "z": {"shape": list(z.shape), "data": z.numpy().ravel().tolist()},
                "cvar": {"shape": list(cvar.shape), "data": cvar.numpy().ravel().tolist()},
                "topology": {"shape": list(topology.shape), "data": topology.numpy().ravel().tolist()},
                "offsets": {"shape": list(got[0].shape), "data": got[0].ravel().tolist()},
            }
            if not model.dynamic:
                reference["mask"] = {"shape": list(got[1].shape), "data": got[1].ravel().tolist()}
            (out / f"{prefix}_decoder.json").write_text(json.dumps(reference) + "\n")
    model.train()
    return paths


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data")
    ap.add_argument("out")
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=0, help="CPU threads (0: PyTorch's default)")
    ap.add_argument("--base", type=int, default=16, help="features at the finest level")
    ap.add_argument("--rows", choices=["auto", "static", "frames"], default="auto")
    ap.add_argument("--gamma-steps", type=int, default=500)
    ap.add_argument("--dataset", default=None, help="the dataset's name, for the model card")
    ap.add_argument("--kl", type=float, default=LAMBDA["kl"], help="λKL, the KL term's weight")
    ap.add_argument("--svae", default=None,
                    help="train DVAE on the dynamic rows, with z_s from DIR/svae_encoder.onnx")
    a = ap.parse_args(argv)
    t0 = time.time()
    LAMBDA["kl"] = a.kl
    torch.manual_seed(a.seed)
    if a.threads:
        torch.set_num_threads(a.threads)
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    data = dict(np.load(a.data))
    dynamic = a.svae is not None
    prefix = "dvae" if dynamic else "svae"
    z_static = garment_codes(data, pathlib.Path(a.svae) / "svae_encoder.onnx") if dynamic else None
    if dynamic and len(data["frame_static"]) == 0:
        sys.exit(f"{a.data}: no dynamic rows (export it with --every N ≥ 1 from a dataset with motion)")
    which, (off, mask, body, cvar, split, garment, topo) = rows(data, "dynamic" if dynamic else a.rows, z_static)
    off, body, cvar = off.astype(np.float32), body.astype(np.float32), cvar.astype(np.float32)
    topo = topo.astype(np.float32).reshape(-1, 1)
    mask = mask.astype(np.float32)
    train = np.flatnonzero(split == 0)
    test = np.flatnonzero(split == 1)
    if len(train) == 0:
        sys.exit(f"{a.data}: no training rows")
    stats = statistics(off[train], mask[train], body[train], cvar[train])
    model = gcvae.SVAE(data, stats, base=a.base, dynamic=dynamic)
    faces = faces_of(data)
    gen = torch.Generator().manual_seed(a.seed)
    # Γ first (L1 on the reconstructed cvar), then frozen.
    opt = torch.optim.Adam(model.gamma.parameters(), lr=1e-3)
    c_train = model.normalise_cvar(torch.from_numpy(cvar[train]))
    for _ in range(a.gamma_steps):
        rec, _ = model.gamma(c_train)
        loss = (rec - c_train).abs().mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    gamma_loss = float(loss.detach())
    for p in model.gamma.parameters():
        p.requires_grad_(False)
    params = [p for p in model.parameters() if p.requires_grad]
    opt = torch.optim.Adam(params, lr=1e-3)
    history = []
    order = np.random.default_rng(a.seed)
    for epoch in range(a.epochs):
        perm = order.permutation(train)
        total = {}
        for start in range(0, len(perm), a.batch):
            idx = perm[start:start + a.batch]
            batch = [torch.from_numpy(x[idx]) for x in (off, mask, body, cvar, topo)]
            terms = losses(model, faces, *batch, gen=gen)
            loss = terms["offsets"] + terms["cvar"] + sum(LAMBDA[k] * terms[k] for k in LAMBDA)
            opt.zero_grad()
            loss.backward()
            opt.step()
            for k, v in terms.items():
                total[k] = total.get(k, 0.0) + float(v) * len(idx)
        history.append({k: v / len(perm) for k, v in total.items()})
        print(f"epoch {epoch + 1}/{a.epochs}: " + ", ".join(f"{k} {v:.4f}" for k, v in history[-1].items()),
              flush=True)
    wall = time.time() - t0
    held = test if len(test) else train
    metrics = {
        "rows": which, "train_rows": int(len(train)), "test_rows": int(len(test)),
        "evaluated_on": "test" if len(test) else "train (no test rows)",
        "epochs": a.epochs, "batch": a.batch, "seed": a.seed, "base_features": a.base, "lambda": dict(LAMBDA),
        "graph_vertices": int(model.graph.sizes[0]), "levels": model.graph.sizes,
        "parameters": int(sum(p.numel() for p in model.parameters())),
        "train_seconds": wall, "gamma_l1": gamma_loss, "last_epoch": history[-1] if history else None,
        "test": evaluate(model, faces, off[held], mask[held], body[held], cvar[held], garment[held], topo[held]),
        "paper_tab3_all": {"surface_mm": 14.3, "normals_rad": 1.04, "mask_iou": 0.9518, "kl": 0.982},
    }
    if dynamic:
        del metrics["paper_tab3_all"]
        for entry in metrics["test"].values():
            entry.pop("mask_iou")  # the frame's own mask: DVAE predicts none
        metrics["model"] = "DVAE"
        metrics["svae"] = str(a.svae)
        # Tab. 4, the full model conditioned on 4 frames: surface mm / normals rad.
        metrics["baselines"] = baselines(data, held)
        metrics["paper_tab4"] = {"Top": [20.1, 1.23], "Tshirt": [28.0, 1.28], "Trousers": [18.5, 0.86],
                                 "Skirt": [33.2, 0.89], "Jumpsuit": [26.1, 1.09], "Dress": [32.2, 1.11],
                                 "all": [26.1, 1.08]}
    paths = export(model, out, cvar[train[0]], prefix)
    metrics["onnx_vs_torch_max_abs"] = {k: v for _, (_, d) in paths.items() for k, v in d.items()}
    counts = {GARMENTS[g]: int((garment[train] == g).sum()) for g in range(len(GARMENTS)) if (garment[train] == g).any()}
    metrics["train_rows_by_garment"] = counts
    metrics["dataset"] = a.dataset or str(a.data)
    metrics["samples"] = int(len(np.unique(data["sample"]))) if "sample" in data else len(split)
    name = "dvae_" if dynamic else ""
    (out / f"{name}metrics.json").write_text(json.dumps(metrics, indent=1) + "\n")
    (out / f"{name}model_card.md").write_text(dvae_card(metrics) if dynamic else card(metrics, a.data))
    print(json.dumps(metrics["test"]["all"]))
    return metrics


def garment_codes(data, encoder):
    """z_s of every static row: the mean SVAE's encoder gives it."""
    import onnxruntime as ort

    session = ort.InferenceSession(str(encoder), providers=["CPUExecutionProvider"])
    cvar = np.concatenate([data["shape"], data["gender"][:, None], data["tightness"]], axis=1).astype(np.float32)
    topo = topologies(data).reshape(-1, 1)
    takes_topology = "topology" in {i.name for i in session.get_inputs()}
    codes = []
    for i in range(len(cvar)):
        feed = {"offsets": data["offsets"][i:i + 1].astype(np.float32),
                "body": data["body"][i:i + 1].astype(np.float32), "cvar": cvar[i:i + 1]}
        if takes_topology:
            feed["topology"] = topo[i:i + 1]
        codes.append(session.run(["mu"], feed)[0][0])
    return np.array(codes, np.float32).reshape(len(cvar), gcvae.LATENT)


def baselines(data, held):
    """What DVAE must beat on the held-out frames (surface mm over each
    frame's mask, overall and per garment): the body itself (zero offsets)
    and the frame's static garment's offsets carried unchanged onto the
    posed body."""
    s = data["frame_static"].astype(np.int64)
    per = {}
    for r in held:
        m = data["frame_mask"][r].astype(bool)
        true = data["frame_offsets"][r][m]
        zero = float(np.linalg.norm(true, axis=1).mean() * 1000)
        rest = float(np.linalg.norm(data["offsets"][s[r]][m] - true, axis=1).mean() * 1000)
        for key in ("all", GARMENTS[int(data["garment"][s[r]])]):
            per.setdefault(key, []).append((zero, rest))
    return {k: {"zero_offsets_mm": float(np.mean([v[0] for v in x])), "static_offsets_mm": float(np.mean([v[1] for v in x]))}
            for k, x in per.items()}


def fmt(v, d):
    """A model card's number: `d` decimals, or a dash for none."""
    return "–" if v is None else f"{v:.{d}f}"


def dvae_card(m):
    """DVAE's model card: data, rows, epochs, wall time, Tab. 4."""
    lines = [
        "# c3d DVAE (dynamic garment model)",
        "",
        "Trained by `tools/gcvae/train.py --svae DIR` (`bash tools/gcvae/train.sh DATASET OUT --svae DIR`).",
        "",
        f"- **Data:** `{m['dataset']}`, {m['samples']} samples; {m['train_rows']} training frames"
        f" ({', '.join(f'{k} {v}' for k, v in m['train_rows_by_garment'].items())}), {m['test_rows']} held out"
        " (the dataset's own split, by sequence). A frame is a garment's PC16 frame on the body posed by it.",
        f"- **Condition:** β, gender, γ, θ of 4 frames 3 apart (a 12-frame clip, as Tab. 4's best row) and z_s"
        f" from `{m['svae']}`'s encoder; {m['graph_vertices']} graph vertices; {m['parameters']:,} parameters.",
        f"- **Training:** {m['epochs']} epochs, batch {m['batch']}, seed {m['seed']}, Adam 1e-3,"
        f" λKL {m['lambda']['kl']:g}; {m['train_seconds']:.0f} s wall on {torch.get_num_threads()} CPU threads.",
        f"- **Export:** ONNX opset 18, (z, cvar, topology) → offsets; onnxruntime matches PyTorch within"
        f" {m['onnx_vs_torch_max_abs']['offsets']:.1e} m.",
        "",
        f"Tab. 4's measures on the {m['evaluated_on']} rows (z_d = the encoder's mean; offsets over the frame's mask):",
        "",
        "| rows | n | surface mm | normals rad | body alone (zero offsets) mm | static garment's offsets mm | paper (4 frames) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in m["test"].items():
        p = m["paper_tab4"].get(name)
        paper = f"{p[0]} / {p[1]}" if p else "–"
        base = m["baselines"].get(name, {})
        lines.append(f"| {name} | {r['rows']} | {fmt(r['surface_mm'], 1)} | {fmt(r['normals_rad'], 2)} |"
                     f" {fmt(base.get('zero_offsets_mm'), 1)} | {fmt(base.get('static_offsets_mm'), 1)} | {paper} |")
    lines += ["", "The two baselines are what the model must beat: the frame's body surface itself, and its static",
              "garment's offsets carried unchanged onto the posed body. The paper's figures are on CLOTH3D's",
              "dynamic split, whose garments are looser; this is a small model on a few c3d samples.", ""]
    return "\n".join(lines)


def card(m, data):
    """The model card: data, sample count, epochs, wall time, Tab. 3."""
    lines = [
        "# c3d SVAE (static garment model)",
        "",
        "Trained by `tools/gcvae/train.py` (`bash tools/gcvae/train.sh DATASET OUT` rebuilds it).",
        "",
        f"- **Data:** `{m['dataset']}`, {m['samples']} samples ({m['rows']} rows: "
        + ("outfits draped in the rest pose" if m["rows"] == "frames" else "rest OBJs on the body of β + γ")
        + f"); {m['train_rows']} training rows ({', '.join(f'{k} {v}' for k, v in m['train_rows_by_garment'].items())}),"
        f" {m['test_rows']} held out (the dataset's own split, by sequence).",
        f"- **Graph:** {m['graph_vertices']} vertices, levels {' → '.join(map(str, m['levels']))};"
        f" {m['parameters']:,} parameters; finest features {m['base_features']}. Skirts and dresses are"
        " registered and convolved on the skirt topology (inner legs joined; the `topology` input, 1).",
        f"- **Training:** {m['epochs']} epochs, batch {m['batch']}, seed {m['seed']}, Adam 1e-3,"
        f" λKL {m.get('lambda', LAMBDA)['kl']:g};"
        f" {m['train_seconds']:.0f} s wall on {torch.get_num_threads()} CPU threads.",
        f"- **Export:** ONNX opset 18; onnxruntime matches PyTorch within"
        f" {m['onnx_vs_torch_max_abs']['offsets']:.1e} m (offsets), {m['onnx_vs_torch_max_abs']['mask']:.1e} (mask),"
        f" {max(m['onnx_vs_torch_max_abs'][k] for k in ('mu', 'logvar', 'cvar_z')):.1e} (encoder).",
        "",
        f"Tab. 3's measures on the {m['evaluated_on']} rows (z = the encoder's mean):",
        "",
        "| rows | n | surface mm | normals rad | mask IoU | KL |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in m["test"].items():
        lines.append(f"| {name} | {r['rows']} | {fmt(r['surface_mm'], 1)} | {fmt(r['normals_rad'], 2)} |"
                     f" {fmt(r['mask_iou'], 4)} | {fmt(r['kl'], 3)} |")
    p = m["paper_tab3_all"]
    lines.append(f"| paper, all (30k static samples) | | {p['surface_mm']} | {p['normals_rad']} | {p['mask_iou']} | {p['kl']} |")
    lines += ["", "KL is the mean over z's 128 dimensions per row. This is a small model on few samples: it is",
              "for the pipeline and its tests; samples from its prior are often fragments, not whole garments.", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
