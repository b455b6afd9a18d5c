"""c3d's GCVAE (paper §4.3 and supplementary §9): the static network,
SVAE, and the dynamic one, DVAE (the same network with doubled features, a
larger condition and no mask branch: `SVAE(..., dynamic=True)`).

Everything the network needs about the body graph comes from the arrays
`c3d model export-data` writes (see its --help): the graph's faces, and per
level of the segment-constrained hierarchy its edges, its pool table
(members of each coarser node, padded by repeating the first) and its
unpool table (each node's coarser node). So the same code runs on the open
body's 4,728-vertex graph and on a test's tiny grid.

Operators are limited to what the issue allows in the ONNX export: graph
convolutions gather a padded neighbour table and sum (Gather, Mul,
ReduceSum); pooling gathers the pool table and takes the max (Gather,
ReduceMax); unpooling gathers (copies). No sparse tensors, no scatter.

- Dual topology (paper §4.2, supplementary §9.2): skirts and dresses
  convolve over the skirt topology's neighbours (the inner legs joined;
  `levelL_skirt_edges`), the rest over the body's. Every network takes a
  `topology` input (B × 1: 0 body, 1 skirt); each convolution sums over
  the body's neighbours and adds, times that input, the skirt topology's
  correction on the rows where its neighbours differ (`skirt_rows`), so
  one exported graph serves both. Data without the skirt arrays has the
  body's topology only.
- Graph convolution: Chebyshev with K = 1, y = W0·x + W1·T1(L̂)·x, with
  L̂ = 2L/λmax − I and λmax taken as 2 (the usual bound for the normalised
  Laplacian L = I − D^-1/2 A D^-1/2), so T1(L̂)·x = −D^-1/2 A D^-1/2 x:
  each neighbour j of i weighs −1/sqrt(d_i d_j).
- Blocks are residual (a skip connection around every convolution).
- Conditioning Γ: an MLP autoencoder of cvar with one skip connection;
  its middle layer is cvar^z. It is trained first, then frozen. SVAE's
  cvar is (β, gender, γ); DVAE's adds θ over a 12-frame clip (4 × 72) and
  the garment code z_s from SVAE's encoder.
- Encoder Ψ(X̄, T̄): offsets and body vertices in, convolutions and max
  pooling down to one node per segment, a fully connected layer, then
  μ and log σ² of z ∈ R^128 and a branch regressing cvar^z.
- Decoder Φ(z, cvar^z): a fully connected layer to the coarsest level,
  unpooling by copying and convolutions up to the graph, then two
  branches: offsets (in metres, de-normalised inside the network) and
  the mask (a probability; SVAE only: a dynamic garment takes its static
  garment's mask).
"""
import numpy as np
import torch
from torch import nn

LATENT = 128
CVAR = 13  # β (10), gender (1), γ (2)
CVAR_Z = 32
CLIP = 4  # DVAE: θ of 4 frames, 3 apart
DVAE_CVAR = CVAR + CLIP * 72 + LATENT
DVAE_CVAR_Z = 64


def levels(data):
    """How many levels the npz's hierarchy has (level 0 is the graph)."""
    n = 0
    while f"level{n}_edges" in data:
        n += 1
    return n


def neighbour_table(edges, n):
    """The padded T1(L̂) table of a graph of `n` nodes and `edges` (E x 2):
    (indices n x K, weights n x K x 1), padding pointing at the node itself
    with weight 0."""
    nbrs = [[] for _ in range(n)]
    for a, b in np.asarray(edges, dtype=np.int64).reshape(-1, 2):
        if a != b:
            nbrs[a].append(b)
            nbrs[b].append(a)
    nbrs = [sorted(set(x)) for x in nbrs]
    deg = np.array([max(len(x), 1) for x in nbrs], np.float64)
    k = max(1, max(len(x) for x in nbrs))
    idx = np.tile(np.arange(n, dtype=np.int64)[:, None], (1, k))
    wts = np.zeros((n, k, 1), np.float32)
    for i, x in enumerate(nbrs):
        for s, j in enumerate(x):
            idx[i, s] = j
            wts[i, s, 0] = -1.0 / np.sqrt(deg[i] * deg[j])
    return idx, wts


def skirt_rows(idx, wts, sidx, swts):
    """Where the skirt topology's neighbour table differs from the body's
    (a few hundred rows of the graph's 4,728, around the seam and the
    bridge): (rows R, their skirt neighbours R x K' and weights R x K' x 1,
    and for every node 0, or 1 + its place in R), or Nones if no row
    differs. A convolution on the skirt topology is the body's plus a
    correction on those rows alone, gathered back into place: half the
    work of summing both tables in full, with no scatter."""
    def row(i, t, w):
        return sorted((int(j), float(x)) for j, x in zip(t[i], w[i, :, 0]) if x != 0.0)

    rows = [i for i in range(len(idx)) if row(i, idx, wts) != row(i, sidx, swts)]
    if not rows:
        return None, None, None, None
    k = max(1, max(len(row(i, sidx, swts)) for i in rows))
    r_idx = np.tile(np.array(rows, np.int64)[:, None], (1, k))
    r_wts = np.zeros((len(rows), k, 1), np.float32)
    for r, i in enumerate(rows):
        for s, (j, x) in enumerate(row(i, sidx, swts)):
            r_idx[r, s], r_wts[r, s, 0] = j, x
    where = np.zeros(len(idx), np.int64)
    where[rows] = np.arange(1, len(rows) + 1)
    return np.array(rows, np.int64), r_idx, r_wts, where


class Graph(nn.Module):
    """The hierarchy's tables, as buffers (they go into the ONNX graph as
    constants)."""

    def __init__(self, data):
        super().__init__()
        self.depth = levels(data)
        self.sizes = []
        self.skirt = []  # per level: whether the skirt topology differs there
        for level in range(self.depth):
            n = len(data[f"level{level}_segment"])
            self.sizes.append(n)
            idx, wts = neighbour_table(data[f"level{level}_edges"], n)
            self.register_buffer(f"nbr{level}", torch.from_numpy(idx))
            self.register_buffer(f"wts{level}", torch.from_numpy(wts))
            key = f"level{level}_skirt_edges"
            rows, sidx, swts, where = skirt_rows(idx, wts, *neighbour_table(data[key], n)) if key in data else [None] * 4
            self.skirt.append(rows is not None)
            if rows is not None:
                self.register_buffer(f"drows{level}", torch.from_numpy(rows))
                self.register_buffer(f"dnbr{level}", torch.from_numpy(sidx))
                self.register_buffer(f"dwts{level}", torch.from_numpy(swts))
                self.register_buffer(f"dmap{level}", torch.from_numpy(where))
            if level + 1 < self.depth:
                self.register_buffer(f"pool{level}", torch.from_numpy(data[f"level{level}_pool"].astype(np.int64)))
                self.register_buffer(f"unpool{level}", torch.from_numpy(data[f"level{level}_unpool"].astype(np.int64)))

    def buf(self, name, level):
        return getattr(self, f"{name}{level}")


def gather_nodes(x, index):
    """x (B, n, F) gathered at `index` (any shape of node indices):
    (B, *index.shape, F), as one Gather."""
    flat = torch.index_select(x, 1, index.reshape(-1))
    return flat.reshape((x.shape[0],) + tuple(index.shape) + (x.shape[2],))


class ChebConv(nn.Module):
    """K = 1: W0·x + W1·(T1(L̂)·x) + b over a padded neighbour table; T1
    over the body's or the skirt topology's neighbours as `topo` (B × 1 × 1)
    says."""

    def __init__(self, graph, level, fin, fout):
        super().__init__()
        self.graph, self.level = graph, level
        self.w0 = nn.Linear(fin, fout)
        self.w1 = nn.Linear(fin, fout, bias=False)

    def forward(self, x, topo):
        nbr, wts = self.graph.buf("nbr", self.level), self.graph.buf("wts", self.level)
        t1 = (gather_nodes(x, nbr) * wts).sum(dim=2)
        if self.graph.skirt[self.level]:
            g = self.graph
            rows, dnbr, dwts, dmap = (g.buf(k, self.level) for k in ("drows", "dnbr", "dwts", "dmap"))
            delta = (gather_nodes(x, dnbr) * dwts).sum(dim=2) - torch.index_select(t1, 1, rows)
            # Row 0 of the padded corrections is the zero the unchanged
            # rows gather.
            padded = torch.cat([delta[:, :1] * 0.0, delta], dim=1)
            t1 = t1 + topo * gather_nodes(padded, dmap)
        return self.w0(x) + self.w1(t1)


class Block(nn.Module):
    """A residual graph-convolution block: ELU(conv(x)) + skip(x)."""

    def __init__(self, graph, level, fin, fout):
        super().__init__()
        self.conv = ChebConv(graph, level, fin, fout)
        self.skip = nn.Identity() if fin == fout else nn.Linear(fin, fout, bias=False)

    def forward(self, x, topo):
        return torch.nn.functional.elu(self.conv(x, topo)) + self.skip(x)


def pool(graph, level, x):
    """Max over each coarser node's members: level → level + 1."""
    return gather_nodes(x, graph.buf("pool", level)).amax(dim=2)


def unpool(graph, level, x):
    """Copy each coarser node's features to its members: level + 1 → level."""
    return gather_nodes(x, graph.buf("unpool", level))


class Conditioning(nn.Module):
    """Γ: cvar → (cvar reconstructed, cvar^z), one skip connection."""

    def __init__(self, size=CVAR, code=CVAR_Z, hidden=64):
        super().__init__()
        self.a, self.b = nn.Linear(size, hidden), nn.Linear(hidden, code)
        self.c, self.d = nn.Linear(code, hidden), nn.Linear(hidden, size)

    def code(self, cvar):
        return self.b(torch.nn.functional.elu(self.a(cvar)))

    def forward(self, cvar):
        h = torch.nn.functional.elu(self.a(cvar))
        z = self.b(h)
        return self.d(torch.nn.functional.elu(self.c(z)) + h), z


def widths(depth, base=16, top=128):
    """Features per level: doubling from `base`, capped at `top`."""
    return [min(base * 2**level, top) for level in range(depth)]


class SVAE(nn.Module):
    """SVAE, or with `dynamic` DVAE: as the paper's, DVAE doubles the graph
    convolutions' features (here below the cap of 128 per node, which
    keeps both models within the issue's 20 MB), takes DVAE_CVAR
    conditioning numbers and has no mask branch."""

    def __init__(self, data, stats, base=16, dynamic=False):
        super().__init__()
        self.graph = Graph(data)
        self.dynamic = dynamic
        d = self.graph.depth
        w = widths(d, 2 * base if dynamic else base)
        self.w = w
        self.cvar_z = DVAE_CVAR_Z if dynamic else CVAR_Z
        self.gamma = Conditioning(DVAE_CVAR, DVAE_CVAR_Z, 256) if dynamic else Conditioning()
        # Normalisation (from the training rows): offsets by one scale,
        # body vertices by mean and scale, cvar by mean and std.
        for name, value in stats.items():
            self.register_buffer(name, torch.as_tensor(np.asarray(value, np.float32)))
        self.enc_in = Block(self.graph, 0, 6, w[0])
        self.enc = nn.ModuleList([Block(self.graph, level, w[level - 1], w[level]) for level in range(1, d)])
        coarse = self.graph.sizes[-1] * w[-1]
        self.enc_fc = nn.Linear(coarse, 256)
        self.mu, self.logvar = nn.Linear(256, LATENT), nn.Linear(256, LATENT)
        self.cvar_branch = nn.Sequential(nn.Linear(256, 64), nn.ELU(), nn.Linear(64, self.cvar_z))
        self.dec_fc = nn.Linear(LATENT + self.cvar_z, coarse)
        self.dec = nn.ModuleList([Block(self.graph, level, w[level + 1], w[level]) for level in reversed(range(d - 1))])
        self.dec_out = Block(self.graph, 0, w[0], w[0])
        self.offsets_head = ChebConv(self.graph, 0, w[0], 3)
        self.mask_head = None if dynamic else ChebConv(self.graph, 0, w[0], 1)

    def normalise_cvar(self, cvar):
        return (cvar - self.cvar_mean) / self.cvar_std

    def encode(self, offsets, body, cvar, topology):
        """(μ, log σ², regressed cvar^z) of garments given in metres, on
        the topology `topology` (B × 1) says."""
        topo = topology.reshape(-1, 1, 1)
        x = torch.cat([offsets / self.offset_scale, (body - self.body_mean) / self.body_scale], dim=2)
        h = self.enc_in(x, topo)
        for level, block in enumerate(self.enc, start=1):
            h = block(pool(self.graph, level - 1, h), topo)
        h = torch.nn.functional.elu(self.enc_fc(h.reshape(h.shape[0], -1)))
        return self.mu(h), self.logvar(h), self.cvar_branch(h)

    def decode(self, z, cvar, topology):
        """(offsets in metres, mask probability) from z and raw cvar on the
        topology `topology` (B × 1) says; DVAE's mask is None."""
        topo = topology.reshape(-1, 1, 1)
        cz = self.gamma.code(self.normalise_cvar(cvar))
        h = self.dec_fc(torch.cat([z, cz], dim=1))
        h = torch.nn.functional.elu(h).reshape(z.shape[0], self.graph.sizes[-1], self.w[-1])
        for k, block in enumerate(self.dec):
            level = self.graph.depth - 2 - k
            h = block(unpool(self.graph, level, h), topo)
        h = self.dec_out(h, topo)
        offsets = self.offsets_head(h, topo) * self.offset_scale
        if self.mask_head is None:
            return offsets, None
        mask = torch.sigmoid(self.mask_head(h, topo)[..., 0])
        return offsets, mask


class Decoder(nn.Module):
    """What is exported: (z, cvar, topology) → (offsets, mask), or DVAE's
    (z, cvar, topology) → offsets."""

    def __init__(self, svae):
        super().__init__()
        self.svae = svae

    def forward(self, z, cvar, topology):
        offsets, mask = self.svae.decode(z, cvar, topology)
        return offsets if mask is None else (offsets, mask)


class Encoder(nn.Module):
    """What is exported: (offsets, body, cvar, topology) → (μ, log σ²,
    cvar^z)."""

    def __init__(self, svae):
        super().__init__()
        self.svae = svae

    def forward(self, offsets, body, cvar, topology):
        return self.svae.encode(offsets, body, cvar, topology)


def face_normals(positions, faces):
    """Unit normals (B, F, 3) of faces (F x 3) over positions (B, n, 3)."""
    a, b, c = (positions[:, faces[:, k]] for k in range(3))
    n = torch.linalg.cross(b - a, c - a, dim=2)
    return n / n.norm(dim=2, keepdim=True).clamp_min(1e-12)


def vertex_normals(positions, faces):
    """Area-weighted unit vertex normals (training only: it scatters)."""
    a, b, c = (positions[:, faces[:, k]] for k in range(3))
    fn = torch.linalg.cross(b - a, c - a, dim=2)
    out = torch.zeros_like(positions)
    for k in range(3):
        out.index_add_(1, faces[:, k], fn)
    return out / out.norm(dim=2, keepdim=True).clamp_min(1e-12)
