//! Registration of a garment onto the body graph (paper §4.1): the garment
//! becomes one offset and one mask value per graph vertex, so that every
//! garment, of any mesh, has the body's dimensionality.
//!
//! c3d's templates record their source body vertex, but that holds only for
//! c3d's own meshes; the offsets here are defined geometrically, so that
//! they hold for a user's garment too. For a graph vertex v of the rest
//! body, with c the garment's closest point to v:
//! - the garment **covers** v when c lies inside the garment's surface,
//!   not on its boundary (beyond a sleeve's hem the closest point is the
//!   hem itself), and v is, within [`RECIPROCAL_EDGES`] of the body's mean
//!   edge, the body's own closest point to c (so the forearm does not take
//!   the trousers' hip as its garment);
//! - then the mask is 1 and the offset is c − v; otherwise both are 0.
//!
//! The paper matched by non-rigid ICP and nearest neighbours; this is the
//! nearest-point half of it, without the ICP. Its error is reported the
//! paper's way (Fig. 13): every garment vertex's distance to the surface
//! rebuilt from the offsets ([`Registration::error`]).
//!
//! Skirts and dresses register on the paper's second topology
//! ([`BodyGraph::skirt`], [`crate::skirt`]): the same vertices with the
//! inner legs joined. The closest points are found from the body with its
//! inner legs smoothed across the gap, so that the panel between the legs
//! is covered; the offsets are still from the unsmoothed body. A garment's
//! later frames can follow its rest registration's closest points
//! ([`Registration::follow`]), as the paper registers once per sequence.

use c3d_core::geometry::{closest_feature, EDGE, FACE, VERTEX};
use c3d_core::glam::Vec3;
use c3d_core::measure::Inside;
use c3d_core::{BodyModel, TriMesh};
use std::borrow::Cow;
use std::collections::HashMap;

use crate::skirt::SkirtLegs;

/// Parts the graph leaves out, as the paper does (head, hands and feet):
/// SMPL joint indices of [`c3d_core::JOINT_NAMES`].
pub const DROPPED_PARTS: [u8; 5] = [15, 22, 23, 10, 11];

/// How far, in mean body edges, the body's closest point to the garment
/// point may lie from the vertex it registers.
pub const RECIPROCAL_EDGES: f32 = 2.0;

/// Garment points farther than this from the body register nowhere (m).
pub const MAX_OFFSET: f32 = 0.3;

/// The body mesh without head, hands and feet: the GCVAE's vertices.
#[derive(Clone, Debug)]
pub struct BodyGraph {
    /// The body vertex of each graph vertex.
    pub vertices: Vec<u32>,
    /// The body's faces whose corners are all kept, in graph indices.
    pub faces: Vec<[u32; 3]>,
    /// The whole body's faces (closest points on the body use them all).
    body_faces: Vec<[u32; 3]>,
    /// The skirt topology's cut, bridge and smoothing, when this is it.
    pub skirt: Option<SkirtLegs>,
}

/// Which of the two topologies a garment type registers on: skirts and
/// dresses on the skirt topology (paper §4.2), the rest on the body's.
pub fn skirt_like(garment: &str) -> bool {
    matches!(garment, "Skirt" | "Dress")
}

impl BodyGraph {
    /// The graph of `model`: every vertex whose part is not in
    /// [`DROPPED_PARTS`].
    pub fn new(model: &BodyModel) -> BodyGraph {
        let keep: Vec<bool> = model.parts.iter().map(|p| !DROPPED_PARTS.contains(p)).collect();
        Self::keeping(&model.faces, &keep)
    }

    /// The skirt topology of `model` ([`crate::skirt`]): the same vertices
    /// as [`BodyGraph::new`], the inner legs joined. Built on the mean
    /// shape in the rest pose.
    pub fn skirt(model: &BodyModel) -> Result<BodyGraph, String> {
        let keep: Vec<bool> = model.parts.iter().map(|p| !DROPPED_PARTS.contains(p)).collect();
        let theta = c3d_core::motion::rest_pose();
        let rest = model.pose(&[], &theta, Vec3::ZERO).map_err(|e| format!("the body model: {e}"))?;
        // The body's up (its Y) and front (its Z) in the world, turned by
        // the rest pose's root orientation.
        let turn = c3d_core::glam::Quat::from_scaled_axis(theta[0]);
        let frame = [turn * Vec3::Y, turn * Vec3::Z];
        let legs = SkirtLegs::new(&rest.vertices, &model.faces, &model.parts, &keep, rest.joints[0], frame)
            .map_err(|e| format!("the skirt topology: {e}"))?;
        let mut graph = Self::keeping(&legs.faces, &keep);
        graph.skirt = Some(legs);
        Ok(graph)
    }

    /// The body the closest points are taken from: `body` itself, or on
    /// the skirt topology `body` with its inner legs smoothed.
    pub fn matching<'a>(&self, body: &'a [Vec3]) -> Cow<'a, [Vec3]> {
        match &self.skirt {
            Some(legs) => Cow::Owned(legs.smooth(body)),
            None => Cow::Borrowed(body),
        }
    }

    /// The graph of the vertices `keep` marks, on a mesh of `faces`.
    pub fn keeping(faces: &[[u32; 3]], keep: &[bool]) -> BodyGraph {
        let mut index = vec![u32::MAX; keep.len()];
        let mut vertices = Vec::new();
        for (v, &k) in keep.iter().enumerate() {
            if k {
                index[v] = vertices.len() as u32;
                vertices.push(v as u32);
            }
        }
        let graph_faces = faces
            .iter()
            .filter(|f| f.iter().all(|&v| keep[v as usize]))
            .map(|f| f.map(|v| index[v as usize]))
            .collect();
        BodyGraph { vertices, faces: graph_faces, body_faces: faces.to_vec(), skirt: None }
    }

    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    /// How many of the body's faces are the skirt topology's bridge.
    fn bridge(&self) -> usize {
        self.skirt.as_ref().map_or(0, |s| s.bridge)
    }

    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    /// The graph's vertices' positions on a body of `body` vertices.
    pub fn positions(&self, body: &[Vec3]) -> Vec<Vec3> {
        self.vertices.iter().map(|&v| body[v as usize]).collect()
    }
}

/// A garment on the graph: per graph vertex, its offset from the body and
/// whether the garment is there.
#[derive(Clone, Debug, PartialEq)]
pub struct Registration {
    pub offsets: Vec<Vec3>,
    pub mask: Vec<bool>,
    /// Per covered graph vertex, the garment point it took: a garment
    /// face and barycentric weights.
    pub anchors: Vec<Option<(u32, [f32; 3])>>,
}

/// Barycentric weights of `c` on triangle `t` (c on or near it).
fn barycentric(c: Vec3, [a, b, d]: [Vec3; 3]) -> [f32; 3] {
    let (e0, e1, e2) = (b - a, d - a, c - a);
    let (d00, d01, d11, d20, d21) = (e0.dot(e0), e0.dot(e1), e1.dot(e1), e2.dot(e0), e2.dot(e1));
    let den = d00 * d11 - d01 * d01;
    if den.abs() < 1e-20 {
        return [1.0, 0.0, 0.0];
    }
    let v = (d11 * d20 - d01 * d21) / den;
    let w = (d00 * d21 - d01 * d20) / den;
    [1.0 - v - w, v, w]
}

/// The registration's own error (m): each garment vertex's distance to the
/// surface rebuilt from the offsets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegistrationError {
    pub mean: f32,
    pub p95: f32,
    pub max: f32,
}

/// Edges used by one face only: the garment's hems, cuffs and necklines.
pub(crate) fn boundary_edges(faces: &[[u32; 3]]) -> HashMap<(u32, u32), u32> {
    let mut uses: HashMap<(u32, u32), u32> = HashMap::new();
    for f in faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            *uses.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    uses.retain(|_, n| *n == 1);
    uses
}

fn mean_edge(positions: &[Vec3], faces: &[[u32; 3]]) -> f32 {
    let sum: f32 = faces
        .iter()
        .flat_map(|f| (0..3).map(move |k| (f[k], f[(k + 1) % 3])))
        .map(|(a, b)| positions[a as usize].distance(positions[b as usize]))
        .sum();
    sum / (3 * faces.len()).max(1) as f32
}

/// Registers `garment` on the graph of a rest body whose vertices are
/// `body` (the body the garment was draped on, in the garment's frame).
pub fn register(body: &[Vec3], graph: &BodyGraph, garment: &TriMesh) -> Registration {
    let matching = graph.matching(body);
    let on_garment = Inside::new(&garment.positions, &garment.faces);
    let on_body = Inside::new(&matching, &graph.body_faces);
    let boundary = boundary_edges(&garment.faces);
    let mut on_boundary = vec![false; garment.positions.len()];
    for &(a, b) in boundary.keys() {
        on_boundary[a as usize] = true;
        on_boundary[b as usize] = true;
    }
    // The reach is the body's own edge length (the bridge's long faces
    // left out), or a vertex's longest edge where that is longer (on the
    // skirt topology's smoothed sheets, whose faces are large).
    let reach = RECIPROCAL_EDGES * mean_edge(body, &graph.body_faces[..graph.body_faces.len() - graph.bridge()]);
    let mut longest = vec![0.0f32; body.len()];
    for f in &graph.body_faces {
        for k in 0..3 {
            let (a, b) = (f[k] as usize, f[(k + 1) % 3] as usize);
            let l = matching[a].distance(matching[b]);
            longest[a] = longest[a].max(l);
            longest[b] = longest[b].max(l);
        }
    }
    let n = graph.len();
    let mut reg = Registration { offsets: vec![Vec3::ZERO; n], mask: vec![false; n], anchors: vec![None; n] };
    for (g, &v) in graph.vertices.iter().enumerate() {
        let p = matching[v as usize];
        let Some((c, d, t)) = on_garment.closest(p) else { continue };
        if d > MAX_OFFSET {
            continue;
        }
        let face = garment.faces[t];
        let (_, feature) = closest_feature(p, on_garment.triangle(t));
        let off_the_edge = match feature {
            f if f >= FACE => false,
            f if f >= EDGE => {
                let (a, b) = (face[(f - EDGE) as usize], face[(f - EDGE + 1) as usize % 3]);
                boundary.contains_key(&(a.min(b), a.max(b)))
            }
            f => on_boundary[face[(f - VERTEX) as usize] as usize],
        };
        if off_the_edge {
            continue;
        }
        let back = on_body.closest(c).map_or(f32::INFINITY, |(q, _, _)| q.distance(p));
        if back > reach.max(RECIPROCAL_EDGES * longest[v as usize]).max(0.5 * d) {
            continue;
        }
        reg.offsets[g] = c - body[v as usize];
        reg.mask[g] = true;
        reg.anchors[g] = Some((t as u32, barycentric(c, on_garment.triangle(t))));
    }
    reg
}

impl Registration {
    /// The registration of a later frame of the same garment mesh: each
    /// covered graph vertex takes the same garment point (face and
    /// weights) on `garment`'s positions, its offset from `body` (all the
    /// body's vertices, posed as in that frame).
    pub fn follow(&self, body: &[Vec3], graph: &BodyGraph, garment: &TriMesh) -> Registration {
        let mut reg = self.clone();
        for (g, anchor) in self.anchors.iter().enumerate() {
            if let Some((t, w)) = anchor {
                let f = garment.faces[*t as usize].map(|v| garment.positions[v as usize]);
                let c = w[0] * f[0] + w[1] * f[1] + w[2] * f[2];
                reg.offsets[g] = c - body[graph.vertices[g] as usize];
            }
        }
        reg
    }

    /// The garment rebuilt from the offsets: every graph vertex moved by
    /// its offset, and the graph's faces whose corners are all masked.
    pub fn rebuild(&self, body: &[Vec3], graph: &BodyGraph) -> TriMesh {
        let positions = graph.positions(body).iter().zip(&self.offsets).map(|(p, o)| *p + *o).collect();
        let faces = graph.faces.iter().filter(|f| f.iter().all(|&v| self.mask[v as usize])).copied().collect();
        TriMesh { positions, faces, ..TriMesh::default() }
    }

    /// Each garment vertex's distance to the rebuilt surface (m; paper
    /// Fig. 13's heat map). `None` when nothing was covered.
    pub fn distances(&self, body: &[Vec3], graph: &BodyGraph, garment: &TriMesh) -> Option<Vec<f32>> {
        let rebuilt = self.rebuild(body, graph);
        if rebuilt.faces.is_empty() {
            return None;
        }
        let near = Inside::new(&rebuilt.positions, &rebuilt.faces);
        Some(garment.positions.iter().map(|&p| near.distance(p)).collect())
    }

    /// [`Registration::distances`] summed up: mean, 95th percentile, max.
    pub fn error(&self, body: &[Vec3], graph: &BodyGraph, garment: &TriMesh) -> Option<RegistrationError> {
        let mut d = self.distances(body, graph, garment)?;
        if d.is_empty() {
            return None;
        }
        d.sort_by(f32::total_cmp);
        let mean = d.iter().sum::<f32>() / d.len() as f32;
        let p95 = d[((d.len() - 1) as f32 * 0.95).round() as usize];
        Some(RegistrationError { mean, p95, max: d[d.len() - 1] })
    }

    /// How many graph vertices the garment covers.
    pub fn covered(&self) -> usize {
        self.mask.iter().filter(|&&m| m).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A UV sphere of radius `r` (outward wound), vertices and faces, with
    /// each vertex's polar angle.
    fn sphere(r: f32, rings: u32, segs: u32, max_polar: f32) -> (Vec<Vec3>, Vec<[u32; 3]>, Vec<f32>) {
        let (mut v, mut f, mut polar) = (vec![Vec3::new(0.0, 0.0, r)], Vec::new(), vec![0.0]);
        for i in 1..=rings {
            let th = max_polar * i as f32 / rings as f32;
            for j in 0..segs {
                let ph = std::f32::consts::TAU * j as f32 / segs as f32;
                v.push(r * Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()));
                polar.push(th);
            }
        }
        for j in 0..segs {
            f.push([0, 1 + j, 1 + (j + 1) % segs]);
        }
        for i in 0..rings - 1 {
            for j in 0..segs {
                let (a, b) = (1 + i * segs + j, 1 + i * segs + (j + 1) % segs);
                f.push([a, b + segs, b]);
                f.push([a, a + segs, b + segs]);
            }
        }
        (v, f, polar)
    }

    /// A cap 2 cm outside a ball covers exactly the ball's vertices under
    /// it, at offsets of 2 cm along the normal, and rebuilds within the
    /// ball mesh's chord error.
    #[test]
    fn a_cap_over_a_ball_registers_as_its_normal_offsets() {
        // The "body": a ball of radius 0.1 closed at the far pole by the
        // last ring converging (polar angle up to π).
        let (body, faces, polar) = sphere(0.1, 24, 32, std::f32::consts::PI * 0.999);
        let graph = BodyGraph::keeping(&faces, &vec![true; body.len()]);
        let cap_angle = 1.0;
        let (cap, cap_faces, _) = sphere(0.12, 30, 64, cap_angle);
        let garment = TriMesh { positions: cap, faces: cap_faces, ..TriMesh::default() };
        let reg = register(&body, &graph, &garment);
        for (g, &v) in graph.vertices.iter().enumerate() {
            let th = polar[v as usize];
            if th < cap_angle - 0.05 {
                assert!(reg.mask[g], "vertex {v} at polar {th} should be covered");
                let n = body[v as usize].normalize();
                assert!((reg.offsets[g].dot(n) - 0.02).abs() < 2e-3, "{:?}", reg.offsets[g]);
                assert!(reg.offsets[g].reject_from(n).length() < 2e-3, "{:?}", reg.offsets[g]);
            } else if th > cap_angle + 0.05 {
                assert!(!reg.mask[g], "vertex {v} at polar {th} is beyond the cap");
                assert_eq!(reg.offsets[g], Vec3::ZERO);
            }
        }
        let e = reg.error(&body, &graph, &garment).unwrap();
        // The cap's rim lies between ball rings (one ring is 7.5°, 1.6 cm
        // at the cap's radius), so its rim vertices are up to a ring away.
        assert!(e.mean < 2e-3 && e.max < 0.02, "{e:?}");
    }

    /// A later frame follows the rest registration's garment points: on
    /// the same meshes it is the registration itself; with the garment
    /// and the body both moved by one translation, the offsets stay; with
    /// the garment alone moved, they all change by that move.
    #[test]
    fn a_frame_follows_the_rest_registrations_garment_points() {
        let (body, faces, _) = sphere(0.1, 24, 32, std::f32::consts::PI * 0.999);
        let graph = BodyGraph::keeping(&faces, &vec![true; body.len()]);
        let (cap, cap_faces, _) = sphere(0.12, 30, 64, 1.0);
        let garment = TriMesh { positions: cap, faces: cap_faces, ..TriMesh::default() };
        let reg = register(&body, &graph, &garment);
        assert!(reg.covered() > 50);
        let same = reg.follow(&body, &graph, &garment);
        let worst = same.offsets.iter().zip(&reg.offsets).map(|(a, b)| a.distance(*b)).fold(0.0f32, f32::max);
        assert!(worst < 1e-6 && same.mask == reg.mask, "{worst}");
        let shift = Vec3::new(0.3, -0.2, 0.05);
        let moved = TriMesh { positions: garment.positions.iter().map(|p| *p + shift).collect(), ..garment.clone() };
        let body_moved: Vec<Vec3> = body.iter().map(|p| *p + shift).collect();
        let both = reg.follow(&body_moved, &graph, &moved);
        let worst = both.offsets.iter().zip(&reg.offsets).map(|(a, b)| a.distance(*b)).fold(0.0f32, f32::max);
        assert!(worst < 1e-5, "{worst}");
        let alone = reg.follow(&body, &graph, &moved);
        for (g, m) in reg.mask.iter().enumerate() {
            let d = alone.offsets[g] - reg.offsets[g];
            assert!(if *m { d.distance(shift) < 1e-5 } else { d == Vec3::ZERO }, "{g}: {d:?}");
        }
    }

    #[test]
    fn the_graph_drops_head_hands_and_feet() {
        let faces = [[0, 1, 2], [1, 3, 2], [2, 3, 4]];
        let graph = BodyGraph::keeping(&faces, &[true, true, true, true, false]);
        assert_eq!(graph.vertices, [0, 1, 2, 3]);
        assert_eq!(graph.faces, [[0, 1, 2], [1, 3, 2]]);
    }
}
