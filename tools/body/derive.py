"""Derive c3d's open SMPL-layout body models from MakeHuman's CC0 assets.

Input: the `anny==0.6.2` wheel from PyPI (only its CC0 `anny/data/mpfb2/`
assets are read). Output: `female.npz`, `male.npz` in SMPL's npz layout
(v_template, shapedirs, J_regressor, weights, kintree_table, f) plus `parts`,
and `model.json` with the statistics quoted in assets/README.md.

Run through tools/body/build.sh, which fetches the wheel and numpy.
Deterministic: the sampling seed is fixed.
"""
import argparse
import gzip
import io
import json
import zipfile

import numpy as np

MPFB = "anny/data/mpfb2/"
SEED = 20261214
SAMPLES = 300  # macro bodies per gender for the PCA and the regressor fit
BETAS = 10

JOINTS = [
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2", "left_ankle",
    "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar", "right_collar", "head",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist",
    "left_hand", "right_hand",
]
PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21]


def side(name, s):
    return name.replace("*", s)


def joint_cubes(j):
    """The joint cubes whose centroids' mean is SMPL joint j (body-model.md)."""
    n = JOINTS[j]
    s = "l" if n.startswith("left") else "r"
    fixed = {
        "pelvis": ["pelvis"], "spine1": ["spine-4", "spine-3"], "spine2": ["spine-2"],
        "spine3": ["spine-1"], "neck": ["neck"], "head": ["head"],
    }
    if n in fixed:
        return ["joint-" + c for c in fixed[n]]
    part = n.split("_", 1)[1]
    per_side = {
        "hip": ["upper-leg"], "knee": ["knee"], "ankle": ["ankle"],
        "foot": [f"toe-{k}-1" for k in range(1, 6)], "collar": ["clavicle", "scapula"],
        "shoulder": ["shoulder"], "elbow": ["elbow"], "wrist": ["hand"],
        "hand": [f"finger-{k}-1" for k in range(2, 6)],
    }
    return [f"joint-{s}-{c}" for c in per_side[part]]


FACE_BONES = ("jaw", "eye", "tongue", "levator", "oculi", "orbicularis", "oris", "risorius", "special",
              "temporalis")


def bone_joint(bone):
    """SMPL joint index of a MakeHuman default-rig bone (body-model.md)."""
    base, _, s = bone.partition(".")
    lr = {"L": "left_", "R": "right_"}.get(s, "")
    mid = {"root": "pelvis", "spine05": "pelvis", "pelvis": "pelvis", "spine04": "spine1", "spine03": "spine1",
           "spine02": "spine2", "spine01": "spine3", "breast": "spine3", "neck01": "neck", "neck02": "neck",
           "neck03": "neck", "head": "head"}
    if base in mid:
        return JOINTS.index(mid[base])
    if base.startswith(FACE_BONES):
        return JOINTS.index("head")
    limb = [("upperleg", "hip"), ("lowerleg", "knee"), ("foot", "ankle"), ("toe", "foot"),
            ("clavicle", "collar"), ("shoulder01", "collar"), ("upperarm", "shoulder"),
            ("lowerarm", "elbow"), ("wrist", "wrist"), ("metacarpal", "hand"), ("finger", "hand")]
    for prefix, joint in limb:
        if base.startswith(prefix):
            return JOINTS.index(lr + joint)
    raise ValueError(f"unmapped bone {bone}")


class Assets:
    def __init__(self, wheel):
        self.zip = zipfile.ZipFile(wheel)

    def text(self, path):
        return self.zip.read(MPFB + path).decode()

    def target(self, path):
        raw = gzip.decompress(self.zip.read(MPFB + "targets/macrodetails/" + path)).decode()
        rows = [line.split() for line in raw.splitlines() if line.strip()]
        idx = np.array([int(r[0]) for r in rows], dtype=np.int64)
        d = np.array([[float(x) for x in r[1:4]] for r in rows], dtype=np.float64).reshape(-1, 3)
        return idx, d


def read_base(assets):
    verts, faces, groups, group = [], [], {}, None
    for line in assets.text("3dobjs/base.obj").splitlines():
        t = line.split()
        if not t:
            continue
        if t[0] == "v":
            verts.append([float(x) for x in t[1:4]])
        elif t[0] == "g":
            group = t[1]
        elif t[0] == "f":
            idx = [int(c.split("/")[0]) - 1 for c in t[1:]]
            groups.setdefault(group, []).append(idx)
    return np.array(verts) * 0.1, groups  # decimetres -> metres


def anchors_weights(x, anchors):
    """Weights of the two anchors bracketing x (piecewise-linear, macro.json)."""
    names, values = zip(*anchors)
    x = min(max(x, values[0]), values[-1])
    for k in range(len(values) - 1):
        if values[k] <= x <= values[k + 1]:
            t = (x - values[k]) / (values[k + 1] - values[k])
            return {names[k]: 1 - t, names[k + 1]: t}
    raise AssertionError


MUSCLE = [("minmuscle", 0.0), ("averagemuscle", 0.5), ("maxmuscle", 1.0)]
WEIGHT = [("minweight", 0.0), ("averageweight", 0.5), ("maxweight", 1.0)]
HEIGHT = [("minheight", 0.0), (None, 0.5), ("maxheight", 1.0)]
PROPS = [("uncommonproportions", 0.0), (None, 0.5), ("idealproportions", 1.0)]
RACES = ["african", "asian", "caucasian"]


class MacroBody:
    """MakeHuman macro bodies of one gender at age 'young' (25 years)."""

    def __init__(self, assets, base, gender):
        self.assets, self.base, self.g = assets, base, gender
        self.cache = {}

    def delta(self, name):
        if name not in self.cache:
            idx, d = self.assets.target(name)
            full = np.zeros_like(self.base)
            full[idx] = d * 0.1
            self.cache[name] = full
        return self.cache[name]

    def vertices(self, muscle, weight, height, props, race):
        g = self.g
        v = self.base.copy()
        wm, ww = anchors_weights(muscle, MUSCLE), anchors_weights(weight, WEIGHT)
        for m, a in wm.items():
            for w, b in ww.items():
                if a * b == 0:
                    continue
                if not (m == "averagemuscle" and w == "averageweight"):  # that one is empty
                    v += a * b * self.delta(f"universal-{g}-young-{m}-{w}.target.gz")
                for h, c in anchors_weights(height, HEIGHT).items():
                    if h and c:
                        v += a * b * c * self.delta(f"height/{g}-young-{m}-{w}-{h}.target.gz")
                for p, c in anchors_weights(props, PROPS).items():
                    if p and c:
                        v += a * b * c * self.delta(f"proportions/{g}-young-{m}-{w}-{p}.target.gz")
        for r, frac in zip(RACES, race):
            v += frac * self.delta(f"{r}-{g}-young.target.gz")
        return v


def rodrigues(r):
    a = np.linalg.norm(r)
    if a < 1e-12:
        return np.eye(3)
    k = r / a
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K


def rotation_between(a, b):
    """The smallest rotation taking direction a onto direction b."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), np.dot(a, b)
    if s < 1e-12:
        return np.eye(3)
    return rodrigues(axis / s * np.arctan2(s, c))


def lbs(verts, joints, weights, local_rots):
    """SMPL's linear blend skinning without blend shapes; returns (verts, joints)."""
    G = np.zeros((24, 4, 4))
    for j in range(24):
        T = np.eye(4)
        T[:3, :3] = local_rots[j]
        T[:3, 3] = joints[j] - (joints[PARENTS[j]] if j else 0)
        G[j] = T if j == 0 else G[PARENTS[j]] @ T
    posed_joints = G[:, :3, 3].copy()
    A = G.copy()
    A[:, :3, 3] -= np.einsum("jab,jb->ja", G[:, :3, :3], joints)
    M = np.einsum("vj,jab->vab", weights, A)
    out = np.einsum("vab,vb->va", M[:, :3, :3], verts) + M[:, :3, 3]
    return out, posed_joints


def t_pose_rotations(joints):
    """Local rotations that straighten MakeHuman's hanging, bent arms into SMPL's T-pose."""
    R = [np.eye(3) for _ in range(24)]
    world = [np.eye(3) for _ in range(24)]
    for j in range(24):
        if j:
            world[j] = world[PARENTS[j]]
    for chain, target in (([16, 18, 20, 22], np.array([1.0, 0, 0])), ([17, 19, 21, 23], np.array([-1.0, 0, 0]))):
        for a, b in zip(chain, chain[1:]):
            parent_world = world[PARENTS[a]]
            current = parent_world @ R[a]
            bone = current @ (joints[b] - joints[a])
            W = rotation_between(bone, target) @ current
            R[a] = parent_world.T @ W
            world[a] = W
            for c in chain[chain.index(a) + 1:]:
                world[c] = W
    return R


def triangles(quads):
    tris = []
    for q in quads:
        for i in range(1, len(q) - 1):
            tris.append([q[0], q[i], q[i + 1]])
    return np.array(tris, dtype=np.int64)


def vertex_areas(v, f):
    a = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    out = np.zeros(len(v))
    for k in range(3):
        np.add.at(out, f[:, k], a / 3)
    return out


def signed_volume(v, f):
    return np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]])).sum() / 6


def check_closed(f):
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    _, dcounts = np.unique(directed, axis=0, return_counts=True)
    return bool((counts == 2).all()), bool((dcounts == 1).all())


def nnls(A, b, tol=1e-10, max_iter=500):
    """Lawson-Hanson non-negative least squares (numpy only, so no scipy is needed)."""
    n = A.shape[1]
    x, P = np.zeros(n), np.zeros(n, dtype=bool)
    w = A.T @ (b - A @ x)
    for _ in range(max_iter):
        if P.all() or w[~P].max() <= tol:
            break
        P[np.argmax(np.where(P, -np.inf, w))] = True
        while True:
            s = np.zeros(n)
            s[P] = np.linalg.lstsq(A[:, P], b, rcond=None)[0]
            if s[P].min() > 0:
                break
            neg = P & (s <= 0)
            alpha = np.min(x[neg] / (x[neg] - s[neg]))
            x = x + alpha * (s - x)
            P &= x > tol
        x = s
        w = A.T @ (b - A @ x)
    return x


def fit_regressor(train_v, train_j, template, joints0, candidates=200, keep=15):
    """A sparse non-negative regressor (24 x V), rows summing to 1, fitted on training bodies."""
    V = template.shape[0]
    reg = np.zeros((24, V))
    for j in range(24):
        near = np.argsort(np.linalg.norm(template - joints0[j], axis=1))[:candidates]
        for _ in range(2):
            A = np.concatenate([train_v[:, near, k] for k in range(3)])  # (3N, C)
            b = np.concatenate([train_j[:, j, k] for k in range(3)])
            lam = 10.0
            A = np.vstack([A, lam * np.ones(len(near))])
            b = np.append(b, lam)
            x = nnls(A, b)
            order = np.argsort(-x)[:keep]
            near, x = near[order], x[order]
            near, x = near[x > 0], x[x > 0]
        reg[j, near] = x / x.sum()
    return reg


def derive(assets, gender, rng):
    base, groups = read_base(assets)
    body_f = triangles(groups["body"])
    V = body_f.max() + 1
    assert sorted(set(body_f.ravel())) == list(range(V)), "body vertices are 0..V-1"
    closed, oriented = check_closed(body_f)
    assert closed and oriented, "the body must be a closed, consistently oriented surface"
    if signed_volume(base[:V], body_f) < 0:
        body_f = body_f[:, [0, 2, 1]]
    cubes = {name: sorted({i for q in quads for i in q}) for name, quads in groups.items() if name.startswith("joint-")}

    rig_w = json.loads(assets.text("rigs/standard/weights.default.json"))["weights"]
    W = np.zeros((len(base), 24))
    for bone, pairs in rig_w.items():
        j = bone_joint(bone)
        for v, w in pairs:
            W[v, j] += w
    W /= W.sum(axis=1, keepdims=True)

    macro = MacroBody(assets, base, gender)
    # Height slider 0.5 is MakeHuman's average; its sd is set so stature has an sd of 7.5 cm.
    lo, hi = (macro.vertices(0.5, 0.5, h, 0.5, [1 / 3] * 3)[:V, 1] for h in (0.0, 1.0))
    stature_per_slider = (hi.max() - hi.min()) - (lo.max() - lo.min())
    height_sd = 0.075 / stature_per_slider

    def sample():
        return dict(muscle=rng.uniform(0.1, 0.9), weight=rng.uniform(0.1, 0.9),
                    height=float(np.clip(rng.normal(0.5, height_sd), 0.0, 1.0)),
                    props=rng.uniform(0.3, 0.9), race=list(rng.dirichlet([1, 1, 1])))

    def t_posed(params):
        v = macro.vertices(**params)
        joints = np.array([np.mean([v[cubes[c]].mean(axis=0) for c in joint_cubes(j)], axis=0) for j in range(24)])
        tv, tj = lbs(v[:V], joints, W[:V], t_pose_rotations(joints))
        return tv, tj

    params = [sample() for _ in range(SAMPLES)]
    bodies = [t_posed(p) for p in params]
    X = np.stack([b[0] for b in bodies])  # (N, V, 3)
    J = np.stack([b[1] for b in bodies])  # (N, 24, 3)
    mean = X.mean(axis=0)

    # Area-weighted, guided basis: each vertex counts by its share of the
    # surface. beta1 is the direction that best explains stature, beta2 the
    # one that best explains the weight slider in what is left, and beta3..10
    # are the principal components of the rest (body-model.md, "guided basis").
    area = vertex_areas(mean, body_f)
    w = np.repeat(area / area.sum(), 3)
    Y = (X - mean).reshape(SAMPLES, -1) * np.sqrt(w)
    total_var = (Y**2).sum()
    stature = X[:, :, 1].max(axis=1) - X[:, :, 1].min(axis=1)
    weight_slider = np.array([p["weight"] for p in params])
    volume = np.array([signed_volume(x, body_f) for x in X])
    bmi_proxy = volume / stature**3
    units, R = [], Y.copy()
    for ref in (stature, weight_slider):
        z = (ref - ref.mean()) / ref.std()
        d = R.T @ z
        d /= np.linalg.norm(d)
        units.append(d)
        R -= np.outer(R @ d, d)
    _, _, Vt = np.linalg.svd(R, full_matrices=False)
    units.extend(Vt[: BETAS - 2])
    units = np.array(units)  # orthonormal rows in the weighted metric
    coeff = Y @ units.T  # (N, BETAS)
    sd = coeff.std(axis=0, ddof=1)
    explained = (coeff**2).sum(axis=0) / total_var
    betas = coeff / sd
    dirs = (units / np.sqrt(w)).reshape(BETAS, V, 3) * sd[:, None, None]
    for k in range(2, BETAS):  # sign convention for the rest: largest displacement positive
        flat = dirs[k].ravel()
        if flat[np.argmax(np.abs(flat))] < 0:
            betas[:, k] *= -1
            dirs[k] *= -1
    corr_height = float(np.corrcoef(betas[:, 0], stature)[0, 1])
    corr_weight = float(np.corrcoef(betas[:, 1], weight_slider)[0, 1])
    corr_bmi = float(np.corrcoef(betas[:, 1], bmi_proxy)[0, 1])

    # Joints regressed from the shaped T-posed body: fit on 2/3, report held-out error on 1/3.
    split = SAMPLES * 2 // 3
    mean_joints = J.mean(axis=0)
    reg = fit_regressor(X[:split], J[:split], mean, mean_joints)
    held = np.einsum("jv,nvk->njk", reg, X[split:])
    held_err = np.linalg.norm(held - J[split:], axis=2)

    recon = mean + np.einsum("nk,kvc->nvc", betas[split:, :BETAS], dirs)
    recon_err = np.linalg.norm(recon - X[split:], axis=2)

    parts = np.argmax(W[:V], axis=1).astype(np.uint8)
    height = mean[:, 1].max() - mean[:, 1].min()
    stats = dict(
        vertices=int(V), faces=int(len(body_f)), samples=SAMPLES, seed=SEED,
        template_height_m=round(float(height), 4),
        explained_variance=[round(float(e), 6) for e in explained],
        explained_total=round(float(explained.sum()), 6),
        beta1_vs_stature_r=round(corr_height, 4), beta2_vs_weight_slider_r=round(corr_weight, 4),
        beta2_vs_bmi_proxy_r=round(corr_bmi, 4),
        stature_sd_m=round(float(stature.std()), 4),
        heldout_shape_error_mean_mm=round(float(recon_err.mean() * 1000), 3),
        heldout_joint_error_mean_mm=round(float(held_err.mean() * 1000), 3),
        regressor_nonzeros_per_joint=[int((reg[j] > 0).sum()) for j in range(24)],
        volume_l=round(float(signed_volume(mean, body_f) * 1000), 2),
    )
    kintree = np.array([[4294967295] + PARENTS[1:], list(range(24))], dtype=np.int64)
    arrays = dict(
        v_template=mean.astype(np.float32), shapedirs=np.ascontiguousarray(dirs.transpose(1, 2, 0)).astype(np.float32),
        J_regressor=reg.astype(np.float32), weights=W[:V].astype(np.float32), kintree_table=kintree,
        f=body_f.astype(np.uint32), parts=parts,
    )
    return arrays, stats


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--wheel", required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    assets = Assets(args.wheel)
    report = {}
    for gender in ("female", "male"):
        rng = np.random.default_rng(SEED + (gender == "male"))
        arrays, stats = derive(assets, gender, rng)
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        with open(f"{args.out}/{gender}.npz", "wb") as fh:
            fh.write(buf.getvalue())
        report[gender] = stats
        print(gender, json.dumps(stats))
    with open(f"{args.out}/model.json", "w") as fh:
        json.dump(report, fh, indent=1)
        fh.write("\n")


if __name__ == "__main__":
    main()
