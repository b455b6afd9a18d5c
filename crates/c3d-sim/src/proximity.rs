//! Body proximity, once per frame on the CPU: for each cloth vertex, the few
//! body triangles nearest to it, which the collision kernel then checks every
//! substep as the body moves.
//!
//! obvhs has no nearest-triangle query (toolchain.md), so this culls with its
//! box query: a box of half-size `reach` around the vertex, then exact
//! point–triangle distances on what the box touches. The BVH is rebuilt per
//! frame (a fast build, milliseconds) over each triangle's swept box from
//! the frame's start to its end, so a fast limb is found along its path
//! while the query boxes stay small.
//!
//! The sweep is measured in a frame that moves with the body's mean motion
//! over the frame (its walk): otherwise every triangle of a walking body
//! sweeps a few centimetres forward, the boxes overlap, and each query tests
//! many triangles. In that frame the body ends where it really ends, it
//! starts shifted by the mean motion `shift`, and a cloth vertex's query
//! point is its start plus `shift`; its reach covers its motion relative to
//! the body's mean.

use c3d_core::glam::{Vec3, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::bvh2::builder::{build_bvh2, build_bvh2_from_tris};
use obvhs::bvh2::Bvh2;
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;
use rayon::prelude::*;

use crate::cpu::solver::closest_on_triangle;

/// Candidate triangles per cloth vertex.
pub const CANDIDATES: usize = 4;
/// Marks an empty candidate slot (also in shaders/collide.wgsl).
pub const NONE: u32 = u32::MAX;

/// The body's triangles, with a BVH over their positions at one instant.
pub struct BodyBvh {
    bvh: Bvh2,
    tris: Vec<[Vec3; 3]>,
    /// The triangles at the frame's start (swept BVHs only), world frame.
    start: Vec<[Vec3; 3]>,
    /// Per triangle its centroid at the frame's start and end and the
    /// largest distance from it to a corner (swept BVHs only): a cheap bound
    /// that skips most exact distances.
    spheres: Vec<(Vec3, Vec3, f32)>,
    shift: Vec3,
}

impl BodyBvh {
    /// Over the triangles' swept boxes from `from` to `to` (in the frame
    /// that moves with the body's mean motion); distances are measured to
    /// the triangles at `to`.
    pub fn swept(from: &[Vec3], to: &[Vec3], faces: &[[u32; 3]]) -> BodyBvh {
        let n = from.len().min(to.len()).max(1) as f32;
        let shift = from.iter().zip(to).fold(Vec3::ZERO, |s, (a, b)| s + (*b - *a)) / n;
        let tris: Vec<[Vec3; 3]> = faces.iter().map(|f| f.map(|i| to[i as usize])).collect();
        let boxes: Vec<Aabb> = faces
            .iter()
            .map(|f| {
                let pts: Vec<Vec3A> =
                    f.iter().flat_map(|&i| [(from[i as usize] + shift).into(), to[i as usize].into()]).collect();
                Aabb::from_points(&pts)
            })
            .collect();
        let bvh = build_bvh2(&boxes, BvhBuildParams::fastest_build(), &mut Default::default());
        let start: Vec<[Vec3; 3]> = faces.iter().map(|f| f.map(|i| from[i as usize])).collect();
        let spheres = start
            .iter()
            .zip(&tris)
            .map(|(t0, t1)| {
                let (c0, c1) = ((t0[0] + t0[1] + t0[2]) / 3.0, (t1[0] + t1[1] + t1[2]) / 3.0);
                let r = |t: &[Vec3; 3], c: Vec3| t.iter().map(|v| v.distance(c)).fold(0.0, f32::max);
                (c0, c1, r(t0, c0).max(r(t1, c1)))
            })
            .collect();
        BodyBvh { bvh, tris, start, spheres, shift }
    }

    /// The body's mean motion over the frame (zero for a static body).
    pub fn shift(&self) -> Vec3 {
        self.shift
    }

    pub fn new(vertices: &[Vec3], faces: &[[u32; 3]]) -> BodyBvh {
        let tris: Vec<[Vec3; 3]> = faces.iter().map(|f| f.map(|i| vertices[i as usize])).collect();
        let prims: Vec<Triangle> =
            tris.iter().map(|t| Triangle { v0: t[0].into(), v1: t[1].into(), v2: t[2].into() }).collect();
        let bvh = build_bvh2_from_tris(&prims, BvhBuildParams::fastest_build(), &mut Default::default());
        BodyBvh { bvh, tris, start: Vec::new(), spheres: Vec::new(), shift: Vec3::ZERO }
    }

    /// The nearest triangles within distance `reach` of each point (moved by
    /// [`BodyBvh::shift`]), nearest first.
    pub fn candidates(&self, points: &[Vec3], reach: f32) -> Vec<[u32; CANDIDATES]> {
        self.candidates_within(points, |_| reach, None)
    }

    /// As [`BodyBvh::candidates`], with a reach per point, and optionally
    /// seeded with each point's candidates from the previous frame. Seeds
    /// only speed the search up (the distances found are the same; among
    /// equally near triangles, which are kept may differ): once four
    /// triangles are known within distance d, any nearer one lies inside the
    /// box of half-size d, so the query box shrinks from `reach` to d.
    pub fn candidates_within(
        &self,
        points: &[Vec3],
        reach: impl Fn(usize) -> f32 + Sync,
        seeds: Option<&[[u32; CANDIDATES]]>,
    ) -> Vec<[u32; CANDIDATES]> {
        self.candidates_where(points, reach, seeds, |_, _| true)
    }

    /// As [`BodyBvh::candidates_within`], keeping only triangles `t` for
    /// which `keep(point, t)` holds.
    pub fn candidates_where(
        &self,
        points: &[Vec3],
        reach: impl Fn(usize) -> f32 + Sync,
        seeds: Option<&[[u32; CANDIDATES]]>,
        keep: impl Fn(usize, u32) -> bool + Sync,
    ) -> Vec<[u32; CANDIDATES]> {
        points
            .par_iter()
            .enumerate()
            .map(|(i, &p)| {
                let p = p + self.shift;
                let reach = reach(i);
                let mut best = [(f32::INFINITY, NONE); CANDIDATES];
                let insert = |best: &mut [(f32, u32); CANDIDATES], d: f32, t: u32| {
                    if d <= reach * reach && d < best[CANDIDATES - 1].0 && !best.iter().any(|b| b.1 == t) && keep(i, t)
                    {
                        // Insert in order (the list is tiny).
                        let mut at = CANDIDATES - 1;
                        while at > 0 && best[at - 1].0 > d {
                            best[at] = best[at - 1];
                            at -= 1;
                        }
                        best[at] = (d, t);
                    }
                };
                for &t in seeds.and_then(|s| s.get(i)).into_iter().flatten() {
                    if let Some(tri) = self.tris.get(t as usize) {
                        insert(&mut best, p.distance_squared(closest_on_triangle(p, *tri)), t);
                    }
                }
                let r = Vec3A::splat(reach.min(best[CANDIDATES - 1].0.sqrt() * 1.0001));
                let pa = Vec3A::from(p);
                self.bvh.aabb_traverse(Aabb::new(pa - r, pa + r), |bvh, node| {
                    let n = &bvh.nodes[node as usize];
                    // Skip a leaf that can't beat the current fourth-nearest.
                    let nearest = pa.clamp(n.aabb().min, n.aabb().max).distance_squared(pa);
                    if nearest > best[CANDIDATES - 1].0 {
                        return true;
                    }
                    for k in n.first_index..n.first_index + n.prim_count {
                        let t = bvh.primitive_indices[k as usize];
                        let d = p.distance_squared(closest_on_triangle(p, self.tris[t as usize]));
                        insert(&mut best, d, t);
                    }
                    true
                });
                best.map(|(_, t)| t)
            })
            .collect()
    }
}

/// Instants of the frame at which a vertex's path and a triangle's are
/// compared to rank candidates (start, middle, end).
const SAMPLES: [f32; 3] = [0.0, 0.5, 1.0];

impl BodyBvh {
    /// Candidates over a whole frame, for each vertex moving from
    /// `start[i]` by `motion[i]` (its predicted path) while the body moves
    /// from the swept BVH's start to its end. A triangle ranks by the
    /// closest it comes to the vertex at the frame's start, middle and end,
    /// so a limb that sweeps past mid-frame (a foot through a trouser hem)
    /// ranks by its pass, not by where it ends. With
    /// `parts` (a body part per triangle) the four slots are the two
    /// nearest, then the nearest triangle of each other part (nearest part
    /// first), then the next nearest: a vertex between two limbs (an armpit,
    /// the back of a knee) sees both. The triangle nearest the vertex at
    /// the frame's start is always kept, in the first two slots: a
    /// prediction from a jittering velocity once put all four candidates
    /// 6–9 cm from a waist vertex that lay 8 mm from the body, whose contact
    /// then dragged it toward them by up to 4.8 cm a substep (a jumpsuit at
    /// 1,143 % strain). A part counts within the second element of `parts`
    /// of the path. Triangles count within `reach(i)` of
    /// the path. A triangle is measured only if a bound (below) says it
    /// could beat the fourth nearest or its part's nearest found so far.
    pub fn path_candidates(
        &self,
        start: &[Vec3],
        motion: &[Vec3],
        reach: impl Fn(usize) -> f32 + Sync,
        parts: Option<(&[u32], f32)>,
    ) -> Vec<[u32; CANDIDATES]> {
        let part_reach = parts.map_or(0.0, |p| p.1);
        let parts = parts.map(|p| p.0);
        start
            .par_iter()
            .zip(motion)
            .enumerate()
            .map(|(i, (&p0, &d))| {
                let reach = reach(i);
                // The path in the BVH's frame (moving with the body's mean).
                let (a, b) = (Vec3A::from(p0 + self.shift), Vec3A::from(p0 + d));
                // (The query box spans both the carried end, `a`, and the
                // predicted one, `b`.)
                let r = Vec3A::splat(reach);
                let query = Aabb::new(a.min(b) - r, a.max(b) + r);
                let mut near = [(f32::INFINITY, NONE); CANDIDATES];
                // (part, distance², triangle): the nearest of each part.
                let mut by_part: Vec<(u32, f32, u32)> = Vec::new();
                // (distance², triangle): the nearest at the frame's start.
                let mut at_start = (f32::INFINITY, NONE);
                let part_of = |t: u32| parts.map(|p| p.get(t as usize).copied().unwrap_or(0));
                // A triangle ranks by the closest it comes to the vertex at
                // the frame's start, middle and end on the predicted path.
                let measure = |t: u32,
                               near: &mut [(f32, u32); CANDIDATES],
                               by_part: &mut Vec<(u32, f32, u32)>,
                               at_start: &mut (f32, u32)| {
                    let (t0, t1) = (self.start[t as usize], self.tris[t as usize]);
                    let dist = SAMPLES.map(|s| {
                        let tri = [t0[0].lerp(t1[0], s), t0[1].lerp(t1[1], s), t0[2].lerp(t1[2], s)];
                        let x = p0 + d * s;
                        x.distance_squared(closest_on_triangle(x, tri))
                    });
                    let d_path = dist.iter().copied().fold(f32::INFINITY, f32::min);
                    if d_path > reach * reach {
                        return;
                    }
                    // (SAMPLES[0] is the frame's start.)
                    if dist[0] <= reach * reach && (dist[0], t) < *at_start {
                        *at_start = (dist[0], t);
                    }
                    if d_path < near[CANDIDATES - 1].0 {
                        let mut at = CANDIDATES - 1;
                        while at > 0 && near[at - 1].0 > d_path {
                            near[at] = near[at - 1];
                            at -= 1;
                        }
                        near[at] = (d_path, t);
                    }
                    if let Some(part) = part_of(t).filter(|_| d_path <= part_reach * part_reach) {
                        match by_part.iter_mut().find(|e| e.0 == part) {
                            Some(e) if d_path < e.1 => *e = (part, d_path, t),
                            Some(_) => {}
                            None => by_part.push((part, d_path, t)),
                        }
                    }
                };
                self.bvh.aabb_traverse(query, |bvh, node| {
                    let n = &bvh.nodes[node as usize];
                    for k in n.first_index..n.first_index + n.prim_count {
                        let t = bvh.primitive_indices[k as usize];
                        // What the triangle must beat to change anything:
                        // the fourth nearest (within reach), or its part's
                        // nearest (within the part's reach). A triangle
                        // that cannot is skipped, so the candidates are
                        // those of measuring every triangle in the box.
                        let mut beat = near[CANDIDATES - 1].0.max(at_start.0).min(reach * reach);
                        if let Some(part) = part_of(t) {
                            let best = by_part.iter().find(|e| e.0 == part).map_or(f32::INFINITY, |e| e.1);
                            beat = beat.max(best.min(part_reach * part_reach));
                        }
                        // Its corners stay within the sphere's radius of the
                        // centroid, which moves on a line as they do, so no
                        // point of it comes nearer than the centroid's
                        // distance less the radius.
                        let (c0, c1, radius) = self.spheres[t as usize];
                        let centre2 = SAMPLES
                            .iter()
                            .map(|&s| (p0 + d * s).distance_squared(c0.lerp(c1, s)))
                            .fold((p0 + self.shift).distance_squared(c1), f32::min);
                        let bound = beat.sqrt() + radius * 1.01;
                        if centre2 < bound * bound {
                            measure(t, &mut near, &mut by_part, &mut at_start);
                        }
                    }
                    true
                });
                let mut out = [NONE; CANDIDATES];
                let mut len = 0;
                let mut take = |t: u32, out: &mut [u32; CANDIDATES]| {
                    if t != NONE && len < CANDIDATES && !out[..len].contains(&t) {
                        out[len] = t;
                        len += 1;
                    }
                };
                take(near[0].1, &mut out);
                take(at_start.1, &mut out);
                take(near[1].1, &mut out);
                by_part.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.2.cmp(&y.2)));
                let first = parts.and_then(|p| p.get(near[0].1 as usize)).copied();
                for &(part, _, t) in &by_part {
                    if Some(part) != first {
                        take(t, &mut out);
                    }
                }
                take(near[2].1, &mut out);
                take(near[3].1, &mut out);
                out
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_nearest_triangles() {
        let v = [
            Vec3::ZERO,
            Vec3::X,
            Vec3::Y,
            Vec3::new(5.0, 0.0, 0.0),
            Vec3::new(6.0, 0.0, 0.0),
            Vec3::new(5.0, 1.0, 0.0),
        ];
        let bvh = BodyBvh::new(&v, &[[0, 1, 2], [3, 4, 5]]);
        let c = bvh.candidates(&[Vec3::new(0.2, 0.2, 0.05), Vec3::new(5.2, 0.2, -0.05), Vec3::new(2.5, 0.0, 3.0)], 0.1);
        assert_eq!(c[0], [0, NONE, NONE, NONE]);
        assert_eq!(c[1], [1, NONE, NONE, NONE]);
        assert_eq!(c[2], [NONE; 4], "nothing within reach");
    }

    /// A part's triangle that sweeps past a vertex mid-frame and ends far
    /// away gets a slot by its pass; another part keeps a slot even when the
    /// nearest part has four nearer triangles.
    #[test]
    fn path_candidates_see_a_limb_sweep_past_and_every_part() {
        // Part 0: four triangles 1 cm below the vertex, still.
        let mut from = Vec::new();
        let mut faces = Vec::new();
        for k in 0..4 {
            let x = k as f32 * 0.01;
            let b = from.len() as u32;
            from.extend([Vec3::new(x, 0.0, -0.01), Vec3::new(x + 0.01, 0.0, -0.01), Vec3::new(x, 0.01, -0.01)]);
            faces.push([b, b + 1, b + 2]);
        }
        let mut to = from.clone();
        // Part 1: a triangle that starts 20 cm away on one side and ends 20
        // cm away on the other, passing through the vertex at mid-frame.
        let b = from.len() as u32;
        for (dy, dx) in [(0.0, 0.0), (0.0, 0.01), (0.01, 0.0)] {
            from.push(Vec3::new(dx, -0.2 + dy, 0.005));
            to.push(Vec3::new(dx, 0.2 + dy, 0.005));
        }
        faces.push([b, b + 1, b + 2]);
        let bvh = BodyBvh::swept(&from, &to, &faces);
        let p = [Vec3::new(0.002, 0.002, 0.0)];
        let c = bvh.path_candidates(&p, &[Vec3::ZERO], |_| 0.05, Some((&[0, 0, 0, 0, 1], 0.25)));
        assert!(c[0].contains(&4), "the sweeping triangle passes within 5 mm: {:?}", c[0]);
        // Without the sweep, the far part still gets a slot.
        let bvh = BodyBvh::swept(&to, &to, &faces);
        let c = bvh.path_candidates(&p, &[Vec3::ZERO], |_| 0.25, None);
        assert!(!c[0].contains(&4), "four nearer triangles fill the slots: {:?}", c[0]);
        let c = bvh.path_candidates(&p, &[Vec3::ZERO], |_| 0.25, Some((&[0, 0, 0, 0, 1], 0.25)));
        assert!(c[0].contains(&4), "one slot per nearby part: {:?}", c[0]);
    }

    /// A vertex whose predicted path leads far away (a jittering velocity)
    /// keeps the triangle under it at the frame's start among its
    /// candidates, however many triangles lie nearer the predicted end.
    #[test]
    fn path_candidates_keep_the_triangle_nearest_the_start() {
        // One triangle 8 mm under the vertex; four more, stacked 1-4 mm
        // below, 8 cm away, where its velocity says it will be.
        let mut v = vec![Vec3::new(-0.01, -0.01, -0.008), Vec3::new(0.01, -0.01, -0.008), Vec3::new(0.0, 0.01, -0.008)];
        let mut faces = vec![[0, 1, 2]];
        for k in 0..4 {
            let (z, b) = (-0.001 * (k + 1) as f32, v.len() as u32);
            v.extend([Vec3::new(0.0, -0.08, z), Vec3::new(0.01, -0.08, z), Vec3::new(0.0, -0.07, z)]);
            faces.push([b, b + 1, b + 2]);
        }
        let bvh = BodyBvh::swept(&v, &v, &faces);
        let p = [Vec3::ZERO];
        let c = bvh.path_candidates(&p, &[Vec3::new(0.005, -0.075, 0.0)], |_| 0.2, None);
        assert!(c[0].contains(&0), "the triangle under the start: {:?}", c[0]);
        assert_eq!(c[0].iter().filter(|&&t| t != NONE).count(), CANDIDATES, "{:?}", c[0]);
    }
}
