//! Generation steps on a template: Eq. 1 shaping and cuts to length.

use c3d_core::glam::Vec3;

use crate::cut::{cut, cut_within, cylinder_uvs, neighbours, Piece};
use c3d_core::measure::Inside;

use crate::template::{axis, name_loops, LoopName, Region, Template, TemplateError, MIN_CLEARANCE};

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
///
/// Narrowing stops at the body: `body` (vertex positions with triangles
/// `faces`, the body the template was made on) is kept at least
/// [`MIN_CLEARANCE`] under every vertex that moves toward it, so that a
/// trouser leg narrowed past the calf, or a sleeve past the forearm, ends
/// skin-tight rather than inside the limb.
pub fn shape(t: &Template, shaping: impl Fn(Region) -> Option<Shaping>, body: &[Vec3], faces: &[[u32; 3]]) -> Template {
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
    let inside = Inside::new(body, faces);
    for (q, d) in p.iter().zip(disp.iter_mut()) {
        *d = stop_at_body(*q, *d, &inside);
    }
    let mut out = t.clone();
    for (q, d) in out.mesh.positions.iter_mut().zip(&disp) {
        *q += *d;
    }
    out
}

/// `d`, a displacement of garment point `q`, cut short where its path
/// would come within [`MIN_CLEARANCE`] of the body. The path is sphere
/// traced: each step is the point's distance to the body less the
/// clearance, so no point of it comes closer, whatever the body's shape
/// (a wrist, the hand beyond it). A point already closer than the clearance
/// may only move away.
fn stop_at_body(q: Vec3, d: Vec3, body: &Inside) -> Vec3 {
    let len = d.length();
    let Some((near, dist, _)) = body.closest(q) else { return d };
    if len == 0.0 || dist < MIN_CLEARANCE {
        return if d.dot(q - near) > 0.0 { d } else { Vec3::ZERO };
    }
    let dir = d / len;
    let mut t = 0.0;
    // Steps shrink as the path nears the body; 16 bring it within a few
    // per cent of the clearance.
    for _ in 0..16 {
        let step = body.distance(q + dir * t) - MIN_CLEARANCE;
        if step <= 0.0 || t >= len {
            break;
        }
        t = (t + step).min(len);
    }
    dir * t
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

/// A length cut takes the vertices within this share of the mean edge of
/// it as its boundary. A row of vertices left closer than the remesh's
/// sliver bound (`SLIVER` of the mean, 10 % to spare) becomes a row of
/// slivers that the remesh can't always collapse: where the new boundary
/// has more vertices than the row, a row vertex fans to three boundary
/// vertices, and either collapse flattens a triangle. A skirt's hem cut
/// 2–3 mm below a row left 16 such edges.
pub const CUT_SNAP: f32 = 0.35;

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
    let mut piece = whole_piece(t);
    let snap = CUT_SNAP * crate::remesh::mean_edge(&t.mesh.positions, &t.mesh.faces);
    for &r in regions {
        let a = axis(r, j);
        let left_side = a.origin.x * j[16].x.signum() > 0.0;
        // Limbs: only on their own side of the body, so one leg's plane
        // leaves the other leg alone.
        let sided = matches!(r, Region::LeftSleeve | Region::RightSleeve | Region::LeftLeg | Region::RightLeg);
        piece = cut_within(&piece, snap, |q| {
            if sided && (q.x * j[16].x.signum() > 0.0) != left_side {
                -1.0
            } else {
                (q - a.origin).dot(a.direction) - x
            }
        });
    }
    rebuild(t, piece)
}

fn whole_piece(t: &Template) -> Piece {
    let mut piece = Piece { mesh: t.mesh.clone(), source: (0..t.mesh.positions.len() as u32).collect() };
    piece.mesh.uvs.clear();
    piece.mesh.uv_faces.clear();
    piece
}

/// A template from a cut `piece` of `t`: regions, axis coordinates and body
/// vertices follow each kept vertex's source; loops are named afresh; UVs
/// are recomputed.
fn rebuild(t: &Template, piece: Piece) -> Result<Template, TemplateError> {
    let j = &t.joints;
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

/// Neckline shapes for upper garments (the variant cuts). `Crew` is
/// the template's own neck.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Neckline {
    #[default]
    Crew,
    /// A round, deeper front: an ellipsoid scooped out of the front.
    Scoop,
    /// A V to a point on the front's midline.
    V,
    /// Wide and shallow, toward the shoulders, front and back alike.
    Boat,
}

/// Neck depth ranges (m below the neck opening, at the front's midline) per
/// shape; `depth` is drawn uniformly in them by outfit sampling.
pub const NECK_DEPTH: [(Neckline, (f32, f32)); 4] = [
    (Neckline::Crew, (0.0, 0.0)),
    (Neckline::Scoop, (0.04, 0.12)),
    (Neckline::V, (0.06, 0.16)),
    (Neckline::Boat, (0.015, 0.04)),
];

/// The centre of an upper garment's neck opening (the world faces −Y).
fn neck_opening(t: &Template) -> Option<Vec3> {
    let (_, l) = t.loops.iter().find(|(n, _)| *n == LoopName::Neck)?;
    Some(l.iter().map(|&v| t.mesh.positions[v as usize]).sum::<Vec3>() / l.len() as f32)
}

/// Cuts a neckline of `shape`, `depth` m below the opening at the front.
/// The removed region is a smooth solid around the front of the neck, so
/// the new neck is one clean loop, still named `Neck`.
pub fn cut_neckline(t: &Template, shape: Neckline, depth: f32) -> Result<Template, TemplateError> {
    if shape == Neckline::Crew || depth <= 0.0 {
        return Ok(t.clone());
    }
    let Some(c) = neck_opening(t) else {
        return Err(TemplateError::NoLoop { kind: t.kind, name: LoopName::Neck });
    };
    let piece = whole_piece(t);
    // Each field is > 0 inside the solid cut away, and about a distance in
    // metres near its zero level, so the cut's 2 mm snap means 2 mm (a
    // unitless field would leave sub-millimetre slivers). Scoop and V: a
    // region of the front view (1 − a norm of the offset from the neck's
    // centre, scaled by half-sizes, times the smaller half-size) in front
    // of the neck's centre, the `min` of the two.
    let front = |q: Vec3| c.y - q.y;
    let piece = match shape {
        Neckline::Crew => piece,
        Neckline::Scoop => {
            let (a, c2) = (0.07, depth);
            cut(&piece, |q| {
                let d = q - c;
                front(q).min((1.0 - (d.x / a).powi(2) - (d.z / c2).powi(2)) * 0.5 * a.min(c2))
            })
        }
        Neckline::V => {
            // A diamond in the front view: its lower tip is the V's point.
            let (a, c2) = (0.09, depth);
            cut(&piece, |q| {
                let d = q - c;
                front(q).min((1.0 - (d.x / a).abs() - (d.z / c2).abs()) * a.min(c2))
            })
        }
        Neckline::Boat => {
            let (centre, half) = (Vec3::new(c.x, c.y, c.z), Vec3::new(0.115, 0.2, depth));
            cut(&piece, |q| (1.0 - ((q - centre) / half).length_squared()) * 0.5 * depth)
        }
    };
    rebuild(t, piece)
}

/// Half the gap between an open shirt's two front edges, m.
pub const OPENING_HALF_WIDTH: f32 = 0.015;

/// Opens the front of an upper garment (an open shirt): a strip along the
/// front's midline is cut from the neck to the hem, so the neck, the two
/// front edges and the hem become one loop, named `Opening`. The strip is
/// wider than the longest edge, so no triangle bridges it.
pub fn open_front(t: &Template) -> Result<Template, TemplateError> {
    let Some(c) = neck_opening(t) else {
        return Err(TemplateError::NoLoop { kind: t.kind, name: LoopName::Neck });
    };
    // The front half only: behind the neck's centre the field is negative.
    // Both terms are distances, so the field is continuous and metric.
    let piece = cut(&whole_piece(t), |q| (OPENING_HALF_WIDTH - (q.x - c.x).abs()).min(c.y - q.y));
    rebuild(t, piece)
}
