//! CPU twin of shaders/implicit.wgsl: the implicit Euler step of the springs
//! by block-Jacobi preconditioned conjugate gradients. Read beside the
//! shader; each function is one entry point, its per-workgroup sums and
//! totals in the shader's lane order, so both executors add the same
//! numbers in the same order.
#![allow(clippy::needless_range_loop)] // index loops mirror the shader

use c3d_core::glam::{Mat3, Vec3, Vec4, Vec4Swizzles};
use rayon::prelude::*;

use crate::cloth::{dihedral, wrap_angle, Constraint, Hinge};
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
    /// Per spring entry: (n, along), (across, 0, 0, 0).
    pub coef: Vec<Vec4>,
    /// Per hinge: ∇θ at its four vertices, w = h²·κ at the first and
    /// h²·κ·(θ − θ̄) at the second.
    pub hinge_grads: Vec<Vec4>,
    /// Per hinge: ∇θ·d this iteration.
    pub hinge_dots: Vec<f32>,
    /// Per vertex, this pass's term of a dot product (before its
    /// workgroup sum); reused so that no pass allocates.
    pub terms: Vec<f32>,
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
            terms: vec![0.0; n],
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

/// Per-workgroup sums of `values` into `out`.
fn workgroup_sums(values: &[f32], out: &mut [f32]) {
    for (g, chunk) in values.chunks(WG).enumerate() {
        let mut lanes = [0.0f32; WG];
        lanes[..chunk.len()].copy_from_slice(chunk);
        out[g] = tree(lanes);
    }
}

/// `Spring` / `spring` in the shader.
struct Spring {
    n: Vec3,
    along: f32,
    across: f32,
    len: f32,
}

fn spring(prev: &[Vec4], x: Vec3, c: &Constraint) -> Spring {
    let e = x - prev[c.j as usize].xyz();
    let len = e.length();
    let k = 1.0 / c.compliance;
    if len < 1e-9 {
        return Spring { n: Vec3::ZERO, along: 0.0, across: k, len };
    }
    let across = k * (1.0 - c.rest / len).max(0.0);
    Spring { n: e / len, along: k - across, across, len }
}

fn apply(s: &Spring, v: Vec3) -> Vec3 {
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
fn block_inverse(a: Mat3, m: f32) -> [Vec3; 3] {
    let (c0, c1, c2) = (a.y_axis.cross(a.z_axis), a.z_axis.cross(a.x_axis), a.x_axis.cross(a.y_axis));
    let det = a.x_axis.dot(c0);
    if det >= m * m * m {
        [c0 / det, c1 / det, c2 / det]
    } else {
        [Vec3::X / a.x_axis.x, Vec3::Y / a.y_axis.y, Vec3::Z / a.z_axis.z]
    }
}

/// `bend`: each hinge's angle and gradient at the substep's start, and
/// ∇θ·Δx of the solve's start.
pub fn bend(p: &StepParams, prev: &[Vec4], work: &[Vec4], hinges: &[Hinge], s: &mut CgState) {
    (s.hinge_grads.par_chunks_mut(4), s.hinge_dots.par_iter_mut()).into_par_iter().zip(hinges).for_each(
        |((out, dot), hg)| {
            let (theta, g) = dihedral(hg.v.map(|v| prev[v as usize].xyz()));
            let c = p.dt * p.dt * hg.stiffness;
            *dot = hinge_dot_of(g, hg.v, |j| work[j].xyz() - prev[j].xyz());
            out[0] = g[0].extend(c);
            out[1] = g[1].extend(c * wrap_angle(theta - hg.rest));
            out[2] = g[2].extend(0.0);
            out[3] = g[3].extend(0.0);
        },
    );
}

/// A hinge's ∇θ·u over its four vertices `v` (gradients `g`), with u at
/// each vertex from `at`, summed in the shader's order.
fn hinge_dot_of(g: [Vec3; 4], v: [u32; 4], at: impl Fn(usize) -> Vec3) -> f32 {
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
            let sp = spring(prev, x.xyz(), c);
            out[0] = sp.n.extend(sp.along);
            out[1] = Vec4::new(sp.across, 0.0, 0.0, 0.0);
        }
    });
    let (grads, dots) = (&s.hinge_grads, &s.hinge_dots);
    let rows = (&mut s.res[..n], &mut s.pre[..n], s.dinv[..3 * n].par_chunks_mut(3), &mut s.terms[..n]);
    rows.into_par_iter().enumerate().for_each(|(i, (res, pre, dinv, rz))| {
        let x = prev[i];
        if x.w <= 0.0 {
            (*res, *pre, *rz) = (Vec4::ZERO, Vec4::ZERO, 0.0);
            dinv.fill(Vec4::ZERO);
            return;
        }
        let (h, h2, m) = (p.dt, p.dt * p.dt, 1.0 / x.w);
        let mut b = m * h * vel[i].xyz();
        let mut a = Mat3::from_diagonal(Vec3::splat(m));
        let dxi = work[i].xyz() - x.xyz();
        let mut adx = m * dxi;
        for c in &springs[offsets[i] as usize..offsets[i + 1] as usize] {
            let sp = spring(prev, x.xyz(), c);
            b -= h2 * (1.0 / c.compliance) * (sp.len - c.rest) * sp.n;
            let o = sp.along * h2;
            a += Mat3::from_cols(sp.n * (o * sp.n.x), sp.n * (o * sp.n.y), sp.n * (o * sp.n.z));
            a += Mat3::from_diagonal(Vec3::splat(h2 * sp.across));
            let j = c.j as usize;
            adx += h2 * apply(&sp, dxi - (work[j].xyz() - prev[j].xyz()));
        }
        for &r in &hinge_refs[hinge_offsets[i] as usize..hinge_offsets[i + 1] as usize] {
            let (r, h4) = (r as usize, r as usize & !3);
            let g = grads[r].xyz();
            let c = grads[h4].w;
            b -= grads[h4 + 1].w * g;
            a += Mat3::from_cols(g * (c * g.x), g * (c * g.y), g * (c * g.z));
            adx += (c * dots[r >> 2]) * g;
        }
        let r = b - adx;
        let inv = block_inverse(a, m);
        let z = Vec3::new(inv[0].dot(r), inv[1].dot(r), inv[2].dot(r));
        (*res, *pre, *rz) = (r.extend(0.0), z.extend(0.0), r.dot(z));
        for k in 0..3 {
            dinv[k] = inv[k].extend(0.0);
        }
    });
    workgroup_sums(&s.terms[..n], &mut s.partials[..n.div_ceil(WG)]);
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
    s.hinge_dots.par_iter_mut().zip(hinges).enumerate().for_each(|(h, (out, hg))| {
        let g = std::array::from_fn(|a| grads[4 * h + a].xyz());
        *out = hinge_dot_of(g, hg.v, |j| dir[j].xyz());
    });
}

/// `product`, with the direction `hinge_dot` set.
#[allow(clippy::too_many_arguments)]
pub fn product(
    p: &StepParams,
    cg: &CgParams,
    prev: &[Vec4],
    offsets: &[u32],
    springs: &[Constraint],
    hinge_offsets: &[u32],
    hinge_refs: &[u32],
    s: &mut CgState,
) {
    let (k, g, n) = (cg.iter as usize, cg.groups as usize, p.count as usize);
    let h2 = p.dt * p.dt;
    let (dir, coef, grads, dots) = (&s.dir, &s.coef, &s.hinge_grads, &s.hinge_dots);
    (&mut s.prod[..n], &mut s.terms[..n]).into_par_iter().enumerate().for_each(|(i, (out, term))| {
        let d = dir[i].xyz();
        let x = prev[i];
        if x.w <= 0.0 {
            (*out, *term) = (Vec4::ZERO, 0.0);
            return;
        }
        let mut q = d / x.w;
        for e in offsets[i] as usize..offsets[i + 1] as usize {
            let a = coef[2 * e];
            let sp = Spring { n: a.xyz(), along: a.w, across: coef[2 * e + 1].x, len: 0.0 };
            q += h2 * apply(&sp, d - dir[springs[e].j as usize].xyz());
        }
        for &r in &hinge_refs[hinge_offsets[i] as usize..hinge_offsets[i + 1] as usize] {
            let r = r as usize;
            q += (grads[r & !3].w * dots[r >> 2]) * grads[r].xyz();
        }
        (*out, *term) = (q.extend(0.0), d.dot(q));
    });
    let at = (2 * k + 1) * g;
    workgroup_sums(&s.terms[..n], &mut s.partials[at..at + g]);
}

pub fn update(p: &StepParams, cg: &CgParams, work: &mut [Vec4], s: &mut CgState) {
    let (k, g, n) = (cg.iter as usize, cg.groups as usize, p.count as usize);
    let rz = total(cg, &s.partials, 2 * k * g);
    let dq = total(cg, &s.partials, (2 * k + 1) * g);
    let rz0 = total(cg, &s.partials, 0);
    let alpha = if dq > 0.0 && rz > cg.tolerance * cg.tolerance * rz0 { rz / dq } else { 0.0 };
    let (dir, prod, dinv) = (&s.dir, &s.prod, &s.dinv);
    (&mut work[..n], &mut s.res[..n], &mut s.pre[..n], &mut s.terms[..n]).into_par_iter().enumerate().for_each(
        |(i, (x, res, pre, rz))| {
            *x = (x.xyz() + alpha * dir[i].xyz()).extend(x.w);
            let r = res.xyz() - alpha * prod[i].xyz();
            let z = precondition(dinv, i, r);
            *res = r.extend(0.0);
            *pre = z.extend(0.0);
            *rz = r.dot(z);
        },
    );
    let at = 2 * (k + 1) * g;
    workgroup_sums(&s.terms[..n], &mut s.partials[at..at + g]);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The block of the skirt-hem vertex whose inverse went infinite in a
    /// dataset draw (a 3 µm-high triangle's hinge; logged from the run):
    /// f32's cofactors give a determinant of exactly 0 for it.
    #[test]
    fn a_block_that_cancels_is_inverted_by_its_diagonal() {
        let a = Mat3::from_cols(
            Vec3::new(84.17419, -0.21258868, 61.562008),
            Vec3::new(-0.21258868, 0.0012749034, -0.15548582),
            Vec3::new(61.562008, -0.15548582, 45.02426),
        );
        let det = a.x_axis.dot(a.y_axis.cross(a.z_axis));
        assert!(det < 1e-9, "the logged block cancels ({det})");
        let inv = block_inverse(a, 1e-3);
        assert!(inv.iter().all(|r| r.is_finite()));
        assert_eq!(inv[0], Vec3::X / a.x_axis.x);
        // A well-conditioned block keeps its exact inverse.
        let b = Mat3::from_cols(Vec3::new(2.0, 0.5, 0.0), Vec3::new(0.5, 1.0, 0.0), Vec3::new(0.0, 0.0, 1.0));
        let inv = block_inverse(b, 0.5);
        let back = Mat3::from_cols(inv[0], inv[1], inv[2]).transpose() * b;
        assert!(back.abs_diff_eq(Mat3::IDENTITY, 1e-6), "{back:?}");
    }
}
