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

/// Distance a template sits outside the body, m.
pub const EASE: f32 = 0.015;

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
    #[error("the body has {got} part labels for {vertices} vertices")]
    Parts { got: usize, vertices: usize },
    #[error("the body can't be posed: {0}")]
    Body(String),
}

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
                let p = cut(&p, |p| (p - j[L_WRIST]).dot(dl));
                cut(&p, |p| (p - j[R_WRIST]).dot(dr))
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
    let normals = vertex_normals(&piece.mesh.positions, &piece.mesh.faces);
    let mut mesh = piece.mesh.clone();
    for (p, n) in mesh.positions.iter_mut().zip(&normals) {
        *p += *n * EASE;
    }
    smooth(&mut mesh, 4);
    push_out(&mut mesh.positions, vertices, faces);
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
    Ok(Template { kind, mesh, region, x, loops, body_vertex: piece.source, joints: *j })
}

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
        for s in 0..SECTORS {
            let m = (-3i32..=3).map(|k| raw[(s as i32 + k).rem_euclid(SECTORS as i32) as usize]).fold(0.0, f32::max);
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
fn push_out(garment: &mut [Vec3], vertices: &[Vec3], faces: &[[u32; 3]]) {
    const CELL: f32 = 0.025;
    let normals = vertex_normals(vertices, faces);
    let key = |p: Vec3| ((p / CELL).floor()).as_ivec3();
    let mut grid: std::collections::HashMap<c3d_core::glam::IVec3, Vec<u32>> = Default::default();
    for (v, p) in vertices.iter().enumerate() {
        grid.entry(key(*p)).or_default().push(v as u32);
    }
    for _ in 0..3 {
        for g in garment.iter_mut() {
            let k = key(*g);
            let mut push = Vec3::ZERO;
            let mut worst = 0.0f32;
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let Some(list) = grid.get(&(k + c3d_core::glam::IVec3::new(dx, dy, dz))) else { continue };
                        for &v in list {
                            let (b, n) = (vertices[v as usize], normals[v as usize]);
                            let d = *g - b;
                            // Only vertices the garment point is over, not beside.
                            if d.length() > CELL || d.dot(n) < -0.5 * d.length() && d.length() > 0.02 {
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
        }
    }
}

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
fn smooth(mesh: &mut TriMesh, iterations: usize) {
    let n = mesh.positions.len();
    let boundary: std::collections::HashSet<u32> = boundary_loops(&mesh.faces).into_iter().flatten().collect();
    let nbrs = crate::cut::neighbours(n, &mesh.faces);
    for _ in 0..iterations {
        let p = mesh.positions.clone();
        for v in 0..n {
            if boundary.contains(&(v as u32)) || nbrs[v].is_empty() {
                continue;
            }
            let mean = nbrs[v].iter().map(|&u| p[u as usize]).sum::<Vec3>() / nbrs[v].len() as f32;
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
    let want = match kind {
        Kind::Tshirt | Kind::Top => 4,
        Kind::Trousers => 3,
        Kind::Skirt => 2,
    };
    if loops.len() != want {
        return Err(TemplateError::Loops { kind, got: loops.len(), want });
    }
    let centroid = |l: &[u32]| l.iter().map(|&v| mesh.positions[v as usize]).sum::<Vec3>() / l.len() as f32;
    let left_x = j[L_SHOULDER].x.signum();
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
                    } else if c.z > j[NECK].z - 0.1 {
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
    named.sort_by_key(|(n, _)| *n as u8);
    Ok(named)
}
