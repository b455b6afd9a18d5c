//! Generation steps on a template: Eq. 1 shaping and cuts to length.

use c3d_core::glam::Vec3;

use crate::cut::{cut, cylinder_uvs, neighbours, Piece};
use crate::template::{axis, name_loops, Region, Template, TemplateError};

/// Eq. 1's parameters for one region: the width along the region's axis
/// becomes W(x) = α1·x + α2·max(0, x − x_offset) + W0, W0 the template's.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Shaping {
    pub alpha1: f32,
    pub alpha2: f32,
    pub x_offset: f32,
}

impl Shaping {
    /// W(x) − W0, m.
    pub fn delta_width(&self, x: f32) -> f32 {
        self.alpha1 * x + self.alpha2 * (x - self.x_offset).max(0.0)
    }
}

/// Laplacian passes over the displacement field, so that regions shaped
/// differently (a sleeve and the torso at the armpit) stay joined smoothly.
const SMOOTHING: usize = 6;

/// Applies Eq. 1 radially around each region's axis: a vertex moves away
/// from (or toward) the axis by half the width change at its x. Regions for
/// which `shaping` gives `None` keep their width.
pub fn shape(t: &Template, shaping: impl Fn(Region) -> Option<Shaping>) -> Template {
    let p = &t.mesh.positions;
    let mut disp: Vec<Vec3> = p
        .iter()
        .zip(&t.region)
        .zip(&t.x)
        .map(|((q, r), &x)| match shaping(*r) {
            Some(s) => axis(*r, &t.joints).radial(*q) * (0.5 * s.delta_width(x)),
            None => Vec3::ZERO,
        })
        .collect();
    let nbrs = neighbours(p.len(), &t.mesh.faces);
    for _ in 0..SMOOTHING {
        let d = disp.clone();
        for (v, n) in nbrs.iter().enumerate() {
            // Only where regions meet: inside one region Eq. 1 is kept as is.
            if n.iter().any(|&u| t.region[u as usize] != t.region[v]) {
                disp[v] = n.iter().map(|&u| d[u as usize]).sum::<Vec3>() / n.len() as f32;
            }
        }
    }
    let mut out = t.clone();
    for (q, d) in out.mesh.positions.iter_mut().zip(&disp) {
        *q += *d;
    }
    out
}

/// What a cut shortens.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum CutPart {
    /// Both sleeves, at the same x.
    Sleeves,
    /// The torso's hem (crop length), x down from the shoulders.
    Torso,
    /// Both legs.
    Legs,
    /// The skirt's hem.
    Skirt,
}

/// Cuts the garment at axis coordinate `x` of `part`: what lies beyond is
/// removed, triangles across are split, and the new boundary loop gets the
/// old one's name.
pub fn cut_to(t: &Template, part: CutPart, x: f32) -> Result<Template, TemplateError> {
    let j = &t.joints;
    let regions: &[Region] = match part {
        CutPart::Sleeves => &[Region::LeftSleeve, Region::RightSleeve],
        CutPart::Torso => &[Region::Torso],
        CutPart::Legs => &[Region::LeftLeg, Region::RightLeg],
        CutPart::Skirt => &[Region::Skirt],
    };
    let mut piece = Piece { mesh: t.mesh.clone(), source: (0..t.mesh.positions.len() as u32).collect() };
    piece.mesh.uvs.clear();
    piece.mesh.uv_faces.clear();
    for &r in regions {
        let a = axis(r, j);
        let left_side = a.origin.x * j[16].x.signum() > 0.0;
        // Limbs: only on their own side of the body, so one leg's plane
        // leaves the other leg alone.
        let sided = matches!(r, Region::LeftSleeve | Region::RightSleeve | Region::LeftLeg | Region::RightLeg);
        piece = cut(&piece, |q| {
            if sided && (q.x * j[16].x.signum() > 0.0) != left_side {
                -1.0
            } else {
                (q - a.origin).dot(a.direction) - x
            }
        });
    }
    let source = piece.source.clone();
    let region: Vec<Region> = source.iter().map(|&v| t.region[v as usize]).collect();
    let mut mesh = piece.mesh;
    let xs = mesh.positions.iter().zip(&region).map(|(q, r)| axis(*r, j).x(*q)).collect();
    let loops = name_loops(t.kind, &mesh, j)?;
    let centre = 0.5 * (j[1] + j[2]);
    mesh.uvs = cylinder_uvs(&mesh.positions, centre, Vec3::Z);
    mesh.uv_faces = mesh.faces.clone();
    Ok(Template {
        kind: t.kind,
        mesh,
        region,
        x: xs,
        loops,
        body_vertex: source.iter().map(|&v| t.body_vertex[v as usize]).collect(),
        joints: *j,
    })
}
