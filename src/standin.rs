//! A built-in garment for `c3d simulate` until the garment stage lands: a
//! skirt-like tube fitted around the body's hips in the rest pose, with an
//! elastic waistband. It is a plain procedural mesh, not CLOTH3D's template.

use c3d_core::body::BodyModel;
use c3d_core::glam::{Vec2, Vec3};
use c3d_core::TriMesh;

/// Angular sectors used to measure the body's cross-section.
const SECTORS: usize = 48;

/// The tube and the rows that make its elastic waistband.
pub struct StandIn {
    pub mesh: TriMesh,
    pub elastic: Vec<bool>,
    /// The top row, attached to the nearest body vertices: (skirt vertex,
    /// body vertex, offset). It stands in for a waistband's grip.
    pub attach: Vec<(u32, u32, Vec3)>,
}

/// Body parts the skirt may wrap (pelvis, spine, thighs, shins).
fn wrapped(part: u8) -> bool {
    part <= 6
}

/// A skirt from just above the pelvis down `length` m, `spacing` m between
/// vertices, `ease` m outside the body. `body` is the posed rest body (world
/// coordinates, Z up) whose vertices carry `model`'s part labels.
#[allow(clippy::needless_range_loop)] // each row reads the one above it
pub fn skirt(model: &BodyModel, body: &[Vec3], root: Vec3, length: f32, spacing: f32, ease: f32) -> StandIn {
    let centre = Vec2::new(root.x, root.y);
    let top = root.z + 0.10;
    let rows = (length / spacing).round() as usize + 1;
    // Radius per row and sector: the farthest wrapped body vertex within
    // ±2 cm of the row's height, plus ease; then never narrower going down.
    let mut radius = vec![[0.0f32; SECTORS]; rows];
    for (v, p) in body.iter().enumerate() {
        if !wrapped(model.parts[v]) {
            continue;
        }
        let d = Vec2::new(p.x, p.y) - centre;
        let sector = ((d.y.atan2(d.x) / std::f32::consts::TAU).rem_euclid(1.0) * SECTORS as f32) as usize % SECTORS;
        for (r, row) in radius.iter_mut().enumerate() {
            let z = top - r as f32 * spacing;
            if (p.z - z).abs() < 0.02 {
                row[sector] = row[sector].max(d.length());
            }
        }
    }
    for r in 0..rows {
        // Smooth around the circle, then flare: never narrower than above.
        let raw = radius[r];
        for s in 0..SECTORS {
            let m = (-2i32..=2).map(|k| raw[(s as i32 + k).rem_euclid(SECTORS as i32) as usize]).fold(0.0, f32::max);
            // The waistband sits on the body; the rest of the skirt has ease.
            radius[r][s] = m + if r == 0 { 0.0 } else { ease };
            if r > 0 {
                radius[r][s] = radius[r][s].max(radius[r - 1][s]);
            }
        }
    }
    let max_circ =
        radius.iter().map(|row| row.iter().sum::<f32>() / SECTORS as f32).fold(0.0, f32::max) * std::f32::consts::TAU;
    let cols = ((max_circ / spacing).round() as usize).max(12);
    let mut mesh = TriMesh::default();
    let mut elastic = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            let t = c as f32 / cols as f32;
            let a = t * std::f32::consts::TAU;
            // Interpolate the sector radii at this angle.
            let s = t * SECTORS as f32;
            let (i, f) = (s.floor() as usize % SECTORS, s.fract());
            let rad = radius[r][i] * (1.0 - f) + radius[r][(i + 1) % SECTORS] * f;
            mesh.positions.push(Vec3::new(
                centre.x + rad * a.cos(),
                centre.y + rad * a.sin(),
                top - r as f32 * spacing,
            ));
            mesh.uvs.push(Vec2::new(t, r as f32 / (rows - 1) as f32));
            elastic.push(false);
        }
    }
    for r in 0..rows - 1 {
        for c in 0..cols {
            let (a, b) = ((r * cols + c) as u32, (r * cols + (c + 1) % cols) as u32);
            let (d, e) = (a + cols as u32, b + cols as u32);
            // Outward-facing (counter-clockwise seen from outside).
            if (r + c) % 2 == 0 {
                mesh.faces.extend([[a, d, e], [a, e, b]]);
            } else {
                mesh.faces.extend([[a, d, b], [b, d, e]]);
            }
        }
    }
    // UVs share the position indexing except at the seam, which is fine for a stand-in.
    mesh.uv_faces = mesh.faces.clone();
    let attach = (0..cols as u32)
        .map(|c| {
            let p = mesh.positions[c as usize];
            let (b, q) = body
                .iter()
                .enumerate()
                .filter(|(v, _)| wrapped(model.parts[*v]))
                .min_by(|a, b| a.1.distance_squared(p).total_cmp(&b.1.distance_squared(p)))
                .expect("the body has vertices");
            (c, b as u32, p - *q)
        })
        .collect();
    StandIn { mesh, elastic, attach }
}
