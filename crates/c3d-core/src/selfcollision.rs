//! Body self-collision solving (paper §3.1, supplementary §7.1).
//!
//! **Detection.** Vertices are grouped into segments by body-part label.
//! For each designated pair of segments (armpits: upper arm vs torso;
//! crotch: thigh vs thigh; shins; elbows and knees: upper vs lower limb; forearm
//! and hand vs torso), the edges of one segment are tested against the
//! faces of the other and vice versa, through a uniform grid so only nearby
//! pairs are tested. Faces within one ring of an edge are skipped: they touch
//! it by construction, or fold with it in a joint crease.
//!
//! **Separation.** A plane is fitted to the intersection points (least
//! squares). Every vertex of either segment near the intersection that lies
//! on the wrong side of the plane is moved to its own side, leaving
//! [`SEPARATION`] (6 mm) between the parts, as CLOTH3D does so folded cloth
//! fits between them. Detection runs again afterwards.
//!
//! **Folds.** Skin that skinning folded over itself where garments go (the
//! groin under a swung thigh, the armpit under a swung arm) is smoothed
//! out ([`SelfCollision::unfold`]).
//!
//! **Classification.** A frame is clean, solvable (fixed), or unsolvable:
//! an arm part intersecting a leg part, a penetration deeper than
//! [`MAX_DEPTH`], or intersections that remain after [`PASSES`] passes.

use std::collections::HashMap;

use glam::{Mat3, Vec3};
use rayon::prelude::*;

use crate::body::{BodyModel, Posed};
use crate::geometry::closest_on_triangle;

/// Gap left between separated parts, m: room for cloth on both (each kept
/// the solver's 2 mm contact margin off the skin) plus its 2 mm layer gap,
/// so the thighs of trousers fit between thighs (`c3d_sim::solver::Config`).
pub const SEPARATION: f32 = 2.0 * 0.002 + 0.002;
/// Deepest penetration still solved, m.
pub const MAX_DEPTH: f32 = 0.04;
/// Separation passes before a frame is declared unsolvable.
pub const PASSES: usize = 16;
/// Grid cell size for the edge-face search, m.
const CELL: f32 = 0.03;
/// How far around the intersection points vertices are examined, m.
const REACH: f32 = 0.03;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Segment {
    Torso,
    LeftUpperArm,
    RightUpperArm,
    LeftForearm,
    RightForearm,
    LeftHand,
    RightHand,
    LeftThigh,
    RightThigh,
    LeftShin,
    RightShin,
    LeftFoot,
    RightFoot,
    Head,
}

use Segment::*;

impl Segment {
    /// The segment of a vertex labelled with an SMPL joint index.
    fn of_joint(j: u8) -> Segment {
        match j {
            0 | 3 | 6 | 9 | 13 | 14 => Torso,
            12 | 15 => Head,
            16 => LeftUpperArm,
            17 => RightUpperArm,
            18 => LeftForearm,
            19 => RightForearm,
            20 | 22 => LeftHand,
            21 | 23 => RightHand,
            1 => LeftThigh,
            2 => RightThigh,
            4 => LeftShin,
            5 => RightShin,
            7 | 10 => LeftFoot,
            _ => RightFoot,
        }
    }

    fn is_arm(self) -> bool {
        matches!(self, LeftUpperArm | RightUpperArm | LeftForearm | RightForearm | LeftHand | RightHand)
    }

    fn is_leg(self) -> bool {
        matches!(self, LeftThigh | RightThigh | LeftShin | RightShin | LeftFoot | RightFoot)
    }

    fn name(self) -> &'static str {
        match self {
            Torso => "torso",
            LeftUpperArm => "left upper arm",
            RightUpperArm => "right upper arm",
            LeftForearm => "left forearm",
            RightForearm => "right forearm",
            LeftHand => "left hand",
            RightHand => "right hand",
            LeftThigh => "left thigh",
            RightThigh => "right thigh",
            LeftShin => "left shin",
            RightShin => "right shin",
            LeftFoot => "left foot",
            RightFoot => "right foot",
            Head => "head",
        }
    }
}

/// Pairs that are solved when they intersect a little.
const SOLVABLE: &[(Segment, Segment)] = &[
    (LeftUpperArm, Torso),
    (RightUpperArm, Torso),
    (LeftForearm, Torso),
    (RightForearm, Torso),
    (LeftHand, Torso),
    (RightHand, Torso),
    (LeftThigh, RightThigh),
    (LeftUpperArm, LeftForearm),
    (RightUpperArm, RightForearm),
    (LeftThigh, LeftShin),
    (RightThigh, RightShin),
    (LeftShin, RightShin),
];

/// What happened to one frame.
#[derive(Clone, Debug, PartialEq)]
pub enum FrameClass {
    Clean,
    /// Fixed: `moved` vertices were moved, the deepest by `depth` m.
    Solved {
        moved: usize,
        depth: f32,
    },
    Unsolvable {
        reason: String,
    },
}

/// Frame counts per class over a motion.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report {
    pub clean: usize,
    pub solved: usize,
    pub unsolvable: usize,
    /// The first unsolvable frame and why.
    pub first_unsolvable: Option<(usize, String)>,
}

/// Precomputed segments of one body model.
#[derive(Clone, Debug)]
pub struct SelfCollision {
    faces: Vec<[u32; 3]>,
    /// One-ring neighbours of each vertex.
    neighbours: Vec<Vec<u32>>,
    /// Faces of each segment.
    segment_faces: HashMap<Segment, Vec<u32>>,
    /// Vertices of each segment.
    segment_vertices: HashMap<Segment, Vec<u32>>,
    pairs: Vec<(Segment, Segment)>,
    /// Each vertex's own segment, by its body-part label.
    label: Vec<Segment>,
    /// The interior edges of the parts garments cover ([`CREASE_PARTS`]) as
    /// their two faces, where the template is not folded
    /// ([`SelfCollision::unfold`]).
    creases: Vec<[u32; 2]>,
}

/// Body parts (SMPL joints) whose folds [`SelfCollision::unfold`] smooths
/// out: every part a garment covers (pelvis, spine, collars, neck, arms to
/// the wrist, legs to the ankle). Linear blend skinning folds the skin over
/// itself wherever a joint bends far: the groin as a thigh swings forward,
/// and the armpit as a running arm swings down and back, where three face
/// pairs of the upper arm ended back to back and a running T-shirt's
/// vertex lying in the crease read 5.4 mm inside the body (issue 11's
/// five-motion check, `run` with seed 5, frame 47). Head, hands and feet
/// carry no garment and keep their folds (the toes fold through themselves
/// at rest-like poses).
const CREASE_PARTS: [u8; 15] = [0, 1, 2, 3, 4, 5, 6, 9, 12, 13, 14, 16, 17, 18, 19];
/// Frames either side over which [`SelfCollision::solve_frames`] fades a
/// frame's correction in and out.
const FADE: usize = 4;
/// Smoothing passes of [`SelfCollision::unfold`] at most.
const UNFOLD_PASSES: usize = 8;

fn face_normal(v: &[Vec3], f: [u32; 3]) -> Vec3 {
    let [a, b, c] = f.map(|i| v[i as usize]);
    (b - a).cross(c - a).normalize_or_zero()
}

fn segment_triangle(p: Vec3, q: Vec3, [a, b, c]: [Vec3; 3]) -> Option<Vec3> {
    // Möller–Trumbore, restricted to the segment p..q.
    let d = q - p;
    let (e1, e2) = (b - a, c - a);
    let h = d.cross(e2);
    let det = e1.dot(h);
    if det.abs() < 1e-12 {
        return None;
    }
    let inv = 1.0 / det;
    let s = p - a;
    let u = s.dot(h) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let qv = s.cross(e1);
    let v = d.dot(qv) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(qv) * inv;
    (0.0..=1.0).contains(&t).then(|| p + d * t)
}

fn cell(p: Vec3) -> [i32; 3] {
    (p / CELL).floor().as_ivec3().to_array()
}

/// The eigenvector of a symmetric 3×3 matrix with the smallest eigenvalue,
/// by power iteration on (tr·I − C).
fn smallest_eigenvector(c: Mat3) -> Vec3 {
    let m = Mat3::from_diagonal(Vec3::splat(c.x_axis.x + c.y_axis.y + c.z_axis.z)) - c;
    let mut v = Vec3::new(0.577, 0.577, 0.577);
    for _ in 0..64 {
        let w = m * v;
        if w.length_squared() < 1e-30 {
            break;
        }
        v = w.normalize();
    }
    v
}

impl SelfCollision {
    pub fn new(model: &BodyModel) -> Self {
        let seg_of = |v: u32| Segment::of_joint(model.parts[v as usize]);
        let mut segment_faces: HashMap<Segment, Vec<u32>> = HashMap::new();
        for (i, f) in model.faces.iter().enumerate() {
            let s = f.map(seg_of);
            // A face belongs to the segment of at least two of its vertices.
            let owner = if s[0] == s[1] || s[0] == s[2] {
                Some(s[0])
            } else if s[1] == s[2] {
                Some(s[1])
            } else {
                None
            };
            if let Some(o) = owner {
                segment_faces.entry(o).or_default().push(i as u32);
            }
        }
        // A segment's vertices: those labelled with it, and every vertex of
        // its faces. A face at a segment's edge can have a vertex of the next
        // segment (a knee face of the shin with a thigh vertex); left in
        // place, it keeps the face through the other part.
        let mut segment_vertices: HashMap<Segment, Vec<u32>> = HashMap::new();
        for v in 0..model.vertex_count() as u32 {
            segment_vertices.entry(seg_of(v)).or_default().push(v);
        }
        for (seg, faces) in &segment_faces {
            let list = segment_vertices.entry(*seg).or_default();
            list.extend(faces.iter().flat_map(|&f| model.faces[f as usize]));
            list.sort_unstable();
            list.dedup();
        }
        // Incompatible pairs first: an arm in a leg rejects the frame whatever else.
        let arms = [LeftUpperArm, RightUpperArm, LeftForearm, RightForearm, LeftHand, RightHand];
        let legs = [LeftThigh, RightThigh, LeftShin, RightShin, LeftFoot, RightFoot];
        let mut pairs: Vec<(Segment, Segment)> = arms.iter().flat_map(|&a| legs.map(|l| (a, l))).collect();
        pairs.extend_from_slice(SOLVABLE);
        let mut neighbours = vec![Vec::new(); model.vertex_count()];
        for f in &model.faces {
            for k in 0..3 {
                let (i, j) = (f[k], f[(k + 1) % 3]);
                neighbours[i as usize].push(j);
                neighbours[j as usize].push(i);
            }
        }
        neighbours.iter_mut().for_each(|n| {
            n.sort_unstable();
            n.dedup();
        });
        let label = (0..model.vertex_count() as u32).map(seg_of).collect();
        let covered = |f: u32| model.faces[f as usize].iter().all(|&v| CREASE_PARTS.contains(&model.parts[v as usize]));
        let rest_normal = |f: u32| face_normal(&model.template, model.faces[f as usize]);
        // Each interior edge once, as its two faces, lower index first.
        let mut creases: Vec<[u32; 2]> = crate::geometry::edge_neighbours(&model.faces)
            .iter()
            .enumerate()
            .flat_map(|(f, across)| across.iter().map(move |&g| [f as u32, g]))
            .filter(|&[f, g]| g != u32::MAX && f < g && covered(f) && covered(g))
            .filter(|&[f, g]| rest_normal(f).dot(rest_normal(g)) > 0.0)
            .collect();
        creases.sort_unstable();
        SelfCollision { faces: model.faces.clone(), neighbours, segment_faces, segment_vertices, pairs, label, creases }
    }

    /// How many neighbouring face pairs of the parts garments cover are
    /// folded back to back in `v` ([`SelfCollision::unfold`] smooths them out).
    pub fn folds(&self, v: &[Vec3]) -> usize {
        self.folded(v).len()
    }

    fn folded(&self, v: &[Vec3]) -> Vec<[u32; 2]> {
        let n = |f: u32| face_normal(v, self.faces[f as usize]);
        self.creases.iter().filter(|[f, g]| n(*f).dot(n(*g)) < 0.0).copied().collect()
    }

    /// Smooths out the folds of the parts garments cover ([`CREASE_PARTS`]):
    /// where a thigh swung forward folds the groin's skin over itself (or an
    /// arm the armpit's), two neighbouring faces that the template has at an
    /// open angle end up back to back (their normals opposed), and the
    /// fold's inverted sheet turns the crease between thigh and pelvis into
    /// "inside" for every winding-number test, so cloth lying in the crease
    /// counts as 9 mm deep in the thigh (`run`'s trousers, issue 11). The
    /// vertices of each folded pair and their one-ring are moved to the
    /// mean of their neighbours (a Jacobi Laplacian pass), until no pair is
    /// folded or [`UNFOLD_PASSES`] are done. Edge-face tests skip such
    /// pairs: they share an edge. Returns the vertices moved.
    pub fn unfold(&self, v: &mut [Vec3]) -> usize {
        let mut moved = std::collections::BTreeSet::new();
        for _ in 0..UNFOLD_PASSES {
            let folded = self.folded(v);
            if folded.is_empty() {
                break;
            }
            let mut region = std::collections::BTreeSet::new();
            for &[f, g] in &folded {
                for &i in self.faces[f as usize].iter().chain(&self.faces[g as usize]) {
                    region.insert(i);
                    region.extend(self.neighbours[i as usize].iter().copied());
                }
            }
            let smoothed: Vec<(u32, Vec3)> = region
                .iter()
                .map(|&i| {
                    let ring = &self.neighbours[i as usize];
                    (i, ring.iter().map(|&j| v[j as usize]).sum::<Vec3>() / ring.len().max(1) as f32)
                })
                .collect();
            for (i, p) in smoothed {
                v[i as usize] = p;
            }
            moved.extend(region);
        }
        moved.len()
    }

    /// Intersection points between the edges of one segment and the faces
    /// of the other, both ways.
    fn intersections(&self, v: &[Vec3], a: Segment, b: Segment) -> Vec<Vec3> {
        let empty = Vec::new();
        let fa = self.segment_faces.get(&a).unwrap_or(&empty);
        let fb = self.segment_faces.get(&b).unwrap_or(&empty);
        let mut points = Vec::new();
        for (edges_of, faces_of) in [(fa, fb), (fb, fa)] {
            // Only faces inside the other segment's box can meet it.
            let (lo, hi) = edges_of
                .iter()
                .flat_map(|&f| self.faces[f as usize])
                .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), i| {
                    (lo.min(v[i as usize]), hi.max(v[i as usize]))
                });
            let mut grid: HashMap<[i32; 3], Vec<u32>> = HashMap::new();
            for &f in faces_of {
                let t = self.faces[f as usize].map(|i| v[i as usize]);
                let (flo, fhi) = (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]));
                if fhi.cmplt(lo).any() || flo.cmpgt(hi).any() {
                    continue;
                }
                let (c0, c1) = (cell(flo), cell(fhi));
                for x in c0[0]..=c1[0] {
                    for y in c0[1]..=c1[1] {
                        for z in c0[2]..=c1[2] {
                            grid.entry([x, y, z]).or_default().push(f);
                        }
                    }
                }
            }
            if grid.is_empty() {
                continue;
            }
            let mut tested = std::collections::HashSet::new();
            for &f in edges_of {
                let tri = self.faces[f as usize];
                for k in 0..3 {
                    let (i, j) = (tri[k], tri[(k + 1) % 3]);
                    if i > j {
                        continue; // each undirected edge once (the other face has it as j > i)
                    }
                    let (p, q) = (v[i as usize], v[j as usize]);
                    let (c0, c1) = (cell(p.min(q)), cell(p.max(q)));
                    tested.clear();
                    for x in c0[0]..=c1[0] {
                        for y in c0[1]..=c1[1] {
                            for z in c0[2]..=c1[2] {
                                for &g in grid.get(&[x, y, z]).into_iter().flatten() {
                                    let other = self.faces[g as usize];
                                    // Faces within one ring of the edge touch it
                                    // by construction, or fold with it in a
                                    // joint crease: not a collision of parts.
                                    let close = |o: &u32| {
                                        *o == i
                                            || *o == j
                                            || self.neighbours[i as usize].binary_search(o).is_ok()
                                            || self.neighbours[j as usize].binary_search(o).is_ok()
                                    };
                                    if other.iter().any(close) || !tested.insert(g) {
                                        continue;
                                    }
                                    if let Some(hit) = segment_triangle(p, q, other.map(|o| v[o as usize])) {
                                        points.push(hit);
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        points
    }

    /// Intersections per designated pair, for diagnostics: (pair name, count).
    pub fn intersections_by_pair(&self, v: &[Vec3]) -> Vec<(String, usize)> {
        self.pairs
            .iter()
            .map(|&(a, b)| (format!("{} / {}", a.name(), b.name()), self.intersections(v, a, b).len()))
            .filter(|(_, n)| *n > 0)
            .collect()
    }

    /// Number of edge-face intersections over all designated pairs.
    pub fn count_intersections(&self, v: &[Vec3]) -> usize {
        self.pairs.iter().map(|&(a, b)| self.intersections(v, a, b).len()).sum()
    }

    /// Vertices of `inner` near `centre` that lie behind the surface of
    /// `outer` (inside it), with how deep.
    fn inside(&self, v: &[Vec3], inner: Segment, outer: Segment, centre: Vec3, radius: f32) -> Vec<(u32, f32)> {
        let empty = Vec::new();
        let faces: Vec<[Vec3; 3]> = self
            .segment_faces
            .get(&outer)
            .unwrap_or(&empty)
            .iter()
            .map(|&f| self.faces[f as usize].map(|i| v[i as usize]))
            .filter(|t| t.iter().any(|p| p.distance(centre) < radius + REACH))
            .collect();
        let ids = self.segment_vertices.get(&inner).map(Vec::as_slice).unwrap_or(&[]);
        ids.iter()
            .filter(|&&i| v[i as usize].distance(centre) < radius)
            .filter_map(|&i| {
                let p = v[i as usize];
                let (q, n) = faces
                    .iter()
                    .map(|t| (closest_on_triangle(p, *t), (t[1] - t[0]).cross(t[2] - t[0])))
                    .min_by(|a, b| p.distance_squared(a.0).total_cmp(&p.distance_squared(b.0)))?;
                let behind = -(p - q).dot(n.normalize_or_zero());
                (p.distance(q) < REACH && behind > 0.0).then_some((i, behind))
            })
            .collect()
    }

    /// Separates one intersecting pair: the vertices of each segment that are
    /// inside the other move to their own side of the plane fitted to the
    /// intersection points. Returns the number moved and the deepest.
    fn separate(&self, v: &mut [Vec3], a: Segment, b: Segment, points: &[Vec3]) -> (usize, f32) {
        let centre = points.iter().copied().sum::<Vec3>() / points.len() as f32;
        let radius = points.iter().map(|p| p.distance(centre)).fold(0.0, f32::max) + REACH;
        let ins_a = self.inside(v, a, b, centre, radius);
        let ins_b = self.inside(v, b, a, centre, radius);
        // The centroid of a segment's vertices near the contact.
        let mean = |s: Segment| {
            let all = self.segment_vertices.get(&s).map(Vec::as_slice).unwrap_or(&[]);
            let near: Vec<Vec3> = all.iter().map(|&i| v[i as usize]).filter(|p| p.distance(centre) < radius).collect();
            near.iter().copied().sum::<Vec3>() / near.len().max(1) as f32
        };
        let towards_a = mean(a) - mean(b);
        let t = towards_a.normalize_or_zero();
        let fitted = if points.len() >= 6 {
            let cov = points.iter().fold(Mat3::ZERO, |m, p| {
                let d = *p - centre;
                m + Mat3::from_cols(d * d.x, d * d.y, d * d.z)
            });
            smallest_eigenvector(cov)
        } else {
            t
        };
        // Too few points, or a plane that would slide the parts along each
        // other rather than apart: separate along the line between them.
        let mut n = if fitted.dot(t).abs() < 0.5 { t } else { fitted.normalize_or_zero() };
        if n.dot(t) < 0.0 {
            n = -n;
        }
        // Depth is how far the inside vertices are behind the other surface;
        // every nearby vertex on the wrong side of the plane moves, so the
        // two parts end up separated by the plane with the gap between them.
        let depth = ins_a.iter().chain(&ins_b).map(|&(_, d)| d).fold(0.0, f32::max);
        let half = SEPARATION / 2.0;
        let mut moved = 0;
        let of = |s: Segment| self.segment_vertices.get(&s).map(Vec::as_slice).unwrap_or(&[]);
        for (s, other, side) in [(a, b, 1.0f32), (b, a, -1.0)] {
            for &i in of(s) {
                let p = v[i as usize];
                // The other part's own vertices (where the two join, at a
                // knee or an elbow) move with it.
                if p.distance(centre) >= radius || self.label[i as usize] == other {
                    continue;
                }
                let d = side * n.dot(p - centre);
                if d < half {
                    v[i as usize] += n * side * (half - d);
                    moved += 1;
                }
            }
        }
        (moved, depth)
    }

    /// Detects, classifies and (when solvable) fixes one frame in place.
    pub fn solve(&self, v: &mut [Vec3]) -> FrameClass {
        match self.separate_all(v) {
            Err(reason) => FrameClass::Unsolvable { reason },
            Ok((moved, depth, any)) => {
                let unfolded = self.unfold(v);
                if any || unfolded > 0 {
                    FrameClass::Solved { moved: moved + unfolded, depth }
                } else {
                    FrameClass::Clean
                }
            }
        }
    }

    /// The intersections of one frame separated, pass after pass: the
    /// vertices moved, the deepest penetration and whether there was any,
    /// or why the frame is unsolvable.
    fn separate_all(&self, v: &mut [Vec3]) -> Result<(usize, f32, bool), String> {
        let (mut moved, mut depth, mut any) = (0, 0.0f32, false);
        for pass in 0..=PASSES {
            let mut hit = false;
            for &(a, b) in &self.pairs {
                let points = self.intersections(v, a, b);
                if points.is_empty() {
                    continue;
                }
                if a.is_arm() && b.is_leg() {
                    return Err(format!("{} intersects {}", a.name(), b.name()));
                }
                if pass == PASSES {
                    return Err(format!("{} and {} still intersect after {PASSES} passes", a.name(), b.name()));
                }
                hit = true;
                let (m, d) = self.separate(v, a, b, &points);
                if d > MAX_DEPTH {
                    return Err(format!("{} penetrates {} by {:.1} cm", a.name(), b.name(), d * 100.0));
                }
                moved += m;
                depth = depth.max(d);
            }
            any |= hit;
            if !hit {
                break;
            }
        }
        Ok((moved, depth, any))
    }

    /// Solves every frame of a posed motion (in parallel), the frames in
    /// time order, so that the correction does not make the skin jump. A
    /// self-collision or a fold comes and goes with the pose, and solved
    /// only on the frames where it is the skin jumped: an upper arm's
    /// vertex moved 38 mm by one frame's solve and 0 by the next, over a
    /// second of `run` (`a_running_arm_leaves_no_fold_in_the_armpit`),
    /// which kicks the cloth lying on it. So each frame is first solved on
    /// its own ([`SelfCollision::solve`]), as a displacement of the posed
    /// vertices; every vertex then takes, of the displacements of the
    /// frames within [`FADE`] of its own, the largest after weighting by
    /// 1 − |Δframe| / (FADE + 1), and the frame is solved again from there
    /// (what the blend left folded or intersecting; usually little). A
    /// frame that is unsolvable on its own stays as posed.
    pub fn solve_frames(&self, frames: &mut [Posed]) -> (Vec<FrameClass>, Report) {
        let own: Vec<(FrameClass, Vec<(u32, Vec3)>)> = frames
            .par_iter()
            .map(|f| {
                let mut v = f.vertices.clone();
                let class = self.solve(&mut v);
                let moves = v
                    .iter()
                    .zip(&f.vertices)
                    .enumerate()
                    .filter(|(_, (a, b))| a != b)
                    .map(|(i, (a, b))| (i as u32, *a - *b))
                    .collect();
                (class, moves)
            })
            .collect();
        let n = frames.len();
        let unsolvable = |g: usize| matches!(own[g].0, FrameClass::Unsolvable { .. });
        let classes: Vec<FrameClass> = frames
            .par_iter_mut()
            .enumerate()
            .map(|(f, frame)| {
                if unsolvable(f) {
                    return own[f].0.clone();
                }
                // (A BTreeMap and frames in order: the same choice on every run.)
                let mut pick: std::collections::BTreeMap<u32, (f32, Vec3)> = Default::default();
                for g in (f.saturating_sub(FADE)..(f + FADE + 1).min(n)).filter(|&g| !unsolvable(g)) {
                    let w = 1.0 - f.abs_diff(g) as f32 / (FADE + 1) as f32;
                    for &(i, d) in &own[g].1 {
                        let e = pick.entry(i).or_insert((0.0, Vec3::ZERO));
                        if w * d.length() > e.0 {
                            *e = (w * d.length(), w * d);
                        }
                    }
                }
                let posed = frame.vertices.clone();
                for (&i, &(_, d)) in &pick {
                    frame.vertices[i as usize] += d;
                }
                match self.solve(&mut frame.vertices) {
                    FrameClass::Clean if pick.is_empty() => FrameClass::Clean,
                    FrameClass::Clean => FrameClass::Solved { moved: pick.len(), depth: 0.0 },
                    FrameClass::Solved { moved, depth } => {
                        let first = match own[f].0 {
                            FrameClass::Solved { depth, .. } => depth,
                            _ => 0.0,
                        };
                        FrameClass::Solved { moved: moved.max(pick.len()), depth: depth.max(first) }
                    }
                    // The blend left what its own solve does not: take that.
                    FrameClass::Unsolvable { .. } => {
                        frame.vertices.clone_from(&posed);
                        for &(i, d) in &own[f].1 {
                            frame.vertices[i as usize] += d;
                        }
                        own[f].0.clone()
                    }
                }
            })
            .collect();
        let mut r = Report::default();
        for (k, c) in classes.iter().enumerate() {
            match c {
                FrameClass::Clean => r.clean += 1,
                FrameClass::Solved { .. } => r.solved += 1,
                FrameClass::Unsolvable { reason } => {
                    r.unsolvable += 1;
                    if r.first_unsolvable.is_none() {
                        r.first_unsolvable = Some((k, reason.clone()));
                    }
                }
            }
        }
        (classes, r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_triangle_hits_and_misses() {
        let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let hit = segment_triangle(Vec3::new(0.2, 0.2, -1.0), Vec3::new(0.2, 0.2, 1.0), tri).unwrap();
        assert!(hit.abs_diff_eq(Vec3::new(0.2, 0.2, 0.0), 1e-6));
        assert!(segment_triangle(Vec3::new(0.2, 0.2, 0.5), Vec3::new(0.2, 0.2, 1.0), tri).is_none());
        assert!(segment_triangle(Vec3::new(0.8, 0.8, -1.0), Vec3::new(0.8, 0.8, 1.0), tri).is_none());
    }

    #[test]
    fn plane_normal_of_a_flat_cloud() {
        let c = [
            Vec3::new(1.0, 0.0, 0.01),
            Vec3::new(-1.0, 0.0, -0.01),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.0, -1.0, 0.0),
        ]
        .iter()
        .fold(Mat3::ZERO, |m, d| m + Mat3::from_cols(*d * d.x, *d * d.y, *d * d.z));
        let n = smallest_eigenvector(c);
        assert!(n.z.abs() > 0.99, "{n}");
    }
}
