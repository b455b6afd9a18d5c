//! CPU twins of the solver kernels, each read beside its shader:
//! `predict` ↔ shaders/predict.wgsl (the implicit solve is in `cpu::implicit`),
//! `collide` ↔ shaders/collide.wgsl (soft pins, cloth and body contact),
//! `finalize` ↔ shaders/finalize.wgsl.
//! Bindings come in the shaders' `@binding` order. Per-vertex stages run in
//! parallel with rayon.
#![allow(clippy::needless_range_loop)] // index loops mirror the shaders

use c3d_core::glam::{Vec3, Vec4, Vec4Swizzles};
use rayon::prelude::*;

use c3d_core::geometry::{closest_feature, Feature, EDGE, FACE};

use crate::cloth::PIN_RATE;
use crate::solver::{StepParams, FINALIZE_FIRST};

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
    tris: &[[u32; 4]],
) {
    body_now.par_iter_mut().enumerate().take(p.body_vertices as usize).for_each(|(i, b)| {
        *b = body_from[i].xyz().lerp(body_to[i].xyz(), p.alpha).extend(0.0);
    });
    let g = Vec3::from_array(p.gravity);
    let finalize_first = p.flags & FINALIZE_FIRST != 0;
    (prev.par_iter_mut(), vel.par_iter_mut(), work.par_iter_mut())
        .into_par_iter()
        .enumerate()
        .take(p.count as usize)
        .for_each(|(i, (pr, v, out))| {
            let x = pos[i];
            let mut nv = v.xyz();
            if finalize_first {
                nv = (x.xyz() - pr.xyz()) / p.dt / (1.0 + p.damping * p.dt);
            }
            *pr = x;
            if x.w == 0.0 {
                *v = Vec4::ZERO;
                let a = attach[i];
                *out = if a.w >= 0.0 {
                    attached(a, tris, |v| body_from[v as usize].xyz().lerp(body_to[v as usize].xyz(), p.alpha))
                        .extend(0.0)
                } else {
                    x
                };
                return;
            }
            let coast = nv / (1.0 + p.drag * p.dt);
            nv = (nv + g * p.dt) / (1.0 + p.drag * p.dt);
            *v = nv.extend(0.0);
            *out = (x.xyz() + coast * p.dt).extend(x.w);
        });
}

/// `attached` in shaders/shared/attach.wgsl: the position of an attachment
/// `a` ((u, v) on body triangle w's plane, raised by z along its unit
/// normal) on the body `body_at`.
pub fn attached(a: Vec4, tris: &[[u32; 4]], body_at: impl Fn(u32) -> Vec3) -> Vec3 {
    let t = tris[a.w as usize];
    let p0 = body_at(t[0]);
    let (e1, e2) = (body_at(t[1]) - p0, body_at(t[2]) - p0);
    let n = e1.cross(e2).normalize();
    p0 + e1 * a.x + e2 * a.y + n * a.z
}

/// The attachment (`attached`'s a) of a point `p` to body triangle
/// `[p0, p1, p2]` numbered `t`: p's foot in the triangle's plane in
/// (unclamped) barycentric coordinates, and its height along the unit
/// normal. None for a degenerate triangle.
pub fn attachment_on(p: Vec3, [p0, p1, p2]: [Vec3; 3], t: u32) -> Option<Vec4> {
    let (e1, e2) = (p1 - p0, p2 - p0);
    let n = e1.cross(e2).normalize_or_zero();
    let (a11, a12, a22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let det = a11 * a22 - a12 * a12;
    if n == Vec3::ZERO || det <= 1e-6 * a11 * a22 {
        return None;
    }
    let q = p - p0;
    let height = q.dot(n);
    let foot = q - height * n;
    let (b1, b2) = (foot.dot(e1), foot.dot(e2));
    Some(Vec4::new((a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det, height, t as f32))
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
    goal: &[Vec4],
    attach: &[Vec4],
    self_candidates: &[[u32; 4]],
    normals: &BodyNormals,
    stretch: &StretchEdges,
) {
    let body_at = |v: u32| body_now[v as usize].xyz();
    pos.par_iter_mut().enumerate().take(p.count as usize).for_each(|(i, xi)| {
        let a = work[i];
        if a.w == 0.0 {
            *xi = a;
            return;
        }
        let mut x = strain_limit(p, i, a.xyz(), a.w, work, stretch);
        let g = goal[i];
        if g.w > 0.0 {
            let at = attach[i];
            let target = if at.w >= 0.0 { attached(at, tris, body_at) } else { g.xyz() };
            x += (target - x) / (1.0 + 1.0 / (g.w * PIN_RATE * p.dt * p.dt));
        }
        // Cloth contacts first, the body last: it has the final word.
        let y = self_contact(p, x, work, faces, &self_candidates[i]);
        let y = layer_contact(p, y, work, faces, &layer_candidates[i]);
        *xi = body_contact(p, i, y, prev, body_from, body_to, tris, candidates, &body_at, normals).extend(a.w);
    });
}

/// limit.wgsl: one Jacobi pass of the strain limit over every vertex, from
/// `work` into `out`.
pub fn limit(p: &StepParams, work: &[Vec4], out: &mut [Vec4], stretch: &StretchEdges) {
    out.par_iter_mut().enumerate().take(p.count as usize).for_each(|(i, o)| {
        let a = work[i];
        *o = if a.w == 0.0 { a } else { strain_limit(p, i, a.xyz(), a.w, work, stretch).extend(a.w) };
    });
}

/// The cloth's stretch edges by vertex, for the strain limit: bindings 16
/// and 17 of collide.wgsl ([`crate::cloth::Cloth::stretch_offsets`]).
pub struct StretchEdges<'a> {
    pub offsets: &'a [u32],
    /// (the other end, its rest length's bits).
    pub edges: &'a [[u32; 2]],
}

/// `strain_limit` in shaders/shared/strain_limit.wgsl: vertex i at x (inverse mass w) moved by
/// the mean correction of its stretch edges longer than (1 + max_stretch) ×
/// rest, against the other ends' `work` positions.
pub fn strain_limit(p: &StepParams, i: usize, x: Vec3, w: f32, work: &[Vec4], stretch: &StretchEdges) -> Vec3 {
    if p.max_stretch <= 0.0 {
        return x;
    }
    let (mut sum, mut count) = (Vec3::ZERO, 0u32);
    for e in &stretch.edges[stretch.offsets[i] as usize..stretch.offsets[i + 1] as usize] {
        let other = work[e[0] as usize];
        let longest = (1.0 + p.max_stretch) * f32::from_bits(e[1]);
        let d = other.xyz() - x;
        let len = d.length();
        if len > longest {
            sum += d * ((len - longest) / len * w / (w + other.w));
            count += 1;
        }
    }
    if count == 0 {
        return x;
    }
    x + sum / count as f32
}

/// The body's pseudo-normals for the collision kernel: per body vertex
/// (frame start, end), per body triangle its edges' (start e0 e1 e2, end
/// e0 e1 e2). Bindings 16 and 17 of collide.wgsl.
pub struct BodyNormals<'a> {
    pub vertex: &'a [Vec4],
    pub edge: &'a [Vec4],
    /// Per body triangle the triangle across each edge (binding 18,
    /// `body_adjacent`; `u32::MAX` on a boundary).
    pub adjacent: &'a [[u32; 3]],
}

impl BodyNormals<'_> {
    /// `pseudo_normal` in collide.wgsl.
    fn at(&self, t: u32, f: [u32; 4], [a, b, c]: [Vec3; 3], feature: Feature, s: f32) -> Vec3 {
        if feature == FACE {
            return (b - a).cross(c - a).normalize();
        }
        if feature >= EDGE {
            let k = (6 * t + feature - EDGE) as usize;
            return self.edge[k].xyz().lerp(self.edge[k + 3].xyz(), s).normalize();
        }
        let v = 2 * f[feature as usize] as usize;
        self.vertex[v].xyz().lerp(self.vertex[v + 1].xyz(), s).normalize()
    }
}

/// `inside_at_start` in collide.wgsl.
#[allow(clippy::too_many_arguments)]
fn inside_at_start(
    p: &StepParams,
    i: usize,
    prev: &[Vec4],
    body_from: &[Vec4],
    body_to: &[Vec4],
    tris: &[[u32; 4]],
    candidates: &[[u32; 4]],
    normals: &BodyNormals,
) -> bool {
    let s0 = (p.alpha - 1.0 / p.substeps.max(1) as f32).max(0.0);
    let x0 = prev[i].xyz();
    let (mut best, mut side) = (1e30f32, 1.0f32);
    for &t in &candidates[i] {
        if t >= p.body_tris {
            break;
        }
        let f = tris[t as usize];
        let at = |v: u32| body_from[v as usize].xyz().lerp(body_to[v as usize].xyz(), s0);
        let corners = [at(f[0]), at(f[1]), at(f[2])];
        let h = closest_feature(x0, corners);
        let d2 = (x0 - h.0).dot(x0 - h.0);
        if d2 < best {
            best = d2;
            side = (x0 - h.0).dot(normals.at(t, f, corners, h.1, s0));
        }
    }
    best < 1e30 && side < 0.0
}

/// `WALK_STEPS` in collide.wgsl.
const WALK_STEPS: u32 = 8;

/// `FAN_MOST` in collide.wgsl.
const FAN_MOST: u32 = 12;

/// `corner_of` in collide.wgsl: which corner of `f` is body vertex `v` (3: none).
fn corner_of(f: [u32; 4], v: u32) -> u32 {
    (0..3).find(|&k| f[k as usize] == v).unwrap_or(3)
}

/// `walk` in collide.wgsl: from triangle `t` (closest point `h` to `x`),
/// to the nearest triangle across the edge that point lies on, or round
/// the fan of the corner it is, while that one's closest point is nearer.
fn walk(
    p: &StepParams,
    x: Vec3,
    mut t: u32,
    mut h: (Vec3, Feature),
    tris: &[[u32; 4]],
    adjacent: &[[u32; 3]],
    corners: &impl Fn([u32; 4]) -> [Vec3; 3],
) -> (u32, (Vec3, Feature)) {
    let mut best = (x - h.0).dot(x - h.0);
    for _ in 0..WALK_STEPS {
        if h.1 == FACE {
            break;
        }
        let mut next = None;
        let mut keep_nearer = |u: u32| {
            let hu = closest_feature(x, corners(tris[u as usize]));
            let d2 = (x - hu.0).dot(x - hu.0);
            if d2 < best {
                best = d2;
                next = Some((u, hu));
            }
        };
        if h.1 >= EDGE {
            let u = adjacent[t as usize][(h.1 - EDGE) as usize];
            if u < p.body_tris {
                keep_nearer(u);
            }
        } else {
            let v = tris[t as usize][h.1 as usize];
            for way in 0..2 {
                let (mut u, mut c, mut closed) = (t, h.1, false);
                for _ in 0..FAN_MOST {
                    let k = if way == 0 { c } else { (c + 2) % 3 };
                    let w = adjacent[u as usize][k as usize];
                    if w >= p.body_tris || w == t {
                        closed = w == t;
                        break;
                    }
                    let cw = corner_of(tris[w as usize], v);
                    if cw == 3 {
                        break;
                    }
                    keep_nearer(w);
                    (u, c) = (w, cw);
                }
                if closed {
                    break;
                }
            }
        }
        let Some(n) = next else { break };
        (t, h) = n;
    }
    (t, h)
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
    normals: &BodyNormals,
) -> Vec3 {
    let corners = |f: [u32; 4]| [body_at(f[0]), body_at(f[1]), body_at(f[2])];
    let (mut best, mut hit, mut tri) = (1e30f32, (Vec3::ZERO, FACE), 0u32);
    for &t in &candidates[i] {
        if t >= p.body_tris {
            break;
        }
        let h = closest_feature(x, corners(tris[t as usize]));
        let d2 = (x - h.0).dot(x - h.0);
        if d2 < best {
            (best, hit, tri) = (d2, h, t);
        }
    }
    if best >= 1e30 {
        return x;
    }
    (tri, hit) = walk(p, x, tri, hit, tris, normals.adjacent, &corners);
    let f = tris[tri as usize];
    let normal = normals.at(tri, f, corners(f), hit.1, p.alpha);
    let depth = (x - hit.0).dot(normal);
    if depth >= p.margin {
        return x;
    }
    let f = f.map(|v| v as usize);
    let motion = (body_to[f[0]].xyz() + body_to[f[1]].xyz() + body_to[f[2]].xyz()
        - body_from[f[0]].xyz()
        - body_from[f[1]].xyz()
        - body_from[f[2]].xyz())
        / 3.0;
    let body_step = motion / p.substeps.max(1) as f32;
    let mut y = x + normal * (p.margin - depth);
    if depth < 0.0 {
        y = hit.0 + normal * p.margin;
        let mut most = (x - prev[i].xyz() - body_step).length() + p.margin;
        if inside_at_start(p, i, prev, body_from, body_to, tris, candidates, normals) {
            most += p.margin;
        }
        let step = y - x;
        y = x + step * (most / step.length().max(1e-12)).min(1.0);
    }
    let rel = (y - prev[i].xyz()) - body_step;
    let tangential = rel - normal * rel.dot(normal);
    let tl = tangential.length();
    if tl > 0.0 {
        let cut = tl.min(p.friction * (p.margin - depth).min(p.margin));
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
    past: f32,
}

/// How far `x` lies past the farthest open edge of the triangle `[a, b, c]`
/// (bit k of `open` for the edge from corner k to corner k + 1), measured
/// in the triangle's plane, outward from it; negative within all of them or
/// with no open edge. `past_open_edge` in collide.wgsl.
pub fn past_open_edge(x: Vec3, [a, b, c]: [Vec3; 3], n: Vec3, open: u32) -> f32 {
    let mut past = -1.0f32;
    for (k, (p0, p1)) in [(a, b), (b, c), (c, a)].into_iter().enumerate() {
        if open & (1 << k) != 0 {
            past = past.max((x - p0).dot((p1 - p0).cross(n).normalize_or_zero()));
        }
    }
    past
}

/// `nearest_face` in collide.wgsl.
fn nearest_face(x: Vec3, work: &[Vec4], faces: &[[u32; 4]], cand: &[u32; 4]) -> FaceHit {
    let mut hit = FaceHit { dist2: 1e30, point: Vec3::ZERO, normal: Vec3::ZERO, tag: 0, past: -1.0 };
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
            let normal = n.normalize();
            let past = if f[3] == 0 { -1.0 } else { past_open_edge(x, [a, b, c], normal, f[3]) };
            hit = FaceHit { dist2: d2, point: q, normal, tag: t >> 31, past };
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

/// `LAYER_REACH` in collide.wgsl: layering judges inner faces within
/// this many gaps (quality's `inside_inner` too).
pub const LAYER_REACH: f32 = 5.0;

/// `layer_contact` in collide.wgsl.
fn layer_contact(p: &StepParams, x: Vec3, work: &[Vec4], faces: &[[u32; 4]], cand: &[u32; 4]) -> Vec3 {
    let hit = nearest_face(x, work, faces, cand);
    if hit.dist2 >= LAYER_REACH * LAYER_REACH * p.layer_gap * p.layer_gap {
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
    y = x + (y - x) * ((cos2 - 0.25) * 4.0).clamp(0.0, 1.0) * beside_open_edge(hit.past);
    let step = y - x;
    let (len, most) = (step.length(), 2.0 * p.layer_gap);
    if len > most {
        y = x + step * (most / len);
    }
    y
}

/// The weight of a layering push by how far the vertex lies past the inner
/// garment's open edge ([`past_open_edge`]): all of it up to the edge, none
/// from [`OPEN_EDGE_RAMP`] beyond. A top that hugs the body just above a
/// waistband lies inward of the waistband's plane, and its offset from the
/// edge points along the normal, so the angle alone took it for a vertex
/// under the trousers and snapped it down onto the edge: the ring above the
/// waistband stretched 50 %. `beside_open_edge` in collide.wgsl.
pub fn beside_open_edge(past: f32) -> f32 {
    (1.0 - past / OPEN_EDGE_RAMP).clamp(0.0, 1.0)
}

/// The width of [`beside_open_edge`]'s ramp, m: a ramp, not a cut, so that
/// roundings can't flip the decision between GPU and CPU.
pub const OPEN_EDGE_RAMP: f32 = 0.001;

pub fn finalize(p: &StepParams, pos: &[Vec4], prev: &[Vec4], vel: &mut [Vec4]) {
    vel.par_iter_mut().enumerate().take(p.count as usize).for_each(|(i, v)| {
        let x = pos[i];
        if x.w == 0.0 {
            *v = Vec4::ZERO;
            return;
        }
        let nv = (x.xyz() - prev[i].xyz()) / p.dt;
        *v = (nv / (1.0 + p.damping * p.dt)).extend(0.0);
    });
}
#[cfg(test)]
mod tests {
    use super::*;
    use c3d_core::geometry::{edge_neighbours, pseudo_normals};

    /// A 0.2 m cube centred on the origin, outward wound. Its top (y = 0.1)
    /// is split along the diagonal from (x, z) = (−, −) to (+, +): face 0
    /// holds z ≥ x, face 1 z ≤ x. Faces 2 and 3 are the side x = +0.1, face 3
    /// holding its top edge from z = −0.1 to +0.1.
    fn cube() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let v: Vec<Vec3> = (0..8)
            .map(|b| Vec3::new((b & 1) as f32, ((b >> 1) & 1) as f32, ((b >> 2) & 1) as f32) * 0.2 - 0.1)
            .collect();
        let id = |x: u32, y: u32, z: u32| x | (y << 1) | (z << 2);
        // Each quad's corners in turn; split along its first corner's diagonal.
        let quads = [
            [id(0, 1, 0), id(0, 1, 1), id(1, 1, 1), id(1, 1, 0)],
            [id(1, 0, 0), id(1, 0, 1), id(1, 1, 1), id(1, 1, 0)],
            [id(0, 0, 0), id(0, 0, 1), id(1, 0, 1), id(1, 0, 0)],
            [id(0, 0, 0), id(0, 0, 1), id(0, 1, 1), id(0, 1, 0)],
            [id(0, 0, 0), id(0, 1, 0), id(1, 1, 0), id(1, 0, 0)],
            [id(0, 0, 1), id(0, 1, 1), id(1, 1, 1), id(1, 0, 1)],
        ];
        let mut faces = Vec::new();
        for q in quads {
            for mut f in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
                let [a, b, c] = f.map(|i| v[i as usize]);
                if (b - a).cross(c - a).dot(a + b + c) < 0.0 {
                    f.swap(1, 2);
                }
                faces.push(f);
            }
        }
        (v, faces)
    }

    /// The step of these tests: one substep of 1/900 s, no friction, a 2 mm
    /// margin and a 5 mm layer gap, beside a static body.
    fn params(body_tris: u32, body_vertices: u32) -> StepParams {
        StepParams {
            gravity: [0.0; 3],
            dt: 1.0 / 900.0,
            drag: 0.0,
            damping: 0.0,
            margin: 0.002,
            friction: 0.0,
            alpha: 1.0,
            count: 1,
            body_tris,
            substeps: 1,
            flags: 0,
            body_vertices,
            layer_gap: 0.005,
            cloth_faces: 0,
            max_stretch: 0.0,
            pad0: 0,
            pad1: 0,
            pad2: 0,
        }
    }

    /// `collide` on one cloth vertex moving from `x0` to `x` beside the static
    /// cube, with the body candidates `candidates`; no friction.
    fn contact(x0: Vec3, x: Vec3, candidates: [u32; 4]) -> Vec3 {
        let (v, faces) = cube();
        contact_on(&v, &faces, x0, x, candidates)
    }

    /// `contact` beside the static body (`v`, `faces`).
    fn contact_on(v: &[Vec3], faces: &[[u32; 3]], x0: Vec3, x: Vec3, candidates: [u32; 4]) -> Vec3 {
        let adjacent = edge_neighbours(faces);
        let (vn, en) = pseudo_normals(v, faces, &adjacent);
        let vertex: Vec<Vec4> = vn.iter().flat_map(|n| [n.extend(0.0); 2]).collect();
        let edge: Vec<Vec4> =
            en.iter().flat_map(|e| [e[0], e[1], e[2], e[0], e[1], e[2]].map(|n| n.extend(0.0))).collect();
        let body: Vec<Vec4> = v.iter().map(|p| p.extend(0.0)).collect();
        let tris: Vec<[u32; 4]> = faces.iter().map(|f| [f[0], f[1], f[2], 0]).collect();
        let p = params(tris.len() as u32, v.len() as u32);
        let none = [u32::MAX; 4];
        let mut pos = [Vec4::ZERO];
        let stretch = StretchEdges { offsets: &[0, 0], edges: &[] };
        collide(
            &p,
            &[x.extend(1.0)],
            &mut pos,
            &[x0.extend(1.0)],
            &body,
            &body,
            &tris,
            &[candidates],
            &body,
            &[],
            &[none],
            &[Vec4::ZERO],
            &[Vec4::new(0.0, 0.0, 0.0, -1.0)],
            &[none],
            &BodyNormals { vertex: &vertex, edge: &edge, adjacent: &adjacent },
            &stretch,
        );
        pos[0].xyz()
    }

    /// A vertex 3 mm above the cube's top whose only candidates are the
    /// side x = +0.1 (its candidates found when it was there) reads 26 mm
    /// "behind" the side's top edge 4 cm away, whose pseudo-normal points
    /// up and out at 45°, and inside at the substep's start too. Walking
    /// from that edge to the top triangle across it finds the top 3 mm
    /// below: outside, beyond the margin, so it stays where it is. Without
    /// the walk it is eased 4 mm toward that edge. (The walk follows only
    /// edges and corners: a point inside, whose far candidate's closest
    /// point is inside a face, is judged by that face.)
    #[test]
    fn a_vertex_off_its_candidates_is_judged_by_the_nearest_face() {
        let x = Vec3::new(0.06, 0.103, 0.0);
        let y = contact(x, x, [2, 3, u32::MAX, u32::MAX]);
        assert!(y.distance(x) < 1e-7, "moved {} mm to {y}", 1e3 * y.distance(x));
    }

    /// The other cases of `body_contact`: a vertex that crossed the side this
    /// substep goes back out to the margin; one within the margin in front
    /// goes out to it; one inside at the substep's start (behind its nearest
    /// face then) is eased out by its travel plus two margins.
    #[test]
    fn crossing_and_near_vertices_are_pushed_out() {
        let side = [2, 3, u32::MAX, u32::MAX];
        let crossed = contact(Vec3::new(0.103, 0.0, 0.02), Vec3::new(0.098, 0.0, 0.02), side);
        assert!(crossed.abs_diff_eq(Vec3::new(0.102, 0.0, 0.02), 1e-6), "{crossed}");
        let near = contact(Vec3::new(0.103, 0.0, 0.02), Vec3::new(0.101, 0.0, 0.02), side);
        assert!(near.abs_diff_eq(Vec3::new(0.102, 0.0, 0.02), 1e-6), "{near}");
        let inside = contact(Vec3::new(0.09, 0.0, 0.02), Vec3::new(0.09, 0.0, 0.02), side);
        assert!(inside.abs_diff_eq(Vec3::new(0.094, 0.0, 0.02), 1e-6), "{inside}");
    }

    /// A fan of 8 triangles round a body vertex V at the origin, 1 cm
    /// across, flat on one side and sloping down steeply on the other
    /// (triangle k spans 45°·k to 45°·(k + 1); ring vertices 3 to 6 lie 2 cm
    /// low). A cloth vertex 3 mm out from triangle 4, on the slope, has only
    /// triangle 0 across the fan as its candidate. That triangle's closest
    /// point is V, and so is each of its two neighbours': stepping across
    /// V's two edges finds nothing nearer. V's pseudo-normal, mostly the
    /// flat side's, reads the vertex 5.1 mm inside, and so it was pulled
    /// 4 mm (the push's bound) toward V; I checked that this test fails so
    /// with the fan cut to those two neighbours (`FAN_MOST` = 1). Looking
    /// round V's whole fan finds triangle 4 3 mm away, outside beyond the
    /// margin: the vertex stays where it is.
    #[test]
    fn a_vertex_off_its_candidates_is_judged_round_the_corners_fan() {
        let r = 0.01;
        let mut v = vec![Vec3::ZERO];
        for k in 0..8 {
            let phi = std::f32::consts::FRAC_PI_4 * k as f32;
            let low = if (3..=6).contains(&k) { -2.0 * r } else { 0.0 };
            v.push(Vec3::new(r * phi.cos(), r * phi.sin(), low));
        }
        let faces: Vec<[u32; 3]> = (0..8).map(|k| [0, 1 + k, 1 + (k + 1) % 8]).collect();
        let tri = |t: usize| faces[t].map(|i| v[i as usize]);
        let [a, b, c] = tri(4);
        let x = 0.4 * (b + c) + 0.003 * (b - a).cross(c - a).normalize();
        // The candidate and its two neighbours all have V as their closest point.
        for t in [7, 0, 1] {
            let (q, feature) = closest_feature(x, tri(t));
            assert!(q.length() < 1e-9 && feature < EDGE, "triangle {t}: {q} ({feature})");
        }
        let (vn, _) = pseudo_normals(&v, &faces, &edge_neighbours(&faces));
        assert!(x.dot(vn[0]) < -0.004, "V reads it {} mm deep", -1e3 * x.dot(vn[0]));
        let y = contact_on(&v, &faces, x, x, [0, u32::MAX, u32::MAX, u32::MAX]);
        assert!(y.distance(x) < 1e-7, "moved {} mm to {y}", 1e3 * y.distance(x));
    }

    /// Layering against one inner face (z = 0, normal +z; the gap is 5 mm
    /// here, so the reach is 2.5 cm): a vertex 1 mm in front goes out to the
    /// gap; one 5 mm behind comes back to it; one 2 cm behind comes back two
    /// gaps (10 mm) this substep; one 3 cm behind, past the reach, is left
    /// alone, since being behind an open sheet that far off says nothing (a
    /// running top's chest vertex, 22 cm from a skirt's waistband face whose
    /// normal points down, was pulled 4 mm a substep toward it).
    #[test]
    fn layering_judges_only_inner_faces_within_its_reach() {
        let p = params(0, 0);
        let work = [Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, -1.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
        let work = work.map(|v| v.extend(1.0));
        let none = u32::MAX;
        let layer = |z: f32| layer_contact(&p, Vec3::new(0.0, 0.0, z), &work, &[[0, 1, 2, 0]], &[0, none, none, none]);
        for (from, to) in [(0.001, 0.005), (-0.005, 0.005), (-0.02, -0.01), (-0.03, -0.03)] {
            let y = layer(from);
            assert!(y.abs_diff_eq(Vec3::new(0.0, 0.0, to), 1e-6), "{from} m: {y}");
        }
    }
}
