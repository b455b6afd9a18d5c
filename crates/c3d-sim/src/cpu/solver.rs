//! CPU twins of the solver kernels, each read beside its shader:
//! `predict` ↔ shaders/predict.wgsl, `descent` ↔ shaders/descent.wgsl,
//! `collide` ↔ shaders/collide.wgsl (cloth and body contact),
//! `finalize` ↔ shaders/finalize.wgsl.
//! Bindings come in the shaders' `@binding` order. Per-vertex stages run in
//! parallel with rayon; a colour's vertices share no spring, so each reads
//! only positions that the colour does not write, as on the GPU.
#![allow(clippy::needless_range_loop)] // index loops mirror the shaders

use c3d_core::glam::{Vec3, Vec4, Vec4Swizzles};
use rayon::prelude::*;

use crate::cloth::{Constraint, MAX_CORRECTION_SPEED, PIN_RATE};
use crate::solver::{StepParams, FINALIZE_FIRST};

/// `gravity_share` in shaders/shared/step_params.wgsl.
pub fn gravity_share(dv: Vec3, g: Vec3, dt: f32) -> f32 {
    let g2 = g.dot(g);
    if g2 == 0.0 {
        return 0.0;
    }
    (dv.dot(g) / (dt * g2)).clamp(0.0, 1.0)
}

#[allow(clippy::too_many_arguments)]
pub fn predict(
    p: &StepParams,
    pos: &[Vec4],
    prev: &mut [Vec4],
    vel: &mut [Vec4],
    work: &mut [Vec4],
    body_from: &[Vec4],
    body_to: &[Vec4],
    attach: &[Vec4],
    body_now: &mut [Vec4],
    inertia: &mut [Vec4],
) {
    body_now.par_iter_mut().enumerate().take(p.body_vertices as usize).for_each(|(i, b)| {
        *b = body_from[i].xyz().lerp(body_to[i].xyz(), p.alpha).extend(0.0);
    });
    let g = Vec3::from_array(p.gravity);
    let finalize_first = p.flags & FINALIZE_FIRST != 0;
    (prev.par_iter_mut(), vel.par_iter_mut(), work.par_iter_mut(), inertia.par_iter_mut())
        .into_par_iter()
        .enumerate()
        .take(p.count as usize)
        .for_each(|(i, (pr, v, out, y))| {
            let x = pos[i];
            let (mut nv, mut share) = (v.xyz(), v.w);
            if finalize_first {
                let fresh = (x.xyz() - pr.xyz()) / p.dt / (1.0 + p.damping * p.dt);
                share = gravity_share(fresh - nv, g, p.dt);
                nv = fresh;
            }
            *pr = x;
            if x.w == 0.0 {
                *v = Vec4::ZERO;
                let a = attach[i];
                *out = if a.w >= 0.0 {
                    let b = a.w as usize;
                    (body_from[b].xyz().lerp(body_to[b].xyz(), p.alpha) + a.xyz()).extend(0.0)
                } else {
                    x
                };
                *y = *out;
                return;
            }
            *v = nv.extend(share);
            let keep = p.dt / (1.0 + p.drag * p.dt);
            *y = (x.xyz() + (nv + g * p.dt) * keep).extend(x.w);
            *out = (x.xyz() + (nv + g * (share * p.dt)) * keep).extend(x.w);
        });
}

/// One colour's vertices, one Newton step each (see shaders/descent.wgsl).
#[allow(clippy::too_many_arguments)]
pub fn descent(
    p: &StepParams,
    first: u32,
    count: u32,
    order: &[u32],
    work: &mut [Vec4],
    inertia: &[Vec4],
    offsets: &[u32],
    springs: &[Constraint],
    goal: &[Vec4],
    attach: &[Vec4],
    body_now: &[Vec4],
) {
    use c3d_core::glam::Mat3;
    let colour = &order[first as usize..(first + count) as usize];
    let read: &[Vec4] = work;
    let moved: Vec<(u32, Vec4)> = colour
        .par_iter()
        .filter_map(|&i| {
            let a = read[i as usize];
            if a.w == 0.0 {
                return None;
            }
            let x = a.xyz();
            let inert = 1.0 / (a.w * p.dt * p.dt);
            let mut f = (inertia[i as usize].xyz() - x) * inert;
            let mut h = Mat3::from_diagonal(Vec3::splat(inert));
            for c in &springs[offsets[i as usize] as usize..offsets[i as usize + 1] as usize] {
                let k = 1.0 / c.compliance;
                let d = x - read[c.j as usize].xyz();
                if c.rest == 0.0 {
                    f -= k * d;
                    h += Mat3::IDENTITY * k;
                    continue;
                }
                let l = d.length();
                if l < 1e-9 {
                    continue;
                }
                let n = d / l;
                let nn = Mat3::from_cols(n * n.x, n * n.y, n * n.z);
                f -= (k * (l - c.rest)) * n;
                h += nn * k + (Mat3::IDENTITY - nn) * (k * (1.0 - c.rest / l).max(0.0));
            }
            let g = goal[i as usize];
            if g.w > 0.0 {
                let at = attach[i as usize];
                let aim = if at.w >= 0.0 { body_now[at.w as usize].xyz() + at.xyz() } else { g.xyz() };
                let kp = g.w * PIN_RATE / a.w;
                f += kp * (aim - x);
                h += Mat3::IDENTITY * kp;
            }
            let (c0, c1, c2) = (h.y_axis.cross(h.z_axis), h.z_axis.cross(h.x_axis), h.x_axis.cross(h.y_axis));
            let det = h.x_axis.dot(c0);
            if det <= 0.0 {
                return None;
            }
            let mut dx = Vec3::new(c0.dot(f), c1.dot(f), c2.dot(f)) / det;
            let (len, most) = (dx.length(), MAX_CORRECTION_SPEED * p.dt);
            if len > most {
                dx *= most / len;
            }
            Some((i, (x + dx).extend(a.w)))
        })
        .collect();
    for (i, x) in moved {
        work[i as usize] = x;
    }
}

/// The shader's `closest` is the WGSL copy of this.
pub use c3d_core::geometry::closest_on_triangle;

#[allow(clippy::too_many_arguments)]
pub fn collide(
    p: &StepParams,
    work: &[Vec4],
    pos: &mut [Vec4],
    prev: &[Vec4],
    body_from: &[Vec4],
    body_to: &[Vec4],
    tris: &[[u32; 4]],
    candidates: &[[u32; 4]],
    body_now: &[Vec4],
    faces: &[[u32; 4]],
    layer_candidates: &[[u32; 4]],
    self_candidates: &[[u32; 4]],
) {
    let body_at = |v: u32| body_now[v as usize].xyz();
    pos.par_iter_mut().enumerate().take(p.count as usize).for_each(|(i, xi)| {
        let a = work[i];
        if a.w == 0.0 {
            *xi = a;
            return;
        }
        // Cloth contacts first, the body last: it has the final word.
        let y = self_contact(p, a.xyz(), work, faces, &self_candidates[i]);
        let y = layer_contact(p, y, work, faces, &layer_candidates[i]);
        *xi = body_contact(p, i, y, prev, body_from, body_to, tris, candidates, &body_at).extend(a.w);
    });
}

/// `body_contact` in collide.wgsl.
#[allow(clippy::too_many_arguments)]
fn body_contact(
    p: &StepParams,
    i: usize,
    x: Vec3,
    prev: &[Vec4],
    body_from: &[Vec4],
    body_to: &[Vec4],
    tris: &[[u32; 4]],
    candidates: &[[u32; 4]],
    body_at: &impl Fn(u32) -> Vec3,
) -> Vec3 {
    let (mut best, mut hit, mut normal, mut face) = (1e30f32, Vec3::ZERO, Vec3::ZERO, [0u32; 4]);
    for &t in &candidates[i] {
        if t >= p.body_tris {
            break;
        }
        let f = tris[t as usize];
        let (a, b, c) = (body_at(f[0]), body_at(f[1]), body_at(f[2]));
        let q = closest_on_triangle(x, [a, b, c]);
        let d2 = (x - q).dot(x - q);
        if d2 < best {
            best = d2;
            hit = q;
            normal = (b - a).cross(c - a).normalize();
            face = f;
        }
    }
    if best >= 1e30 {
        return x;
    }
    let depth = (x - hit).dot(normal);
    if depth >= p.margin {
        return x;
    }
    let f = face.map(|v| v as usize);
    let push = p.margin - depth;
    let mut y = x + normal * push;
    if depth < 0.0 {
        let t = (x - hit) - normal * depth;
        let tl = t.length();
        y -= t * (2.0 * p.margin / tl.max(1e-12)).min(1.0);
    }
    let motion = (body_to[f[0]].xyz() + body_to[f[1]].xyz() + body_to[f[2]].xyz()
        - body_from[f[0]].xyz()
        - body_from[f[1]].xyz()
        - body_from[f[2]].xyz())
        / 3.0;
    let body_step = motion / p.substeps.max(1) as f32;
    let rel = (y - prev[i].xyz()) - body_step;
    let tangential = rel - normal * rel.dot(normal);
    let tl = tangential.length();
    if tl > 0.0 {
        let cut = tl.min(p.friction * push.min(p.margin));
        y -= tangential * (cut / tl);
    }
    y
}

/// `FaceHit` in collide.wgsl: the nearest candidate cloth triangle.
struct FaceHit {
    dist2: f32,
    point: Vec3,
    normal: Vec3,
    tag: u32,
}

/// `nearest_face` in collide.wgsl.
fn nearest_face(x: Vec3, work: &[Vec4], faces: &[[u32; 4]], cand: &[u32; 4]) -> FaceHit {
    let mut hit = FaceHit { dist2: 1e30, point: Vec3::ZERO, normal: Vec3::ZERO, tag: 0 };
    for &t in cand {
        if t == u32::MAX {
            break;
        }
        let f = faces[(t & 0x7fff_ffff) as usize];
        let (a, b, c) = (work[f[0] as usize].xyz(), work[f[1] as usize].xyz(), work[f[2] as usize].xyz());
        let n = (b - a).cross(c - a);
        let q = closest_on_triangle(x, [a, b, c]);
        let d2 = (x - q).dot(x - q);
        if d2 < hit.dist2 && n.dot(n) > 0.0 {
            hit = FaceHit { dist2: d2, point: q, normal: n.normalize(), tag: t >> 31 };
        }
    }
    hit
}

/// `self_contact` in collide.wgsl.
fn self_contact(p: &StepParams, x: Vec3, work: &[Vec4], faces: &[[u32; 4]], cand: &[u32; 4]) -> Vec3 {
    let hit = nearest_face(x, work, faces, cand);
    if hit.dist2 >= 9.0 * p.layer_gap * p.layer_gap {
        return x;
    }
    let normal = if hit.tag == 1 { -hit.normal } else { hit.normal };
    let gap = 0.5 * p.layer_gap;
    let depth = (x - hit.point).dot(normal);
    if depth >= gap {
        return x;
    }
    x + normal * (gap - depth).min(2.0 * p.layer_gap)
}

/// `layer_contact` in collide.wgsl.
fn layer_contact(p: &StepParams, x: Vec3, work: &[Vec4], faces: &[[u32; 4]], cand: &[u32; 4]) -> Vec3 {
    let hit = nearest_face(x, work, faces, cand);
    if hit.dist2 >= 1e30 {
        return x;
    }
    let depth = (x - hit.point).dot(hit.normal);
    if depth >= p.layer_gap {
        return x;
    }
    let mut y = x + hit.normal * (p.layer_gap - depth);
    if depth < 0.0 {
        y = hit.point + hit.normal * p.layer_gap;
    }
    // Over or under the face only, not beside it: a weight ramping from 60°
    // to 45° between the offset and the normal (as the shader).
    let cos2 = depth * depth / hit.dist2.max(1e-20);
    y = x + (y - x) * ((cos2 - 0.25) * 4.0).clamp(0.0, 1.0);
    let step = y - x;
    let (len, most) = (step.length(), 2.0 * p.layer_gap);
    if len > most {
        y = x + step * (most / len);
    }
    y
}

pub fn finalize(p: &StepParams, pos: &[Vec4], prev: &[Vec4], vel: &mut [Vec4]) {
    vel.par_iter_mut().enumerate().take(p.count as usize).for_each(|(i, v)| {
        let x = pos[i];
        if x.w == 0.0 {
            *v = Vec4::ZERO;
            return;
        }
        let nv = (x.xyz() - prev[i].xyz()) / p.dt / (1.0 + p.damping * p.dt);
        *v = nv.extend(gravity_share(nv - v.xyz(), Vec3::from_array(p.gravity), p.dt));
    });
}
