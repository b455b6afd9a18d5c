//! Small geometric queries shared by the stages.

use glam::Vec3;

/// Which part of a triangle a closest point lies on: [`VERTEX`] + k for
/// corner k, [`EDGE`] + k for the edge from corner k to corner (k + 1) mod 3,
/// or [`FACE`]. Pseudo-normals are picked by it (Bærentzen and Aanæs 2005).
pub type Feature = u32;
pub const VERTEX: Feature = 0;
pub const EDGE: Feature = 3;
pub const FACE: Feature = 6;

/// The point of triangle `t` closest to `p` (Ericson, Real-Time Collision
/// Detection, 5.1.5).
pub fn closest_on_triangle(p: Vec3, t: [Vec3; 3]) -> Vec3 {
    closest_feature(p, t).0
}

/// [`closest_on_triangle`] and the [`Feature`] the point lies on.
pub fn closest_feature(p: Vec3, [a, b, c]: [Vec3; 3]) -> (Vec3, Feature) {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, VERTEX);
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, VERTEX + 1);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (a + ab * (d1 / (d1 - d3)), EDGE);
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, VERTEX + 2);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (a + ac * (d2 / (d2 - d6)), EDGE + 2);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return (b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))), EDGE + 1);
    }
    let denom = 1.0 / (va + vb + vc);
    (a + ab * (vb * denom) + ac * (vc * denom), FACE)
}

/// Angle-weighted pseudo-normals of a closed mesh (Bærentzen and Aanæs
/// 2005): per vertex the sum of its faces' unit normals weighted by the
/// face's angle at the vertex, and per face and edge ([`EDGE`] order) the
/// sum of the two faces' normals across it, all normalised. The sign of
/// (p − q)·n at the closest point q, with n the pseudo-normal of q's
/// feature, tells inside from outside exactly. `adjacent[t][k]` is the face
/// across edge k of face t ([`edge_neighbours`]).
pub fn pseudo_normals(v: &[Vec3], faces: &[[u32; 3]], adjacent: &[[u32; 3]]) -> (Vec<Vec3>, Vec<[Vec3; 3]>) {
    let face_n: Vec<Vec3> = faces
        .iter()
        .map(|f| (v[f[1] as usize] - v[f[0] as usize]).cross(v[f[2] as usize] - v[f[0] as usize]).normalize_or_zero())
        .collect();
    let mut vn = vec![Vec3::ZERO; v.len()];
    for (f, n) in faces.iter().zip(&face_n) {
        for k in 0..3 {
            let (o, e1, e2) = (v[f[k] as usize], v[f[(k + 1) % 3] as usize], v[f[(k + 2) % 3] as usize]);
            let angle = (e1 - o).angle_between(e2 - o);
            if angle.is_finite() {
                vn[f[k] as usize] += angle * *n;
            }
        }
    }
    for n in &mut vn {
        *n = n.normalize_or_zero();
    }
    let en = adjacent
        .iter()
        .enumerate()
        .map(|(t, adj)| {
            adj.map(|u| (face_n[t] + face_n.get(u as usize).copied().unwrap_or(face_n[t])).normalize_or_zero())
        })
        .collect();
    (vn, en)
}

/// For each face and edge k (corner k to k + 1), the other face on that
/// edge (`u32::MAX` on a boundary).
pub fn edge_neighbours(faces: &[[u32; 3]]) -> Vec<[u32; 3]> {
    let mut by_edge = std::collections::HashMap::with_capacity(faces.len() * 3);
    for (t, f) in faces.iter().enumerate() {
        for k in 0..3 {
            by_edge.insert((f[k], f[(k + 1) % 3]), t as u32);
        }
    }
    faces
        .iter()
        .map(|f| std::array::from_fn(|k| by_edge.get(&(f[(k + 1) % 3], f[k])).copied().unwrap_or(u32::MAX)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_points_on_each_region() {
        let t = [Vec3::ZERO, Vec3::X, Vec3::Y];
        assert!(closest_on_triangle(Vec3::new(0.2, 0.2, 1.0), t).abs_diff_eq(Vec3::new(0.2, 0.2, 0.0), 1e-6));
        assert_eq!(closest_on_triangle(Vec3::new(-1.0, -1.0, 0.0), t), Vec3::ZERO);
        assert_eq!(closest_on_triangle(Vec3::new(0.5, -1.0, 0.0), t), Vec3::new(0.5, 0.0, 0.0));
        assert!(closest_on_triangle(Vec3::new(1.0, 1.0, 0.0), t).abs_diff_eq(Vec3::new(0.5, 0.5, 0.0), 1e-6));
        let feature = |p: Vec3| closest_feature(p, t).1;
        assert_eq!(
            [
                feature(Vec3::new(-1.0, -1.0, 0.0)),
                feature(Vec3::new(2.0, -0.1, 0.0)),
                feature(Vec3::new(-0.1, 2.0, 0.0)),
                feature(Vec3::new(0.5, -1.0, 0.0)),
                feature(Vec3::new(1.0, 1.0, 0.0)),
                feature(Vec3::new(-1.0, 0.5, 0.0)),
                feature(Vec3::new(0.2, 0.2, 1.0)),
            ],
            [VERTEX, VERTEX + 1, VERTEX + 2, EDGE, EDGE + 1, EDGE + 2, FACE]
        );
    }

    /// A tetrahedron: the pseudo-normal at each feature's closest point
    /// tells points just outside from points just inside, where the face
    /// normal alone fails next to edges and corners.
    #[test]
    fn pseudo_normals_tell_inside_from_outside() {
        let v = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        let faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let adj = edge_neighbours(&faces);
        assert!(adj.iter().flatten().all(|&u| u != u32::MAX), "closed");
        let (vn, en) = pseudo_normals(&v, &faces, &adj);
        let sign = |p: Vec3| {
            let mut best = (f32::INFINITY, 0.0f32);
            for (t, f) in faces.iter().enumerate() {
                let tri = f.map(|i| v[i as usize]);
                let (q, feat) = closest_feature(p, tri);
                let n = match feat {
                    FACE => (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize(),
                    f if f >= EDGE => en[t][(f - EDGE) as usize],
                    f => vn[faces[t][f as usize] as usize],
                };
                let d = p.distance_squared(q);
                if d < best.0 {
                    best = (d, (p - q).dot(n));
                }
            }
            best.1
        };
        for (p, outside) in [
            (Vec3::new(-0.01, -0.01, -0.01), true),
            (Vec3::new(0.5, -0.01, -0.01), true),
            (Vec3::new(0.6, 0.6, -0.001), true),
            (Vec3::new(0.05, 0.05, 0.05), false),
            (Vec3::new(0.3, 0.3, 0.3), false),
            (Vec3::new(0.34, 0.34, 0.34), true),
        ] {
            assert_eq!(sign(p) > 0.0, outside, "{p}: {}", sign(p));
        }
    }
}
