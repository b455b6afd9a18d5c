//! The independent penetration measure: is a point inside the posed body?
//!
//! It decides by the generalized winding number of the whole body mesh
//! (Jacobson et al. 2013), evaluated fast with a BVH whose far nodes are
//! replaced by their dipole (Barill et al. 2018, order 1), and it knows
//! nothing of the solver's contact candidates or sign tests: quality reports
//! and the dataset's rejection use it so that a contact bug cannot hide from
//! them. A point is inside where |w| > 0.5 (either orientation); its depth is
//! the distance to the nearest body triangle, found by branch and bound over
//! the same BVH.
//!
//! Written here because no maintained crate computes winding numbers over a
//! BVH; obvhs supplies the tree. `tools/quality/penetration.py` is the
//! brute-force reference the tests and notes compare against.

use crate::geometry::closest_on_triangle;
use glam::Vec3;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::bvh2::Bvh2;
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;

/// A node's far-field approximation: its triangles' area-weighted normal
/// sum (½ Σ (b − a) × (c − a)), their area-weighted centroid, and a radius
/// around that centroid holding all their vertices.
#[derive(Clone, Copy, Default)]
struct Dipole {
    normal: Vec3,
    centre: Vec3,
    area: f32,
    radius: f32,
}

/// Nodes farther than `BETA` times their radius use their dipole (Barill et
/// al.'s accuracy parameter). At 2 the sum strays up to 0.02 from the brute
/// force on the test sphere and 0.08 on the posed body 3 mm from its
/// surface (`tests/body.rs`; 0.03 at 3, which costs twice the time): far
/// below the 0.5 that decides inside, which is all the measure asks.
const BETA: f32 = 2.0;

/// A closed triangle mesh at one instant, ready for inside queries.
pub struct Inside {
    bvh: Bvh2,
    tris: Vec<[Vec3; 3]>,
    dipoles: Vec<Dipole>,
}

/// The solid angle of triangle `t` seen from `q`, over 4π: positive when `q`
/// is behind the triangle (against the normal of its winding). Van Oosterom
/// and Strackee's formula.
pub fn triangle_winding(q: Vec3, [a, b, c]: [Vec3; 3]) -> f32 {
    let (a, b, c) = (a - q, b - q, c - q);
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let det = a.dot(b.cross(c));
    let den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    det.atan2(den) / (2.0 * std::f32::consts::PI)
}

/// The winding number of `q` by summing every triangle (the reference).
pub fn exact_winding(q: Vec3, tris: &[[Vec3; 3]]) -> f32 {
    tris.iter().map(|&t| f64::from(triangle_winding(q, t))).sum::<f64>() as f32
}

impl Inside {
    pub fn new(vertices: &[Vec3], faces: &[[u32; 3]]) -> Inside {
        let tris: Vec<[Vec3; 3]> = faces.iter().map(|f| f.map(|i| vertices[i as usize])).collect();
        let prims: Vec<Triangle> =
            tris.iter().map(|t| Triangle { v0: t[0].into(), v1: t[1].into(), v2: t[2].into() }).collect();
        let bvh = build_bvh2_from_tris(&prims, BvhBuildParams::fastest_build(), &mut Default::default());
        let mut inside = Inside { dipoles: vec![Dipole::default(); bvh.nodes.len()], bvh, tris };
        if !inside.tris.is_empty() {
            inside.fit(0);
        }
        inside
    }

    /// Fills node `n`'s dipole from its triangles or children.
    fn fit(&mut self, n: usize) -> Dipole {
        let node = self.bvh.nodes[n];
        let d = if node.prim_count > 0 {
            let range = node.first_index as usize..(node.first_index + node.prim_count) as usize;
            let (mut normal, mut weighted, mut area) = (Vec3::ZERO, Vec3::ZERO, 0.0f32);
            for &t in &self.bvh.primitive_indices[range.clone()] {
                let [a, b, c] = self.tris[t as usize];
                let n2 = (b - a).cross(c - a);
                let ar = 0.5 * n2.length();
                normal += 0.5 * n2;
                weighted += (a + b + c) / 3.0 * ar;
                area += ar;
            }
            let centre = if area > 0.0 {
                weighted / area
            } else {
                self.tris[self.bvh.primitive_indices[range.start] as usize][0]
            };
            let radius = self.bvh.primitive_indices[range]
                .iter()
                .flat_map(|&t| self.tris[t as usize])
                .map(|v| v.distance(centre))
                .fold(0.0, f32::max);
            Dipole { normal, centre, area, radius }
        } else {
            let l = self.fit(node.first_index as usize);
            let r = self.fit(node.first_index as usize + 1);
            let area = l.area + r.area;
            let centre = if area > 0.0 { (l.centre * l.area + r.centre * r.area) / area } else { l.centre };
            // The children's bound, or the node's box seen from the centre,
            // whichever is tighter (the first loosens up the tree).
            let b = node.aabb();
            let corner = (Vec3::from(b.max) - centre).abs().max((centre - Vec3::from(b.min)).abs()).length();
            let radius = (l.radius + l.centre.distance(centre)).max(r.radius + r.centre.distance(centre)).min(corner);
            Dipole { normal: l.normal + r.normal, centre, area, radius }
        };
        self.dipoles[n] = d;
        d
    }

    /// The body's generalized winding number at `q` (1 inside a closed
    /// outward-wound mesh, 0 outside).
    pub fn winding(&self, q: Vec3) -> f32 {
        if self.tris.is_empty() {
            return 0.0;
        }
        let mut sum = 0.0f64;
        // The tree's depth bounds the stack (two entries per level).
        let mut stack = Vec::with_capacity(128);
        stack.push(0usize);
        while let Some(n) = stack.pop() {
            let d = &self.dipoles[n];
            let r = d.centre - q;
            let dist2 = r.length_squared();
            if dist2 > BETA * BETA * d.radius * d.radius {
                let dist3 = dist2 * dist2.sqrt();
                sum += f64::from(d.normal.dot(r) / (4.0 * std::f32::consts::PI * dist3));
                continue;
            }
            let node = &self.bvh.nodes[n];
            if node.prim_count > 0 {
                let range = node.first_index as usize..(node.first_index + node.prim_count) as usize;
                for &t in &self.bvh.primitive_indices[range] {
                    sum += f64::from(triangle_winding(q, self.tris[t as usize]));
                }
            } else {
                stack.push(node.first_index as usize);
                stack.push(node.first_index as usize + 1);
            }
        }
        sum as f32
    }

    /// Distance from `q` to the nearest triangle.
    pub fn distance(&self, q: Vec3) -> f32 {
        self.closest(q).map_or(f32::INFINITY, |(_, d, _)| d)
    }

    /// Triangle `t` (in the order of the faces given to [`Inside::new`]).
    pub fn triangle(&self, t: usize) -> [Vec3; 3] {
        self.tris[t]
    }

    /// The nearest point of the mesh to `q`, its distance and its triangle
    /// (`None` for an empty mesh).
    pub fn closest(&self, q: Vec3) -> Option<(Vec3, f32, usize)> {
        if self.tris.is_empty() {
            return None;
        }
        let box_dist2 = |n: usize| {
            let b = self.bvh.nodes[n].aabb();
            let p = glam::Vec3A::from(q);
            p.clamp(b.min, b.max).distance_squared(p)
        };
        let (mut best, mut point, mut tri) = (f32::INFINITY, q, 0);
        let mut stack = vec![(0usize, box_dist2(0))];
        while let Some((n, d2)) = stack.pop() {
            if d2 >= best {
                continue;
            }
            let node = &self.bvh.nodes[n];
            if node.prim_count > 0 {
                let range = node.first_index as usize..(node.first_index + node.prim_count) as usize;
                for &t in &self.bvh.primitive_indices[range] {
                    let c = closest_on_triangle(q, self.tris[t as usize]);
                    let d2 = q.distance_squared(c);
                    if d2 < best {
                        (best, point, tri) = (d2, c, t as usize);
                    }
                }
            } else {
                let (l, r) = (node.first_index as usize, node.first_index as usize + 1);
                let (dl, dr) = (box_dist2(l), box_dist2(r));
                // Nearer child last, so it is searched first.
                if dl < dr {
                    stack.push((r, dr));
                    stack.push((l, dl));
                } else {
                    stack.push((l, dl));
                    stack.push((r, dr));
                }
            }
        }
        Some((point, best.sqrt(), tri))
    }

    /// How deep `q` is inside the body (`None` outside).
    pub fn depth(&self, q: Vec3) -> Option<f32> {
        (self.winding(q).abs() > 0.5).then(|| self.distance(q))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A UV sphere of radius `r`, outward wound, closed.
    fn sphere(r: f32, rings: u32, segs: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let mut v = vec![Vec3::new(0.0, 0.0, r)];
        for i in 1..rings {
            let th = std::f32::consts::PI * i as f32 / rings as f32;
            for j in 0..segs {
                let ph = std::f32::consts::TAU * j as f32 / segs as f32;
                v.push(r * Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()));
            }
        }
        v.push(Vec3::new(0.0, 0.0, -r));
        let ring = |i: u32, j: u32| 1 + (i - 1) * segs + j % segs;
        let south = v.len() as u32 - 1;
        let mut f = Vec::new();
        for j in 0..segs {
            f.push([0, ring(1, j), ring(1, j + 1)]);
            f.push([south, ring(rings - 1, j + 1), ring(rings - 1, j)]);
        }
        for i in 1..rings - 1 {
            for j in 0..segs {
                let (a, b, c, d) = (ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1));
                f.push([a, c, b]);
                f.push([b, c, d]);
            }
        }
        (v, f)
    }

    #[test]
    fn winding_matches_brute_force_and_the_sphere() {
        let (v, f) = sphere(0.5, 24, 48);
        let inside = Inside::new(&v, &f);
        let tris: Vec<[Vec3; 3]> = f.iter().map(|t| t.map(|i| v[i as usize])).collect();
        let mut worst = 0.0f32;
        // Points on rays from the centre, from deep inside to well outside,
        // including ones a millimetre from the surface.
        for k in 0..200 {
            let dir = Vec3::new((k as f32 * 0.37).sin(), (k as f32 * 0.91).cos(), (k as f32 * 0.13).sin()).normalize();
            let radius = [0.1, 0.3, 0.49, 0.499, 0.501, 0.51, 0.7, 2.0][k % 8];
            let q = dir * radius;
            let (fast, exact) = (inside.winding(q), exact_winding(q, &tris));
            worst = worst.max((fast - exact).abs());
            let expect = if radius < 0.5 { 1.0 } else { 0.0 };
            // The faceted sphere lies up to 0.5 mm inside the true one.
            if (radius - 0.5).abs() > 0.002 {
                assert!((exact - expect).abs() < 1e-3, "exact {exact} at r {radius}");
                assert_eq!(inside.depth(q).is_some(), radius < 0.5, "r {radius}: w {fast}");
            }
        }
        eprintln!("fast winding strays at most {worst} from brute force");
        assert!(worst < 0.03, "fast winding strays {worst} from brute force");
    }

    #[test]
    fn distance_and_depth_match_the_sphere() {
        let (v, f) = sphere(0.5, 32, 64);
        let inside = Inside::new(&v, &f);
        for (q, depth) in [
            (Vec3::new(0.0, 0.0, 0.45), Some(0.05)),
            (Vec3::new(0.3, 0.0, 0.0), Some(0.2)),
            (Vec3::new(0.0, 0.8, 0.0), None),
        ] {
            match (inside.depth(q), depth) {
                (Some(got), Some(want)) => assert!((got - want).abs() < 0.003, "{q}: depth {got} against {want}"),
                (None, None) => assert!((inside.distance(q) - 0.3).abs() < 0.003),
                (got, want) => panic!("{q}: {got:?} against {want:?}"),
            }
        }
    }
}
