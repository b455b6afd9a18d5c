"""Trains c3d's SVAE (tools/gcvae/gcvae.py) on `c3d model export-data`
arrays, evaluates it on the held-out split, and exports its decoder and
encoder to ONNX with onnxruntime's reference outputs beside them.

    python3 tools/gcvae/train.py DATA.npz OUT [--epochs N] [--batch B] [--seed S]
                                 [--threads T] [--base F] [--rows static|frames|auto]

Rows: `frames` are the draped frames (`frame_*` arrays; a `dataset generate
--static` dataset's are the outfits draped in the rest pose, which is what
the paper trained SVAE on), `static` the rest OBJs on the body of β + γ;
`auto` takes the frames when every frame's pose is the same (a static
dataset), else the static rows.

Writes OUT/svae_decoder.onnx ((z, cvar) → (offsets, mask)),
OUT/svae_encoder.onnx ((offsets, body, cvar) → (mu, logvar, cvar_z)),
OUT/svae_decoder.json (a z and cvar with onnxruntime's outputs, for the
Rust parity test), OUT/metrics.json (Tab. 3's measures on the test split)
and OUT/model_card.md. PyTorch runs on the CPU unless a GPU is present.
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


def rows(data, which):
    """(offsets, mask, body, cvar, split, garment) as arrays of the chosen rows."""
    if which == "auto":
        poses = data["frame_pose"] if "frame_pose" in data else np.zeros((0, 72))
        which = "frames" if len(poses) and np.allclose(poses, poses[:1]) else "static"
    cvar_all = np.concatenate([data["shape"], data["gender"][:, None], data["tightness"]], axis=1)
    if which == "frames":
        s = data["frame_static"].astype(np.int64)
        out = (data["frame_offsets"], data["frame_mask"], data["frame_body"], cvar_all[s],
               data["split"][s], data["garment"][s])
    else:
        out = (data["offsets"], data["mask"], data["body"], cvar_all, data["split"], data["garment"])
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


def losses(model, faces, off, mask, body, cvar, gen=None):
    """The loss terms of Eqs. 2–4 on one batch (torch tensors, metres)."""
    mu, logvar, cz_hat = model.encode(off, body, cvar)
    eps = torch.randn(mu.shape, generator=gen)
    z = mu + eps * torch.exp(0.5 * logvar)
    pred, pmask = model.decode(z, cvar)
    with torch.no_grad():
        cz = model.gamma.code(model.normalise_cvar(cvar))
    scale = model.offset_scale
    keep = (mask[:, faces].min(dim=2).values > 0.5).float()
    n_pred = gcvae.face_normals(body + pred, faces)
    n_true = gcvae.face_normals(body + off, faces)
    normals = ((n_pred - n_true).abs().sum(dim=2) * keep).sum() / keep.sum().clamp_min(1.0)
    vn = gcvae.vertex_normals(body, faces)
    inward = torch.relu(-(pred / scale * vn).sum(dim=2)) * mask
    return {
        "offsets": ((pred - off) / scale).abs().mean(),
        "normals": normals,
        "mask": (pmask - mask).abs().mean(),
        "collision": inward.sum() / mask.sum().clamp_min(1.0),
        "cvar": (cz_hat - cz).abs().mean(),
        "kl": -0.5 * torch.mean(1 + logvar - mu**2 - logvar.exp()),
    }


def evaluate(model, faces, off, mask, body, cvar, garment):
    """Tab. 3 on the given rows: surface error (mm, over the true mask),
    normals (rad, faces inside the true mask), mask IoU, KL; overall and
    per garment type. z is the encoder's mean."""
    model.eval()
    per = []
    with torch.no_grad():
        for i in range(len(off)):
            o, m, b, c = (torch.from_numpy(a[i:i + 1]).float() for a in (off, mask, body, cvar))
            mu, logvar, _ = model.encode(o, b, c)
            pred, pm = model.decode(mu, c)
            sel = m[0] > 0.5
            surface = ((pred - o)[0][sel].norm(dim=1).mean() * 1000).item() if sel.any() else 0.0
            keep = m[0][faces].min(dim=1).values > 0.5
            a1, a2 = gcvae.face_normals(b + pred, faces)[0][keep], gcvae.face_normals(b + o, faces)[0][keep]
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


def export(model, out, cvar_example):
    import onnx
    import onnxruntime as ort

    model.eval()
    n = model.graph.sizes[0]
    z = torch.from_numpy(np.random.default_rng(1).normal(size=(1, gcvae.LATENT)).astype(np.float32))
    cvar = torch.from_numpy(cvar_example[None].astype(np.float32))
    body = model.body_mean.reshape(1, 1, 3).expand(1, n, 3).contiguous()
    offsets = torch.zeros(1, n, 3)
    paths = {}
    for name, module, args, inputs, outputs in [
        ("decoder", gcvae.Decoder(model).eval(), (z, cvar), ["z", "cvar"], ["offsets", "mask"]),
        ("encoder", gcvae.Encoder(model).eval(), (offsets, body, cvar), ["offsets", "body", "cvar"],
         ["mu", "logvar", "cvar_z"]),
    ]:
        path = out / f"svae_{name}.onnx"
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
            want = [t.numpy() for t in module(*args)]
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
                "offsets": {"shape": list(got[0].shape), "data": got[0].ravel().tolist()},
                "mask": {"shape": list(got[1].shape), "data": got[1].ravel().tolist()},
            }
            (out / "svae_decoder.json").write_text(json.dumps(reference) + "\n")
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
    a = ap.parse_args(argv)
    t0 = time.time()
    LAMBDA["kl"] = a.kl
    torch.manual_seed(a.seed)
    if a.threads:
        torch.set_num_threads(a.threads)
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    data = dict(np.load(a.data))
    which, (off, mask, body, cvar, split, garment) = rows(data, a.rows)
    off, body, cvar = off.astype(np.float32), body.astype(np.float32), cvar.astype(np.float32)
    mask = mask.astype(np.float32)
    train = np.flatnonzero(split == 0)
    test = np.flatnonzero(split == 1)
    if len(train) == 0:
        sys.exit(f"{a.data}: no training rows")
    stats = statistics(off[train], mask[train], body[train], cvar[train])
    model = gcvae.SVAE(data, stats, base=a.base)
    faces = torch.from_numpy(data["graph_faces"].astype(np.int64))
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
            batch = [torch.from_numpy(x[idx]) for x in (off, mask, body, cvar)]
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
        "test": evaluate(model, faces, off[held], mask[held], body[held], cvar[held], garment[held]),
        "paper_tab3_all": {"surface_mm": 14.3, "normals_rad": 1.04, "mask_iou": 0.9518, "kl": 0.982},
    }
    paths = export(model, out, cvar[train[0]])
    metrics["onnx_vs_torch_max_abs"] = {k: v for _, (_, d) in paths.items() for k, v in d.items()}
    counts = {GARMENTS[g]: int((garment[train] == g).sum()) for g in range(len(GARMENTS)) if (garment[train] == g).any()}
    metrics["train_rows_by_garment"] = counts
    metrics["dataset"] = a.dataset or str(a.data)
    metrics["samples"] = int(len(np.unique(data["sample"]))) if "sample" in data else len(split)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1) + "\n")
    (out / "model_card.md").write_text(card(metrics, a.data))
    print(json.dumps(metrics["test"]["all"]))
    return metrics


def card(m, data):
    """The model card: data, sample count, epochs, wall time, Tab. 3."""
    fmt = lambda v, d: "–" if v is None else f"{v:.{d}f}"  # noqa: E731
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
        f" {m['parameters']:,} parameters; finest features {m['base_features']}.",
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
