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
        BodyBvh { bvh, tris, shift }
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
        BodyBvh { bvh, tris, shift: Vec3::ZERO }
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
}
