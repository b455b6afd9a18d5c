//! CPU twin of shaders/implicit.wgsl: the implicit Euler step of the springs
//! by block-Jacobi preconditioned conjugate gradients. Read beside the
//! shader; each function is one entry point, its per-workgroup sums and
//! totals in the shader's lane order, so both executors add the same
//! numbers in the same order.
#![allow(clippy::needless_range_loop)] // index loops mirror the shader

use c3d_core::glam::{Mat3A, Vec3, Vec3A, Vec4, Vec4Swizzles};
use rayon::prelude::*;

use crate::cloth::{dihedral_simd, wrap_angle, Constraint, Hinge};
use crate::solver::{CgParams, StepParams};

/// Workgroup size of the shader.
pub const WG: usize = 64;

/// The CG vectors (one entry per vertex) and the partial sums.
#[derive(Clone, Debug, Default)]
pub struct CgState {
    pub res: Vec<Vec4>,
    pub pre: Vec<Vec4>,
    pub dir: Vec<Vec4>,
    pub prod: Vec<Vec4>,
    pub partials: Vec<f32>,
    pub dinv: Vec<Vec4>,
    /// The last iteration's direction (the shader's other buffer).
    pub dir_old: Vec<Vec4>,
    /// Per spring entry: (n, along), (across, length, the other end's
    /// index as bits, 0). The shader keeps (across, 0, 0, 0) and reads the
    /// other end and the length again; the twin keeps them here so that
    /// `init`'s rows and every `product` stream one array (same values).
    pub coef: Vec<Vec4>,
    /// Per hinge: ∇θ at its four vertices, w = h²·κ at the first and
    /// h²·κ·(θ − θ̄) at the second.
    pub hinge_grads: Vec<Vec4>,
    /// Per hinge: ∇θ·d this iteration.
    pub hinge_dots: Vec<f32>,
    /// Per hinge: h²·κ·∇θ·d, the factor `product` applies to each of its
    /// gradients (the shader's product multiplies it out per reference).
    pub hinge_scaled: Vec<f32>,
}

impl CgState {
    pub fn new(n: usize, springs: usize, hinges: usize, iterations: u32) -> CgState {
        let groups = n.div_ceil(WG);
        CgState {
            res: vec![Vec4::ZERO; n],
            pre: vec![Vec4::ZERO; n],
            dir: vec![Vec4::ZERO; n],
            prod: vec![Vec4::ZERO; n],
            partials: vec![0.0; partials_len(groups, iterations)],
            dinv: vec![Vec4::ZERO; 3 * n],
            dir_old: vec![Vec4::ZERO; n],
            coef: vec![Vec4::ZERO; 2 * springs],
            hinge_grads: vec![Vec4::ZERO; 4 * hinges],
            hinge_dots: vec![0.0; hinges],
            hinge_scaled: vec![0.0; hinges],
        }
    }
}

/// Length of the partial-sum array for `groups` workgroups.
pub fn partials_len(groups: usize, iterations: u32) -> usize {
    (2 * iterations as usize + 1) * groups.max(1)
}

/// The 64 lanes added in lane order (`write_partial`, and `totals` per component).
fn tree(lanes: [f32; WG]) -> f32 {
    lanes.iter().fold(0.0, |s, &v| s + v)
}

/// One component of `totals`: lane t adds partials t, t + 64, … in order,
/// then the lanes in lane order.
fn total(cg: &CgParams, partials: &[f32], base: usize) -> f32 {
    let mut lanes = [0.0f32; WG];
    for (t, lane) in lanes.iter_mut().enumerate() {
        let mut j = t;
        while j < cg.groups as usize {
            *lane += partials[base + j];
            j += WG;
        }
    }
    tree(lanes)
}

/// A pass over the vertices by workgroup, as the shader runs it: `group`
/// gets workgroup g's first vertex and a lane array to fill with each
/// vertex's term of a dot product (lanes past the last vertex stay 0), and
/// its sum in lane order goes to `sums[g]`. The sum is taken inside the
/// parallel pass, so no serial pass over the vertices follows it.
fn by_workgroup<T: Send>(
    chunks: impl IndexedParallelIterator<Item = T>,
    sums: &mut [f32],
    group: impl Fn(usize, T, &mut [f32; WG]) + Sync + Send,
) {
    chunks.zip(sums.par_iter_mut()).enumerate().for_each(|(g, (c, sum))| {
        let mut lanes = [0.0f32; WG];
        group(g * WG, c, &mut lanes);
        *sum = tree(lanes);
    });
}

/// Spring entry `e` as `init` cached it: `spring`'s values.
fn cached(coef: &[Vec4], e: usize) -> Spring {
    let (a, b) = (coef[2 * e], coef[2 * e + 1]);
    Spring { n: v3(a), along: a.w, across: b.x, len: b.y }
}

/// The twin's hot passes (`bend`, `init`, `hinge_dot`, `product`) compute in
/// glam's SIMD Vec3A: lane for lane the same IEEE operations as Vec3 (its
/// dot adds x, y, z in order, its cross takes the same products), so the
/// same bits in fewer instructions. This is the xyz of a Vec4.
fn v3(a: Vec4) -> Vec3A {
    Vec3A::from_vec4(a)
}

/// `Spring` / `spring` in the shader.
struct Spring {
    n: Vec3A,
    along: f32,
    across: f32,
    len: f32,
}

fn spring(prev: &[Vec4], x: Vec3A, c: &Constraint) -> Spring {
    let e = x - v3(prev[c.j as usize]);
    let len = e.length();
    let k = 1.0 / c.compliance;
    if len < 1e-9 {
        return Spring { n: Vec3A::ZERO, along: 0.0, across: k, len };
    }
    let across = k * (1.0 - c.rest / len).max(0.0);
    Spring { n: e / len, along: k - across, across, len }
}

fn apply(s: &Spring, v: Vec3A) -> Vec3A {
    s.n * (s.along * s.n.dot(v)) + s.across * v
}

fn precondition(dinv: &[Vec4], i: usize, r: Vec3) -> Vec3 {
    Vec3::new(dinv[3 * i].xyz().dot(r), dinv[3 * i + 1].xyz().dot(r), dinv[3 * i + 2].xyz().dot(r))
}

/// The rows of a vertex's diagonal block's inverse, by cofactors (the
/// shader's arithmetic in `init`). The block is m·I plus positive
/// semidefinite terms, so its determinant is at least m³; one below that
/// has cancelled in f32 (a stiff hinge's rank-one term), and the
/// diagonal's inverse preconditions instead.
fn block_inverse(a: Mat3A, m: f32) -> [Vec3A; 3] {
    let (c0, c1, c2) = (a.y_axis.cross(a.z_axis), a.z_axis.cross(a.x_axis), a.x_axis.cross(a.y_axis));
    let det = a.x_axis.dot(c0);
    if det >= m * m * m {
        [c0 / det, c1 / det, c2 / det]
    } else {
        [Vec3A::X / a.x_axis.x, Vec3A::Y / a.y_axis.y, Vec3A::Z / a.z_axis.z]
    }
}

/// `bend`: each hinge's angle and gradient at the substep's start, and
/// ∇θ·Δx of the solve's start.
pub fn bend(p: &StepParams, prev: &[Vec4], work: &[Vec4], hinges: &[Hinge], s: &mut CgState) {
    (s.hinge_grads.par_chunks_mut(4), s.hinge_dots.par_iter_mut()).into_par_iter().zip(hinges).for_each(
        |((out, dot), hg)| {
            let (theta, g) = dihedral_simd(hg.v.map(|v| v3(prev[v as usize])));
            let c = p.dt * p.dt * hg.stiffness;
            *dot = hinge_dot_of(g, hg.v, |j| v3(work[j]) - v3(prev[j]));
            out[0] = g[0].extend(c);
            out[1] = g[1].extend(c * wrap_angle(theta - hg.rest));
            out[2] = g[2].extend(0.0);
            out[3] = g[3].extend(0.0);
        },
    );
}

/// A hinge's ∇θ·u over its four vertices `v` (gradients `g`), with u at
/// each vertex from `at`, summed in the shader's order.
fn hinge_dot_of(g: [Vec3A; 4], v: [u32; 4], at: impl Fn(usize) -> Vec3A) -> f32 {
    let mut s = g[0].dot(at(v[0] as usize));
    for a in 1..4 {
        s += g[a].dot(at(v[a] as usize));
    }
    s
}

#[allow(clippy::too_many_arguments)]
pub fn init(
    p: &StepParams,
    prev: &[Vec4],
    work: &[Vec4],
    vel: &[Vec4],
    offsets: &[u32],
    springs: &[Constraint],
    hinge_offsets: &[u32],
    hinge_refs: &[u32],
    s: &mut CgState,
) {
    let n = p.count as usize;
    // The coefficient cache, per spring entry (entry e belongs to vertex
    // springs[e].i; a pinned vertex's entries are never read). Apart from
    // the rows so that no row allocates.
    s.coef.par_chunks_mut(2).zip(springs).for_each(|(out, c)| {
        let x = prev[c.i as usize];
        if x.w > 0.0 {
            let sp = spring(prev, v3(x), c);
            out[0] = sp.n.extend(sp.along);
            out[1] = Vec4::new(sp.across, sp.len, f32::from_bits(c.j), 0.0);
        }
    });
    let coef = &s.coef;
    let (grads, dots) = (&s.hinge_grads, &s.hinge_dots);
    let row = |i: usize, res: &mut Vec4, pre: &mut Vec4, dinv: &mut [Vec4]| -> f32 {
        let x = prev[i];
        if x.w <= 0.0 {
            (*res, *pre) = (Vec4::ZERO, Vec4::ZERO);
            dinv.fill(Vec4::ZERO);
            return 0.0;
        }
        let (h, h2, m) = (p.dt, p.dt * p.dt, 1.0 / x.w);
        let mut b = m * h * v3(vel[i]);
        let mut a = Mat3A::from_diagonal(Vec3::splat(m));
        let dxi = v3(work[i]) - v3(x);
        let mut adx = m * dxi;
        for e in offsets[i] as usize..offsets[i + 1] as usize {
            let (c, sp) = (&springs[e], cached(coef, e));
            b -= h2 * (1.0 / c.compliance) * (sp.len - c.rest) * sp.n;
            let o = sp.along * h2;
            a += Mat3A::from_cols(sp.n * (o * sp.n.x), sp.n * (o * sp.n.y), sp.n * (o * sp.n.z));
            a += Mat3A::from_diagonal(Vec3::splat(h2 * sp.across));
            let j = c.j as usize;
            adx += h2 * apply(&sp, dxi - (v3(work[j]) - v3(prev[j])));
        }
        for &r in &hinge_refs[hinge_offsets[i] as usize..hinge_offsets[i + 1] as usize] {
            let (r, h4) = (r as usize, r as usize & !3);
            let g = v3(grads[r]);
            let c = grads[h4].w;
            b -= grads[h4 + 1].w * g;
            a += Mat3A::from_cols(g * (c * g.x), g * (c * g.y), g * (c * g.z));
            adx += (c * dots[r >> 2]) * g;
        }
        let r = b - adx;
        let inv = block_inverse(a, m);
        let z = Vec3A::new(inv[0].dot(r), inv[1].dot(r), inv[2].dot(r));
        (*res, *pre) = (r.extend(0.0), z.extend(0.0));
        for k in 0..3 {
            dinv[k] = inv[k].extend(0.0);
        }
        r.dot(z)
    };
    let chunks = (s.res[..n].par_chunks_mut(WG), s.pre[..n].par_chunks_mut(WG), s.dinv[..3 * n].par_chunks_mut(3 * WG));
    by_workgroup(chunks.into_par_iter(), &mut s.partials[..n.div_ceil(WG)], |first, (res, pre, dinv), lanes| {
        for l in 0..res.len() {
            lanes[l] = row(first + l, &mut res[l], &mut pre[l], &mut dinv[3 * l..3 * l + 3]);
        }
    });
}

/// `product`; it also sets `dir` (from `pre` and `dir_old`). The caller
/// swaps `dir` and `dir_old` after `update`, as the shader's bind groups alternate.
/// This iteration's β (`beta_of` in the shader).
fn beta_of(cg: &CgParams, partials: &[f32]) -> f32 {
    let (k, g) = (cg.iter as usize, cg.groups as usize);
    if k == 0 {
        return 0.0;
    }
    let rz = total(cg, partials, 2 * k * g);
    let rz_before = total(cg, partials, 2 * (k - 1) * g);
    if rz_before > 0.0 {
        rz / rz_before
    } else {
        0.0
    }
}

/// `hinge_dot`: each hinge's ∇θ·d, d = z + β·d_old. The twin also sets
/// `dir` here, once per vertex, where the shader's `product` sets it (each
/// of its invocations recomputes its neighbours' d; the values are the
/// same), so that neither pass here recomputes it per neighbour.
pub fn hinge_dot(cg: &CgParams, hinges: &[Hinge], s: &mut CgState) {
    let beta = beta_of(cg, &s.partials);
    let (pre, old) = (&s.pre, &s.dir_old);
    s.dir.par_iter_mut().enumerate().for_each(|(j, d)| *d = (pre[j].xyz() + beta * old[j].xyz()).extend(0.0));
    let (dir, grads) = (&s.dir, &s.hinge_grads);
    (s.hinge_dots.par_iter_mut(), s.hinge_scaled.par_iter_mut()).into_par_iter().zip(hinges).enumerate().for_each(
        |(h, ((out, scaled), hg))| {
            let g = std::array::from_fn(|a| v3(grads[4 * h + a]));
            *out = hinge_dot_of(g, hg.v, |j| v3(dir[j]));
            *scaled = grads[4 * h].w * *out;
        },
    );
}

/// `product`, with the direction `hinge_dot` set.
pub fn product(
    p: &StepParams,
    cg: &CgParams,
    prev: &[Vec4],
    offsets: &[u32],
    hinge_offsets: &[u32],
    hinge_refs: &[u32],
    s: &mut CgState,
) {
    let (k, g, n) = (cg.iter as usize, cg.groups as usize, p.count as usize);
    let h2 = p.dt * p.dt;
    let (dir, coef, grads, scaled) = (&s.dir, &s.coef, &s.hinge_grads, &s.hinge_scaled);
    let row = |i: usize, out: &mut Vec4| -> f32 {
        let d = v3(dir[i]);
        let x = prev[i];
        if x.w <= 0.0 {
            *out = Vec4::ZERO;
            return 0.0;
        }
        let mut q = d / x.w;
        for e in offsets[i] as usize..offsets[i + 1] as usize {
            let j = coef[2 * e + 1].z.to_bits() as usize;
            q += h2 * apply(&cached(coef, e), d - v3(dir[j]));
        }
        for &r in &hinge_refs[hinge_offsets[i] as usize..hinge_offsets[i + 1] as usize] {
            let r = r as usize;
            q += scaled[r >> 2] * v3(grads[r]);
        }
        *out = q.extend(0.0);
        d.dot(q)
    };
    let at = (2 * k + 1) * g;
    by_workgroup(s.prod[..n].par_chunks_mut(WG), &mut s.partials[at..at + g], |first, out, lanes| {
        for l in 0..out.len() {
            lanes[l] = row(first + l, &mut out[l]);
        }
    });
}

pub fn update(p: &StepParams, cg: &CgParams, work: &mut [Vec4], s: &mut CgState) {
    let (k, g, n) = (cg.iter as usize, cg.groups as usize, p.count as usize);
    let rz = total(cg, &s.partials, 2 * k * g);
    let dq = total(cg, &s.partials, (2 * k + 1) * g);
    let rz0 = total(cg, &s.partials, 0);
    let alpha = if dq > 0.0 && rz > cg.tolerance * cg.tolerance * rz0 { rz / dq } else { 0.0 };
    let (dir, prod, dinv) = (&s.dir, &s.prod, &s.dinv);
    let at = 2 * (k + 1) * g;
    let chunks = (work[..n].par_chunks_mut(WG), s.res[..n].par_chunks_mut(WG), s.pre[..n].par_chunks_mut(WG));
    by_workgroup(chunks.into_par_iter(), &mut s.partials[at..at + g], |first, (x, res, pre), lanes| {
        for l in 0..x.len() {
            let i = first + l;
            x[l] = (x[l].xyz() + alpha * dir[i].xyz()).extend(x[l].w);
            let r = res[l].xyz() - alpha * prod[i].xyz();
            let z = precondition(dinv, i, r);
            res[l] = r.extend(0.0);
            pre[l] = z.extend(0.0);
            lanes[l] = r.dot(z);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The block of the skirt-hem vertex whose inverse went infinite in a
    /// dataset draw (a 3 µm-high triangle's hinge; logged from the run):
    /// f32's cofactors give a determinant of exactly 0 for it.
    #[test]
    fn a_block_that_cancels_is_inverted_by_its_diagonal() {
        let a = Mat3A::from_cols(
            Vec3A::new(84.17419, -0.21258868, 61.562008),
            Vec3A::new(-0.21258868, 0.0012749034, -0.15548582),
            Vec3A::new(61.562008, -0.15548582, 45.02426),
        );
        let det = a.x_axis.dot(a.y_axis.cross(a.z_axis));
        assert!(det < 1e-9, "the logged block cancels ({det})");
        let inv = block_inverse(a, 1e-3);
        assert!(inv.iter().all(|r| r.is_finite()));
        assert_eq!(inv[0], Vec3A::X / a.x_axis.x);
        // A well-conditioned block keeps its exact inverse.
        let b = Mat3A::from_cols(Vec3A::new(2.0, 0.5, 0.0), Vec3A::new(0.5, 1.0, 0.0), Vec3A::new(0.0, 0.0, 1.0));
        let inv = block_inverse(b, 0.5);
        let back = Mat3A::from_cols(inv[0], inv[1], inv[2]).transpose() * b;
        assert!(back.abs_diff_eq(Mat3A::IDENTITY, 1e-6), "{back:?}");
    }
}
