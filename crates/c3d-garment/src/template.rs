//! Garment templates cut from the body's own surface (the issue allows
//! "offsets of body regions"): the rest-pose body mesh is cut with planes at
//! the neck, wrists, shoulders, waist, hips and ankles, the piece is moved
//! out along its normals by an ease, and smoothed. The body's topology gives
//! manifold armpits and crotch for free, and its ~1 cm edges give the
//! paper's resolution. Every vertex keeps the body vertex it came from,
//! which gives its region; its axis coordinate comes from the joints.

use c3d_core::body::vertex_normals;
use c3d_core::glam::Vec3;
use c3d_core::TriMesh;

use crate::cut::{boundary_loops, cut, cylinder_uvs, Piece};

/// Distance a template sits outside the body, m, where it hangs free.
pub const EASE: f32 = 0.015;
/// Distance a template sits outside the body where it hangs from it: an
/// upper garment's shoulders, a lower garment's waistband. A garment eased
/// there by the full [`EASE`] hovers over what carries it and falls that far
/// in the first frames of the simulation: a loose top, dropping 1.3 cm onto
/// its shoulders, slid its waist onto the trousers' waistband and crossed it.
pub const CARRIED_EASE: f32 = MIN_CLEARANCE;
/// How far below the waist cut a lower garment's ease grows from
/// [`CARRIED_EASE`] to [`EASE`], m.
const WAISTBAND: f32 = 0.06;
/// Laplacian passes over the body's surface before it is offset.
const PRE_SMOOTH: usize = 8;
/// Rounds of smooth, relax, clear the body.
const FIT_ROUNDS: usize = 4;

/// The garment types with templates (paper §3.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Kind {
    Tshirt,
    Top,
    Trousers,
    Skirt,
}

impl Kind {
    pub const ALL: [Kind; 4] = [Kind::Tshirt, Kind::Top, Kind::Trousers, Kind::Skirt];

    /// The file stem CLOTH3D uses.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Tshirt => "Tshirt",
            Kind::Top => "Top",
            Kind::Trousers => "Trousers",
            Kind::Skirt => "Skirt",
        }
    }
}

/// Where a vertex is on the garment; shaping and cuts follow its axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Region {
    Torso,
    LeftSleeve,
    RightSleeve,
    LeftLeg,
    RightLeg,
    Skirt,
}

/// The named boundary loops.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum LoopName {
    Neck,
    Hem,
    Waist,
    LeftCuff,
    RightCuff,
    LeftAnkle,
    RightAnkle,
    /// An open shirt's neck, front edges and hem: one loop.
    Opening,
}

/// A garment template in the body's rest pose.
#[derive(Clone, Debug)]
pub struct Template {
    pub kind: Kind,
    /// Positions, faces and UVs (UVs share the position indexing).
    pub mesh: TriMesh,
    pub region: Vec<Region>,
    /// Axis coordinate, m: 0 at the shoulder (sleeves, torso) or hip (legs,
    /// skirt), growing toward the wrist, hem or ankle.
    pub x: Vec<f32>,
    pub loops: Vec<(LoopName, Vec<u32>)>,
    /// Each vertex's source body vertex.
    pub body_vertex: Vec<u32>,
    /// The body's joints it was made on (they place the regions' axes).
    pub joints: [Vec3; 24],
}

/// A region's axis: x = (p − origin)·direction, and shaping moves vertices
/// away from the line through `origin` along `direction`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axis {
    pub origin: Vec3,
    pub direction: Vec3,
}

impl Axis {
    pub fn x(&self, p: Vec3) -> f32 {
        (p - self.origin).dot(self.direction).max(0.0)
    }

    /// The unit vector from the axis to `p`, across it (zero on the axis).
    pub fn radial(&self, p: Vec3) -> Vec3 {
        let d = p - self.origin;
        (d - self.direction * d.dot(self.direction)).normalize_or_zero()
    }
}

/// The axis of `region` on a body with `joints`: sleeves run from the
/// shoulder joint toward the wrist, the torso down from the shoulders'
/// height, legs and skirts down from the hips' height (through their
/// centre).
pub fn axis(region: Region, j: &[Vec3; 24]) -> Axis {
    let hips = 0.5 * (j[L_HIP] + j[R_HIP]);
    let shoulders = 0.5 * (j[L_SHOULDER] + j[R_SHOULDER]);
    match region {
        Region::LeftSleeve => Axis { origin: j[L_SHOULDER], direction: (j[L_WRIST] - j[L_ELBOW]).normalize() },
        Region::RightSleeve => Axis { origin: j[R_SHOULDER], direction: (j[R_WRIST] - j[R_ELBOW]).normalize() },
        Region::Torso => Axis { origin: Vec3::new(hips.x, hips.y, shoulders.z), direction: -Vec3::Z },
        Region::LeftLeg => Axis { origin: j[L_HIP], direction: (j[L_ANKLE] - j[L_HIP]).normalize() },
        Region::RightLeg => Axis { origin: j[R_HIP], direction: (j[R_ANKLE] - j[R_HIP]).normalize() },
        Region::Skirt => Axis { origin: hips, direction: -Vec3::Z },
    }
}

/// What can't be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TemplateError {
    #[error("the {kind:?} template came out with {got} boundary loops, expected {want}")]
    Loops { kind: Kind, got: usize, want: usize },
    #[error("the {kind:?} garment has no {name:?} loop")]
    NoLoop { kind: Kind, name: LoopName },
    #[error("the body has {got} part labels for {vertices} vertices")]
    Parts { got: usize, vertices: usize },
    #[error("the body can't be posed: {0}")]
    Body(String),
}

/// How far the longest sleeve ends before the wrist joint, m. Ended at the
/// joint, the cuff sat in the corner where the hand widens, and the hand
/// swept into it whenever the wrist turned.
const CUFF_SHORT_OF_WRIST: f32 = 0.03;

// SMPL joint indices used here.
const PELVIS: usize = 0;
const L_HIP: usize = 1;
const R_HIP: usize = 2;
const SPINE1: usize = 3;
const L_ANKLE: usize = 7;
const R_ANKLE: usize = 8;
const NECK: usize = 12;
const L_SHOULDER: usize = 16;
const R_SHOULDER: usize = 17;
const L_ELBOW: usize = 18;
const R_ELBOW: usize = 19;
const L_WRIST: usize = 20;
const R_WRIST: usize = 21;

fn left_arm(part: u8) -> bool {
    matches!(part, 13 | 16 | 18 | 20 | 22)
}
fn right_arm(part: u8) -> bool {
    matches!(part, 14 | 17 | 19 | 21 | 23)
}
fn left_leg(part: u8) -> bool {
    matches!(part, 1 | 4 | 7 | 10)
}
fn right_leg(part: u8) -> bool {
    matches!(part, 2 | 5 | 8 | 11)
}

/// The template of `kind` on a body in the rest pose: its `vertices`,
/// `faces`, per-vertex `parts` (joint labels) and `joints`.
pub fn template(
    kind: Kind,
    vertices: &[Vec3],
    faces: &[[u32; 3]],
    parts: &[u8],
    joints: &[Vec3; 24],
) -> Result<Template, TemplateError> {
    if parts.len() != vertices.len() {
        return Err(TemplateError::Parts { got: parts.len(), vertices: vertices.len() });
    }
    let body = Piece::new(TriMesh { positions: vertices.to_vec(), faces: faces.to_vec(), ..Default::default() });
    let j = joints;
    let arm = |wrist: usize, elbow: usize| (j[wrist] - j[elbow]).normalize();
    let hip_z = 0.5 * (j[L_HIP].z + j[R_HIP].z);
    // Every cut keeps where the field is <= 0.
    let piece = match kind {
        Kind::Tshirt | Kind::Top => {
            let neck_z = j[NECK].z + 0.01;
            let p = cut(&body, |p| p.z - neck_z);
            let p = cut(&p, |p| hip_z + 0.02 - p.z);
            let (dl, dr) = (arm(L_WRIST, L_ELBOW), arm(R_WRIST, R_ELBOW));
            if kind == Kind::Tshirt {
                let p = cut(&p, |p| (p - j[L_WRIST]).dot(dl) + CUFF_SHORT_OF_WRIST);
                cut(&p, |p| (p - j[R_WRIST]).dot(dr) + CUFF_SHORT_OF_WRIST)
            } else {
                // Sleeveless: armholes just inside the shoulder joints.
                let p = cut(&p, |p| (p - j[L_SHOULDER]).dot(dl) + 0.02);
                cut(&p, |p| (p - j[R_SHOULDER]).dot(dr) + 0.02)
            }
        }
        Kind::Trousers | Kind::Skirt => {
            let waist_z = 0.5 * (j[PELVIS].z + j[SPINE1].z) + 0.04;
            let p = cut(&body, |p| p.z - waist_z);
            cut(&p, |p| j[L_ANKLE].z + 0.06 - p.z)
        }
    };
    let piece = if kind == Kind::Skirt { skirt_tube(&piece, j) } else { subdivide(&piece) };
    let mut mesh = piece.mesh.clone();
    // The body's small details (nipples, navel, ears of bone) would fold
    // an offset surface over itself: smooth them away first.
    smooth(&mut mesh, PRE_SMOOTH);
    let normals = vertex_normals(&mesh.positions, &mesh.faces);
    let top_z = mesh.positions.iter().map(|p| p.z).fold(f32::MIN, f32::max);
    for (p, n) in mesh.positions.iter_mut().zip(&normals) {
        *p += *n * ease(kind, *p, *n, top_z);
    }
    // Alternate: smoothing and evening out the edges, then clearing the
    // body again, so the shell ends smooth and outside.
    for _ in 0..FIT_ROUNDS {
        smooth(&mut mesh, 3);
        relax(&mut mesh, 3);
        push_out(&mut mesh, vertices, faces);
    }
    unfold(&mut mesh, vertices, faces);
    if kind == Kind::Trousers {
        drop_crotch(&mut mesh, j);
    }
    let side = |v: u32, left: fn(u8) -> bool, right: fn(u8) -> bool, l: Region, r: Region, mid: Region| {
        let part = parts[v as usize];
        if left(part) {
            l
        } else if right(part) {
            r
        } else {
            mid
        }
    };
    let region: Vec<Region> = piece
        .source
        .iter()
        .map(|&v| match kind {
            Kind::Tshirt => side(v, left_arm, right_arm, Region::LeftSleeve, Region::RightSleeve, Region::Torso),
            Kind::Top => Region::Torso,
            Kind::Trousers => {
                let mid =
                    if vertices[v as usize].x * j[L_HIP].x.signum() > 0.0 { Region::LeftLeg } else { Region::RightLeg };
                side(v, left_leg, right_leg, Region::LeftLeg, Region::RightLeg, mid)
            }
            Kind::Skirt => Region::Skirt,
        })
        .collect();
    let x: Vec<f32> = mesh.positions.iter().zip(&region).map(|(p, r)| axis(*r, j).x(*p)).collect();
    let loops = name_loops(kind, &mesh, j)?;
    let centre = 0.5 * (j[L_HIP] + j[R_HIP]);
    mesh.uvs = cylinder_uvs(&mesh.positions, centre, Vec3::Z);
    mesh.uv_faces = mesh.faces.clone();
    let t = Template { kind, mesh, region, x, loops, body_vertex: piece.source, joints: *j };
    Ok(crate::remesh::collapse_short_edges(&t, SLIVER))
}

/// The ease at a template point `p` with normal `n` (Z up), `top_z` the
/// template's highest point: [`CARRIED_EASE`] where the garment rests on the
/// body, [`EASE`] elsewhere, with smooth ramps between (the fit rounds
/// smooth what is left). An upper garment rests where the body faces up
/// (the shoulders: from a normal 20° above the horizontal, fully from 40°);
/// a lower garment is held at its waistband.
fn ease(kind: Kind, p: Vec3, n: Vec3, top_z: f32) -> f32 {
    let carried = match kind {
        Kind::Tshirt | Kind::Top => smoothstep((n.z - 0.35) / 0.3),
        Kind::Trousers | Kind::Skirt => 1.0 - smoothstep((top_z - p.z) / WAISTBAND),
    };
    EASE + (CARRIED_EASE - EASE) * carried
}

/// How far the trousers' crotch hangs below the body's, m: in a stride the
/// thighs part and pull the seam up, and a crotch cut at the ease drew into
/// the groin (issue 11: every vertex found inside the body in a run lay
/// there, 0.19-0.22 m below the waistband, within 3 cm of the midline).
pub const CROTCH_DROP: f32 = 0.025;
/// How far from the crotch's apex the drop fades out: down the inner
/// thighs and up the front and back, m.
const CROTCH_FADE: f32 = 0.1;

/// The height of a crotch, of a body or a pair of trousers with joints
/// `j`: the highest point within 1.5 cm of the midline, below the hips,
/// that faces down; `None` when no point does.
pub fn crotch_apex(positions: &[Vec3], faces: &[[u32; 3]], j: &[Vec3; 24]) -> Option<f32> {
    let mid = 0.5 * (j[L_HIP].x + j[R_HIP].x);
    let hip_z = 0.5 * (j[L_HIP].z + j[R_HIP].z);
    let normals = vertex_normals(positions, faces);
    positions
        .iter()
        .zip(&normals)
        .filter(|(p, n)| (p.x - mid).abs() < 0.015 && p.z < hip_z && n.z < -0.5)
        .map(|(p, _)| p.z)
        .reduce(f32::max)
}

/// Lowers the crotch by [`CROTCH_DROP`] after the fit, so that smoothing
/// and clearing the body can't fold it back up. Every vertex moves straight
/// down by a smooth weight of its height and distance from the midline,
/// full at the apex and zero [`CROTCH_FADE`] away and at the hip joints'
/// width. Its vertical slope stays under 0.4 and it moves no vertex
/// sideways, so no triangle turns over.
/// Below the crotch the surfaces face the midline and down, and above it
/// they face front or back, so a vertex moved down never enters the body.
fn drop_crotch(mesh: &mut TriMesh, j: &[Vec3; 24]) {
    let Some(apex) = crotch_apex(&mesh.positions, &mesh.faces, j) else {
        return;
    };
    let mid = 0.5 * (j[L_HIP].x + j[R_HIP].x);
    let half_width = 0.5 * (j[L_HIP].x - j[R_HIP].x).abs();
    for p in &mut mesh.positions {
        let across = smoothstep(2.0 - 2.0 * (p.x - mid).abs() / half_width);
        let along = smoothstep(1.0 - (p.z - apex).abs() / CROTCH_FADE);
        p.z -= CROTCH_DROP * across * along;
    }
}

/// 0 below 0, 1 above 1, a cubic with flat ends between: the ramps of
/// [`ease`] and [`drop_crotch`].
fn smoothstep(t: f32) -> f32 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The shortest edge a garment keeps, over the mesh's mean edge
/// ([`crate::remesh`]).
pub const SLIVER: f32 = 0.3;

/// A skirt has no crotch: the trousers' piece is replaced by a tube from
/// the same waist to the ankles, 1 cm between vertices, whose radius per
/// row and angle is the widest the body gets at that height (plus the ease
/// applied after), and never narrower than the row above: it flares over
/// the hips and the open legs.
#[allow(clippy::needless_range_loop)] // each row reads the one above it
fn skirt_tube(trousers: &Piece, j: &[Vec3; 24]) -> Piece {
    const SECTORS: usize = 64;
    const SPACING: f32 = 0.01;
    let centre = 0.5 * (j[L_HIP] + j[R_HIP]);
    let p = &trousers.mesh.positions;
    let top = p.iter().map(|q| q.z).fold(f32::MIN, f32::max);
    let bottom = j[L_ANKLE].z + 0.08;
    let rows = ((top - bottom) / SPACING).round() as usize + 1;
    let row_z = |r: usize| top - r as f32 * (top - bottom) / (rows - 1) as f32;
    let sector = |q: Vec3| {
        let d = q - centre;
        ((d.y.atan2(d.x) / std::f32::consts::TAU).rem_euclid(1.0) * SECTORS as f32) as usize % SECTORS
    };
    let mut radius = vec![[0.0f32; SECTORS]; rows];
    for q in p {
        let s = sector(*q);
        let d = (*q - centre).truncate().length();
        let r0 = (((top - q.z) / SPACING).floor() as isize - 2).max(0) as usize;
        for (r, row) in radius.iter_mut().enumerate().skip(r0).take(5) {
            if (q.z - row_z(r)).abs() < 0.02 {
                row[s] = row[s].max(d);
            }
        }
    }
    for r in 0..rows {
        let raw = radius[r];
        // The widest over ±3 sectors (±17°) hangs the tube clear of the
        // thighs; at the waistband, ±1, so it follows the waist's hollows.
        let reach: i32 = if row_z(r) > top - WAISTBAND { 1 } else { 3 };
        for s in 0..SECTORS {
            let m =
                (-reach..=reach).map(|k| raw[(s as i32 + k).rem_euclid(SECTORS as i32) as usize]).fold(0.0, f32::max);
            radius[r][s] = if r > 0 { m.max(radius[r - 1][s]) } else { m };
        }
    }
    let circ =
        radius.iter().map(|row| row.iter().sum::<f32>()).fold(0.0, f32::max) / SECTORS as f32 * std::f32::consts::TAU;
    let cols = ((circ / SPACING).round() as usize).max(16);
    let mut mesh = TriMesh::default();
    for r in 0..rows {
        for c in 0..cols {
            let t = c as f32 / cols as f32;
            let a = t * std::f32::consts::TAU;
            let f = t * SECTORS as f32;
            let (i, w) = (f.floor() as usize % SECTORS, f.fract());
            let rad = radius[r][i] * (1.0 - w) + radius[r][(i + 1) % SECTORS] * w;
            mesh.positions.push(Vec3::new(centre.x + rad * a.cos(), centre.y + rad * a.sin(), row_z(r)));
        }
    }
    let n = cols as u32;
    for r in 0..rows as u32 - 1 {
        for c in 0..n {
            let (a, b) = (r * n + c, r * n + (c + 1) % n);
            // Outward-facing: counter-clockwise seen from outside.
            mesh.faces.extend([[a, b + n, b], [a, a + n, b + n]]);
        }
    }
    // Each tube vertex's source: the nearest trousers vertex's (a grid
    // would be faster; the tube is built once per template).
    let source = mesh
        .positions
        .iter()
        .map(|q| {
            let k = p.iter().enumerate().min_by(|x, y| x.1.distance_squared(*q).total_cmp(&y.1.distance_squared(*q)));
            k.map_or(0, |(k, _)| trousers.source[k])
        })
        .collect();
    Piece { mesh, source }
}

/// Smoothing and converging normals pull vertices into concave places
/// (armpits, the gluteal cleft): push each out until it is at least
/// [`MIN_CLEARANCE`] above the tangent plane of every body vertex within
/// 2.5 cm that faces it. A uniform grid finds those vertices (a BVH would do
/// too, but this stage depends on c3d-core only and the body is small).
pub(crate) fn push_out(mesh: &mut TriMesh, vertices: &[Vec3], faces: &[[u32; 3]]) {
    const CELL: f32 = 0.025;
    // As far as the grid reaches: with `LATERAL` the first pass may see no
    // vertex under a point found deep inside, and this one must.
    const NEAR: f32 = CELL;
    // About the body's edge length, so a vertex beneath is always among them.
    const LATERAL: f32 = 0.012;
    // The body's normals, smoothed: they turn sharply at small details
    // (nipples, navel), and pushes along them would fold the garment.
    let mut normals = vertex_normals(vertices, faces);
    let nbrs = crate::cut::neighbours(vertices.len(), faces);
    for _ in 0..NORMAL_SMOOTHING {
        let n0 = normals.clone();
        for (v, n) in normals.iter_mut().enumerate() {
            *n = nbrs[v].iter().fold(n0[v], |s, &u| s + n0[u as usize]).normalize_or_zero();
        }
    }
    let key = |p: Vec3| ((p / CELL).floor()).as_ivec3();
    let mut grid: std::collections::HashMap<c3d_core::glam::IVec3, Vec<u32>> = Default::default();
    for (v, p) in vertices.iter().enumerate() {
        grid.entry(key(*p)).or_default().push(v as u32);
    }
    let mut incident = vec![Vec::new(); vertices.len()];
    for (f, t) in faces.iter().enumerate() {
        for &v in t {
            incident[v as usize].push(f as u32);
        }
    }
    for _ in 0..3 {
        for g in mesh.positions.iter_mut() {
            let k = key(*g);
            let mut push = Vec3::ZERO;
            let mut worst = 0.0f32;
            let mut close: Vec<u32> = Vec::new();
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let Some(list) = grid.get(&(k + c3d_core::glam::IVec3::new(dx, dy, dz))) else { continue };
                        for &v in list {
                            let (b, n) = (vertices[v as usize], normals[v as usize]);
                            let d = *g - b;
                            if d.length_squared() < NEAR * NEAR {
                                close.push(v);
                            }
                            // Only vertices the garment point is over, not beside:
                            // on a convex patch a tangent plane a few cm away
                            // passes above the surface under the point (by the
                            // sagitta, 6 mm at 2.5 cm on a shoulder), and
                            // clearing it inflated the shoulders by that much.
                            let lateral = (d - n * d.dot(n)).length();
                            if d.length() > CELL
                                || lateral > LATERAL
                                || d.dot(n) < -0.5 * d.length() && d.length() > 0.02
                            {
                                continue;
                            }
                            let short = MIN_CLEARANCE - d.dot(n);
                            if short > worst {
                                worst = short;
                                push = n * short;
                            }
                        }
                    }
                }
            }
            *g += push;
            // Where the tangent planes disagree (a crotch, between two
            // thighs), the nearest triangle decides, among those around the
            // body vertices within `NEAR`.
            {
                let hit = close
                    .iter()
                    .flat_map(|&v| incident[v as usize].iter())
                    .map(|&f| {
                        let t = faces[f as usize].map(|v| vertices[v as usize]);
                        let q = c3d_core::geometry::closest_on_triangle(*g, t);
                        (g.distance_squared(q), q, (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero())
                    })
                    .min_by(|a, b| a.0.total_cmp(&b.0));
                if let Some((_, q, n)) = hit {
                    let short = MIN_CLEARANCE - (*g - q).dot(n);
                    if short > 0.0 {
                        *g += n * short;
                    }
                }
            }
        }
    }
}

/// Passes of neighbour averaging over the body's normals in `push_out`.
const NORMAL_SMOOTHING: usize = 12;

/// The least clearance `push_out` leaves between a template and the body.
pub const MIN_CLEARANCE: f32 = 0.004;

/// One midpoint subdivision (each triangle into four): the body's torso
/// and limbs have ~2 cm edges, the paper's garments ~1 cm.
fn subdivide(piece: &Piece) -> Piece {
    let mut out = piece.clone();
    out.mesh.faces.clear();
    let mut mid: std::collections::HashMap<(u32, u32), u32> = Default::default();
    let p = &piece.mesh.positions;
    let mut at = |a: u32, b: u32, out: &mut Piece| -> u32 {
        *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
            out.mesh.positions.push(0.5 * (p[a as usize] + p[b as usize]));
            out.source.push(piece.source[a.min(b) as usize]);
            out.mesh.positions.len() as u32 - 1
        })
    };
    for f in &piece.mesh.faces {
        let [a, b, c] = *f;
        let (ab, bc, ca) = (at(a, b, &mut out), at(b, c, &mut out), at(c, a, &mut out));
        out.mesh.faces.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    out
}

/// Laplacian smoothing of interior vertices (boundary loops stay).
/// Tangential relaxation: each interior vertex moves toward its
/// neighbours' mean within its tangent plane, so edges even out (the body
/// mesh has sub-millimetre edges that would make stiff, noisy springs)
/// without the surface shrinking.
fn relax(mesh: &mut TriMesh, iterations: usize) {
    let nbrs = smoothing_neighbours(mesh);
    for _ in 0..iterations {
        let p = mesh.positions.clone();
        let normals = vertex_normals(&p, &mesh.faces);
        for (v, n) in nbrs.iter().enumerate() {
            if n.is_empty() {
                continue;
            }
            let mean = n.iter().map(|&u| p[u as usize]).sum::<Vec3>() / n.len() as f32;
            let d = mean - p[v];
            mesh.positions[v] = p[v] + 0.5 * (d - normals[v] * d.dot(normals[v]));
        }
    }
}

/// Vertices on interior edges whose two triangles face more than 90° apart.
pub(crate) fn folded_vertices(mesh: &TriMesh) -> Vec<u32> {
    let p = &mesh.positions;
    let normal = |f: &[u32; 3]| {
        let [a, b, c] = f.map(|v| p[v as usize]);
        (b - a).cross(c - a).normalize_or_zero()
    };
    let mut by_edge: std::collections::HashMap<(u32, u32), Vec<Vec3>> = Default::default();
    for f in &mesh.faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            by_edge.entry((a.min(b), a.max(b))).or_default().push(normal(f));
        }
    }
    let mut out: Vec<u32> =
        by_edge.iter().filter(|(_, n)| n.len() == 2 && n[0].dot(n[1]) < 0.0).flat_map(|(e, _)| [e.0, e.1]).collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// Where a concave place (the gluteal cleft under a hem) still leaves a
/// crease folded over itself, smooths the crease's two-ring and clears
/// the body again, a few times at most.
fn unfold(mesh: &mut TriMesh, vertices: &[Vec3], faces: &[[u32; 3]]) {
    let nbrs = smoothing_neighbours(mesh);
    for _ in 0..16 {
        let folded = folded_vertices(mesh);
        if folded.is_empty() {
            return;
        }
        let mut near: std::collections::HashSet<u32> = folded.iter().copied().collect();
        for _ in 0..3 {
            let ring: Vec<u32> = near.iter().flat_map(|&v| nbrs[v as usize].iter().copied()).collect();
            near.extend(ring);
        }
        for _ in 0..4 {
            let p = mesh.positions.clone();
            for &v in &near {
                let n = &nbrs[v as usize];
                if !n.is_empty() {
                    let mean = n.iter().map(|&u| p[u as usize]).sum::<Vec3>() / n.len() as f32;
                    mesh.positions[v as usize] = p[v as usize].lerp(mean, 0.5);
                }
            }
        }
        push_out(mesh, vertices, faces);
    }
}

/// Each vertex's neighbours for smoothing: all of them inside the mesh;
/// on a boundary, its two neighbours along the loop, so a loop on a cut's
/// plane stays on it while it smooths.
fn smoothing_neighbours(mesh: &TriMesh) -> Vec<Vec<u32>> {
    let mut nbrs = crate::cut::neighbours(mesh.positions.len(), &mesh.faces);
    for l in boundary_loops(&mesh.faces) {
        for (k, &v) in l.iter().enumerate() {
            nbrs[v as usize] = vec![l[(k + l.len() - 1) % l.len()], l[(k + 1) % l.len()]];
        }
    }
    nbrs
}

fn smooth(mesh: &mut TriMesh, iterations: usize) {
    let nbrs = smoothing_neighbours(mesh);
    for _ in 0..iterations {
        let p = mesh.positions.clone();
        for (v, n) in nbrs.iter().enumerate() {
            if n.is_empty() {
                continue;
            }
            let mean = n.iter().map(|&u| p[u as usize]).sum::<Vec3>() / n.len() as f32;
            mesh.positions[v] = p[v].lerp(mean, 0.5);
        }
    }
}

/// Names each boundary loop by where it is.
pub(crate) fn name_loops(
    kind: Kind,
    mesh: &TriMesh,
    j: &[Vec3; 24],
) -> Result<Vec<(LoopName, Vec<u32>)>, TemplateError> {
    let loops = boundary_loops(&mesh.faces);
    // Upper garments: two cuffs (or armholes), then a neck and a hem, or
    // one opening where the front is open.
    let want: &[usize] = match kind {
        Kind::Tshirt | Kind::Top => &[3, 4],
        Kind::Trousers => &[3],
        Kind::Skirt => &[2],
    };
    if !want.contains(&loops.len()) {
        return Err(TemplateError::Loops { kind, got: loops.len(), want: *want.last().expect("non-empty") });
    }
    let centroid = |l: &[u32]| l.iter().map(|&v| mesh.positions[v as usize]).sum::<Vec3>() / l.len() as f32;
    let left_x = j[L_SHOULDER].x.signum();
    let torso_loops = loops.iter().filter(|l| (centroid(l).x - j[NECK].x).abs() <= 0.12).count();
    let top_z = loops
        .iter()
        .filter(|l| (centroid(l).x - j[NECK].x).abs() <= 0.12)
        .map(|l| centroid(l).z)
        .fold(f32::NEG_INFINITY, f32::max);
    let mut named: Vec<(LoopName, Vec<u32>)> = loops
        .into_iter()
        .map(|l| {
            let c = centroid(&l);
            let name = match kind {
                Kind::Tshirt | Kind::Top => {
                    if (c.x - j[NECK].x).abs() > 0.12 {
                        if c.x * left_x > 0.0 {
                            LoopName::LeftCuff
                        } else {
                            LoopName::RightCuff
                        }
                    } else if torso_loops == 1 {
                        LoopName::Opening
                    } else if c.z == top_z {
                        LoopName::Neck
                    } else {
                        LoopName::Hem
                    }
                }
                Kind::Trousers => {
                    if c.z > j[PELVIS].z - 0.1 {
                        LoopName::Waist
                    } else if c.x * left_x > 0.0 {
                        LoopName::LeftAnkle
                    } else {
                        LoopName::RightAnkle
                    }
                }
                Kind::Skirt => {
                    if c.z > j[PELVIS].z - 0.1 {
                        LoopName::Waist
                    } else {
                        LoopName::Hem
                    }
                }
            };
            (name, l)
        })
        .collect();
    let mut names: Vec<LoopName> = named.iter().map(|n| n.0).collect();
    names.sort_by_key(|n| *n as u8);
    names.dedup();
    if names.len() != named.len() {
        return Err(TemplateError::Loops { kind, got: named.len(), want: names.len() });
    }
    named.sort_by_key(|(n, _)| *n as u8);
    Ok(named)
}
