//! Boundary smoothing of a decoded garment (supplementary §9.6, Eq. 6).
//!
//! A garment decoded from offsets keeps the graph vertices its mask
//! selects, so its hems and cuffs follow the graph's edges in a staircase.
//! The paper links only the boundary vertices, by a normalised Laplacian
//! L, and iterates X_{i+1} = L·X_i (10 iterations "are more than enough";
//! more wear away detail). Here:
//! - the **boundary** is the edges that one kept face uses (a face is kept
//!   when its three corners are masked, as `Registration::rebuild` keeps
//!   them); their vertices are exactly the masked vertices that neighbour
//!   an unmasked one across the kept surface's rim;
//! - L's row for a boundary vertex averages it with its boundary
//!   neighbours; every other row is the identity, so interior vertices do
//!   not move. (The vertex itself is in the average: without it, a zigzag
//!   along a hem, every other vertex up and down, would swap sides each
//!   iteration instead of flattening.)
//!
//! Written here rather than through a sparse-matrix crate: L has at most a
//! few neighbours per row and is applied as a loop over the boundary's
//! adjacency; a CSR type would add a dependency for one product.

use c3d_core::glam::Vec3;

/// The paper's iteration count.
pub const ITERATIONS: usize = 10;

/// For each vertex, its neighbours along the boundary of the faces whose
/// corners `mask` all selects (empty for a vertex off the boundary).
pub fn boundary_neighbours(faces: &[[u32; 3]], mask: &[bool]) -> Vec<Vec<u32>> {
    let kept: Vec<[u32; 3]> = faces.iter().filter(|f| f.iter().all(|&v| mask[v as usize])).copied().collect();
    let mut neighbours = vec![Vec::new(); mask.len()];
    let mut rim: Vec<(u32, u32)> = crate::register::boundary_edges(&kept).into_keys().collect();
    // (A hash map's order varies between runs; the sums below must not.)
    rim.sort_unstable();
    for (a, b) in rim {
        neighbours[a as usize].push(b);
        neighbours[b as usize].push(a);
    }
    neighbours
}

/// Eq. 6: `iterations` products X ← L·X on `positions`, with L built from
/// `faces` and `mask` as the module says. Positions of vertices off the
/// boundary are returned unchanged, bit for bit.
pub fn smooth_boundary(positions: &[Vec3], faces: &[[u32; 3]], mask: &[bool], iterations: usize) -> Vec<Vec3> {
    let neighbours = boundary_neighbours(faces, mask);
    let mut x = positions.to_vec();
    let mut next = x.clone();
    for _ in 0..iterations {
        for (i, n) in neighbours.iter().enumerate().filter(|(_, n)| !n.is_empty()) {
            let sum = n.iter().fold(x[i], |s, &j| s + x[j as usize]);
            next[i] = sum / (n.len() + 1) as f32;
        }
        std::mem::swap(&mut x, &mut next);
        next.clone_from(&x);
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An n × n grid of spacing h in the plane z = 0, two triangles a cell.
    fn grid(n: u32, h: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let v = (0..n * n).map(|k| Vec3::new((k % n) as f32 * h, (k / n) as f32 * h, 0.0)).collect();
        let mut f = Vec::new();
        for y in 0..n - 1 {
            for x in 0..n - 1 {
                let a = y * n + x;
                f.push([a, a + 1, a + n + 1]);
                f.push([a, a + n + 1, a + n]);
            }
        }
        (v, f)
    }

    /// Boundary roughness: each boundary vertex's mean distance from the
    /// mean of its boundary neighbours (a discrete curvature of the rim).
    fn roughness(x: &[Vec3], neighbours: &[Vec<u32>]) -> f32 {
        let on: Vec<usize> = (0..x.len()).filter(|&i| !neighbours[i].is_empty()).collect();
        let sum: f32 = on
            .iter()
            .map(|&i| {
                let n = &neighbours[i];
                let mean = n.iter().map(|&j| x[j as usize]).sum::<Vec3>() / n.len() as f32;
                x[i].distance(mean)
            })
            .sum();
        sum / on.len() as f32
    }

    /// A disc cut from a 1 cm grid by a noisy mask (its radius varies by
    /// ±2 cells with the angle) has a staircase rim, which is also shaken
    /// ±3 mm out of the plane as a decoder's noise would be. Ten
    /// iterations at least halve its roughness; interior vertices and
    /// unmasked ones do not move at all; the rim stays near the plane.
    #[test]
    fn eq6_smooths_a_noisy_boundary_and_leaves_the_interior_alone() {
        let (n, h) = (41u32, 0.01f32);
        let (mut x, faces) = grid(n, h);
        let centre = Vec3::new(20.0 * h, 20.0 * h, 0.0);
        let mask: Vec<bool> = x
            .iter()
            .map(|p| {
                let d = *p - centre;
                let angle = d.y.atan2(d.x);
                let radius = (14.0 + 2.0 * (7.0 * angle).sin() * (3.0 * angle).cos()) * h;
                d.length() <= radius
            })
            .collect();
        let neighbours = boundary_neighbours(&faces, &mask);
        let rim: Vec<usize> = (0..x.len()).filter(|&i| !neighbours[i].is_empty()).collect();
        assert!(rim.len() > 60, "{} rim vertices", rim.len());
        for &i in &rim {
            // A fixed pseudo-random shake out of the plane, ±3 mm.
            let k = (i as u32).wrapping_mul(2_654_435_761) >> 16;
            x[i].z = ((k % 1000) as f32 / 999.0 - 0.5) * 0.006;
        }
        let before = roughness(&x, &neighbours);
        let out = smooth_boundary(&x, &faces, &mask, ITERATIONS);
        let after = roughness(&out, &neighbours);
        assert!(after < 0.5 * before, "roughness {before} -> {after}");
        // It smooths the rim without shrinking the garment: the rim's mean
        // radius (14 cm) moves less than a cell.
        let radius = |x: &[Vec3]| {
            rim.iter().map(|&i| x[i].truncate().distance(centre.truncate())).sum::<f32>() / rim.len() as f32
        };
        assert!((radius(&out) - radius(&x)).abs() < h, "mean radius {} -> {}", radius(&x), radius(&out));
        let max_z = rim.iter().map(|&i| out[i].z.abs()).fold(0.0, f32::max);
        assert!(max_z < 0.0015, "rim still {max_z} m off the plane");
        for i in (0..x.len()).filter(|i| neighbours[*i].is_empty()) {
            assert_eq!(out[i], x[i], "vertex {i} (off the rim) moved");
        }
        // Every rim vertex has two rim neighbours (one closed loop, no
        // pinches, on this mask), and none is an unmasked vertex.
        assert!(rim.iter().all(|&i| mask[i] && neighbours[i].len() == 2));
        // Zero iterations are the identity; the result is deterministic.
        assert_eq!(smooth_boundary(&x, &faces, &mask, 0), x);
        assert_eq!(smooth_boundary(&x, &faces, &mask, ITERATIONS), out);
    }
}
