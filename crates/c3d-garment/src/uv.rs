//! A finished garment's UVs, per corner as in CLOTH3D's OBJs (`f v/vt`).
//!
//! u runs around the body's vertical axis, from the back centre through
//! the body's right side (u = 0.25), the front centre (0.5) and its left
//! side (0.75) back to the back centre; v runs up the garment, 0 at its lowest
//! point and 1 at its highest. Both stay in [0, 1], as readers that index
//! the pattern image by `uv · size` need. The back centre is a seam: a face
//! that straddles it keeps its two corners on one side and puts the third
//! on the seam (u = 0 or 1), so the print breaks there as at a sewn seam
//! rather than being smeared across the whole image.

use c3d_core::glam::{Vec2, Vec3};
use c3d_core::TriMesh;

/// u of `p` around the vertical axis through `centre` (see the module).
fn around(p: Vec3, centre: Vec3) -> f32 {
    let d = p - centre;
    // Bodies face −Y: the front centre is at angle 0, the back at ±π.
    (d.x.atan2(-d.y) / std::f32::consts::TAU + 0.5).clamp(0.0, 1.0)
}

/// Sets `mesh`'s UVs per corner (see the module), around the vertical
/// axis through `centre` (the hips).
pub fn wrap(mesh: &mut TriMesh, centre: Vec3) {
    let (lo, hi) = mesh.positions.iter().fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p.z), b.max(p.z)));
    let span = (hi - lo).max(1e-6);
    let per_vertex: Vec<Vec2> =
        mesh.positions.iter().map(|p| Vec2::new(around(*p, centre), (p.z - lo) / span)).collect();
    // One UV per vertex, and extra ones on the seam for the corners moved
    // onto it (keyed by vertex and side).
    let mut uvs = per_vertex.clone();
    let mut seam: std::collections::HashMap<(u32, bool), u32> = std::collections::HashMap::new();
    let mut uv_faces = Vec::with_capacity(mesh.faces.len());
    for f in &mesh.faces {
        let u = f.map(|v| per_vertex[v as usize].x);
        let (min, max) = (u.iter().copied().fold(1.0f32, f32::min), u.iter().copied().fold(0.0f32, f32::max));
        if max - min <= 0.5 {
            uv_faces.push(*f);
            continue;
        }
        // The side that holds two corners keeps them; the third goes onto
        // the seam at that side's end.
        let high = u.iter().filter(|&&x| x > 0.5).count() >= 2;
        uv_faces.push(f.map(|v| {
            let at = per_vertex[v as usize];
            if (at.x > 0.5) == high {
                return v;
            }
            *seam.entry((v, high)).or_insert_with(|| {
                uvs.push(Vec2::new(if high { 1.0 } else { 0.0 }, at.y));
                uvs.len() as u32 - 1
            })
        }));
    }
    mesh.uvs = uvs;
    mesh.uv_faces = uv_faces;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed tube of radius 0.2 around the Z axis, `cols` around.
    fn tube(rings: u32, cols: u32) -> TriMesh {
        let mut m = TriMesh::default();
        for r in 0..rings {
            for c in 0..cols {
                // Start a little off the back centre so faces straddle it.
                let a = (c as f32 + 0.3) / cols as f32 * std::f32::consts::TAU;
                m.positions.push(Vec3::new(0.2 * a.cos(), 0.2 * a.sin(), r as f32 * 0.1));
            }
        }
        for r in 0..rings - 1 {
            for c in 0..cols {
                let (a, b) = (r * cols + c, r * cols + (c + 1) % cols);
                m.faces.extend([[a, b, b + cols], [a, b + cols, a + cols]]);
            }
        }
        m
    }

    #[test]
    fn uvs_stay_in_the_unit_square_and_break_only_at_the_back_seam() {
        let mut m = tube(5, 24);
        wrap(&mut m, Vec3::ZERO);
        m.validate().unwrap();
        assert_eq!(m.uv_faces.len(), m.faces.len());
        assert!(m.uvs.iter().all(|t| (0.0..=1.0).contains(&t.x) && (0.0..=1.0).contains(&t.y)));
        let mut split = 0;
        for (f, t) in m.faces.iter().zip(&m.uv_faces) {
            let u = t.map(|k| m.uvs[k as usize].x);
            let spread = u.iter().copied().fold(0.0f32, f32::max) - u.iter().copied().fold(1.0f32, f32::min);
            assert!(spread < 0.1, "a face spans {spread} of the image");
            if f != t {
                split += 1;
                // Only corners near the back (+Y) move.
                for (v, k) in f.iter().zip(t) {
                    if v != k {
                        assert!(m.positions[*v as usize].y > 0.15);
                    }
                }
            }
        }
        // One column of faces (two per ring gap) straddles the seam.
        assert_eq!(split, 2 * 4);
        // The front centre (−Y) is at u = 0.5, the left side (+X is the
        // body's left when it faces −Y) at 0.75.
        assert!((around(Vec3::new(0.0, -1.0, 0.0), Vec3::ZERO) - 0.5).abs() < 1e-6);
        assert!((around(Vec3::new(1.0, 0.0, 0.0), Vec3::ZERO) - 0.75).abs() < 1e-6);
    }
}
