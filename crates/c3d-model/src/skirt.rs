//! The paper's second body topology, SMPL-Skirt (§4.2, Fig. 4), on the
//! open body: the same vertices as the body graph, with the inner legs
//! joined, for skirts and dresses.
//!
//! 1. **Seams.** Down each leg, the path from the crotch (the lowest
//!    pelvis or thigh vertex on the midline) to the ankle's opening that
//!    keeps to the leg's inner side (Dijkstra, each edge's length weighed
//!    up where the normal turns away from the other leg). The two paths
//!    share the crotch: one seam S from the left ankle to the right.
//! 2. **Cut.** The faces around S on its front side (each seam vertex's
//!    fan between its two seam edges) are removed: a column one fan wide
//!    down the inside of each leg, joined at the crotch. Its other rim is
//!    the chain F.
//! 3. **Bridge.** S's two halves are zipped together from the crotch down
//!    (a back sheet between the legs), and so are F's from its middle (a
//!    front sheet): the legs become one tube, open at a hem from ankle to
//!    ankle. New faces take the winding of the faces they border.
//! 4. **Smoothing**, for registration only ([`SkirtLegs::smooth`]): the
//!    new faces span the gap between the legs, so the inner sides of the
//!    legs are relaxed by Laplacian smoothing over the new topology until
//!    the sheets lie across the front and back of the gap, where a
//!    skirt's panels are. Offsets are still taken from the unsmoothed
//!    body, as the paper does.
//!
//! Written here: it is particular to the paper's topology, and no crate
//! does it.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap, HashSet};

use c3d_core::glam::Vec3;

/// Left and right legs' parts (SMPL joints: hip, knee, ankle).
const LEFT_LEG: [u8; 3] = [1, 4, 7];
const RIGHT_LEG: [u8; 3] = [2, 5, 8];
const PELVIS: u8 = 0;

/// How much an edge's cost grows as its end's normal turns from the other
/// leg: length × (1 + TURN_COST × (1 − n·inward)).
const TURN_COST: f32 = 8.0;

/// Leg vertices whose normal faces the other leg (n·inward above this)
/// are smoothed: the inner side, short of the front and back, which stay
/// put so that the smoothed vertices do not slide off them into the gap.
const SMOOTH_FACING: f32 = 0.2;

/// Laplacian smoothing: iterations and step.
pub const SMOOTH_ITERATIONS: usize = 400;
const SMOOTH_STEP: f32 = 0.5;

/// What the skirt topology changes on the body mesh: its faces (in body
/// vertex indices), and which body vertices registration smooths.
#[derive(Clone, Debug, PartialEq)]
pub struct SkirtLegs {
    /// The body's faces with the inner columns removed and the bridge
    /// added (body vertex indices; the faces of dropped parts included).
    pub faces: Vec<[u32; 3]>,
    /// How many of `faces` are new (they come last).
    pub bridge: usize,
    /// The seam S, left ankle → crotch → right ankle (body indices).
    pub seam: Vec<u32>,
    /// Body vertices the registration smooths, ascending.
    pub smoothed: Vec<u32>,
    /// Each smoothed vertex's neighbours over the new faces (parallel to
    /// `smoothed`).
    neighbours: Vec<Vec<u32>>,
}

/// Each of `n` vertices' neighbours over `faces`, ascending.
fn neighbours_of(n: usize, faces: &[[u32; 3]]) -> Vec<Vec<u32>> {
    let mut out = vec![Vec::new(); n];
    for [a, b] in crate::pool::mesh_edges(faces) {
        out[a as usize].push(b);
        out[b as usize].push(a);
    }
    out
}

/// Directed edge → the face that has it.
fn directed(faces: &[[u32; 3]], alive: &[bool]) -> HashMap<(u32, u32), usize> {
    let mut map = HashMap::new();
    for (i, f) in faces.iter().enumerate() {
        if alive[i] {
            for k in 0..3 {
                map.insert((f[k], f[(k + 1) % 3]), i);
            }
        }
    }
    map
}

/// The vertex after (`next` = true) or before `v` in face `f`'s winding.
fn around(f: [u32; 3], v: u32, next: bool) -> u32 {
    let k = f.iter().position(|&x| x == v).expect("the face has the vertex");
    f[if next { (k + 1) % 3 } else { (k + 2) % 3 }]
}

/// The fan of `v` from its neighbour `entry` to `stop` (or to the mesh's
/// boundary): with `left`, faces wound (entry → v), turning so; else
/// faces wound (v → entry). Returns the faces and the rim vertices
/// between `entry` and `stop` (a boundary's last vertex included).
fn fan(
    faces: &[[u32; 3]],
    edges: &HashMap<(u32, u32), usize>,
    v: u32,
    entry: u32,
    stop: Option<u32>,
    left: bool,
) -> Result<(Vec<usize>, Vec<u32>), String> {
    let (mut out, mut rim, mut entry) = (Vec::new(), Vec::new(), entry);
    for _ in 0..64 {
        let key = if left { (entry, v) } else { (v, entry) };
        let Some(&f) = edges.get(&key) else {
            return match stop {
                None => Ok((out, rim)),
                Some(s) => Err(format!("the fan of vertex {v} meets the boundary before vertex {s}")),
            };
        };
        out.push(f);
        let exit = around(faces[f], v, left);
        if Some(exit) == stop {
            return Ok((out, rim));
        }
        rim.push(exit);
        entry = exit;
    }
    Err(format!("the fan of vertex {v} does not close"))
}

/// The cheapest path from `from` to any of `to` over `allowed` vertices.
fn seam_path(
    positions: &[Vec3],
    normals: &[Vec3],
    adjacent: &[Vec<u32>],
    allowed: &[bool],
    inward: Vec3,
    from: u32,
    to: &HashSet<u32>,
) -> Option<Vec<u32>> {
    let n = positions.len();
    let (mut dist, mut prev) = (vec![f32::INFINITY; n], vec![u32::MAX; n]);
    let mut heap = BinaryHeap::new();
    dist[from as usize] = 0.0;
    heap.push(Reverse((0u32, from)));
    while let Some(Reverse((d, i))) = heap.pop() {
        let d = f32::from_bits(d);
        if d > dist[i as usize] {
            continue;
        }
        if to.contains(&i) {
            let mut path = vec![i];
            while *path.last().unwrap() != from {
                path.push(prev[*path.last().unwrap() as usize]);
            }
            path.reverse();
            return Some(path);
        }
        for &j in &adjacent[i as usize] {
            if !allowed[j as usize] {
                continue;
            }
            let turn = 1.0 - normals[j as usize].dot(inward).clamp(-1.0, 1.0);
            let nd = d + positions[i as usize].distance(positions[j as usize]) * (1.0 + TURN_COST * turn);
            if nd < dist[j as usize] {
                dist[j as usize] = nd;
                prev[j as usize] = i;
                // Non-negative f32s order as their bits do.
                heap.push(Reverse((nd.to_bits(), j)));
            }
        }
    }
    None
}

/// Faces that zip chains `a` and `b` (a[0] == b[0]) together, each step
/// taking the shorter diagonal.
fn zip(positions: &[Vec3], a: &[u32], b: &[u32]) -> Vec<[u32; 3]> {
    let p = |v: u32| positions[v as usize];
    let mut out = Vec::new();
    if a.len() < 2 || b.len() < 2 {
        return out;
    }
    out.push([a[0], a[1], b[1]]);
    let (mut i, mut j) = (1, 1);
    while i + 1 < a.len() || j + 1 < b.len() {
        let step_a =
            j + 1 == b.len() || (i + 1 < a.len() && p(a[i + 1]).distance(p(b[j])) < p(a[i]).distance(p(b[j + 1])));
        if step_a {
            out.push([a[i], a[i + 1], b[j]]);
            i += 1;
        } else {
            out.push([a[i], b[j + 1], b[j]]);
            j += 1;
        }
    }
    out
}

impl SkirtLegs {
    /// The skirt topology of a body mesh of `faces` over `keep`'s vertices
    /// (the graph's), whose rest vertices are `positions` (the mean shape)
    /// with `parts` labels; `root` is the pelvis joint (the midline is its
    /// x: SMPL's left is +x), `up` and `front` the body's directions.
    pub fn new(
        positions: &[Vec3],
        faces: &[[u32; 3]],
        parts: &[u8],
        keep: &[bool],
        root: Vec3,
        [up, front]: [Vec3; 2],
    ) -> Result<SkirtLegs, String> {
        let n = positions.len();
        let kept: Vec<[u32; 3]> = faces.iter().filter(|f| f.iter().all(|&v| keep[v as usize])).copied().collect();
        let normals = c3d_core::body::vertex_normals(positions, &kept);
        let adjacent = neighbours_of(n, &kept);
        let boundary: HashSet<u32> = crate::register::boundary_edges(&kept).keys().flat_map(|&(a, b)| [a, b]).collect();
        // The crotch: the lowest pelvis vertex within 1 cm of the midline.
        let crotch = (0..n as u32)
            .filter(|&v| keep[v as usize] && parts[v as usize] == PELVIS)
            .filter(|&v| (positions[v as usize].x - root.x).abs() < 0.01)
            .min_by(|&a, &b| positions[a as usize].dot(up).total_cmp(&positions[b as usize].dot(up)).then(a.cmp(&b)))
            .ok_or("no pelvis vertex on the body's midline")?;
        let mut halves = Vec::new();
        for (leg, inward) in [(LEFT_LEG, -Vec3::X), (RIGHT_LEG, Vec3::X)] {
            let on_leg = |v: usize| keep[v] && leg.contains(&parts[v]);
            let allowed: Vec<bool> = (0..n)
                // The pelvis on the leg's own side only (off the midline),
                // so that the two seams part at the crotch.
                .map(|v| {
                    on_leg(v)
                        || v == crotch as usize
                        || (keep[v] && parts[v] == PELVIS && (positions[v].x - root.x) * inward.x < -0.003)
                })
                .collect();
            let ankle: HashSet<u32> =
                boundary.iter().copied().filter(|&v| on_leg(v as usize) && parts[v as usize] == leg[2]).collect();
            let path = seam_path(positions, &normals, &adjacent, &allowed, inward, crotch, &ankle)
                .ok_or("no path down a leg's inner side from the crotch to the ankle")?;
            halves.push(path);
        }
        // S: left ankle → crotch → right ankle.
        let mut seam: Vec<u32> = halves[0].iter().rev().copied().collect();
        seam.extend(&halves[1][1..]);
        let top = halves[0].len() - 1;
        if seam.iter().collect::<HashSet<_>>().len() != seam.len() {
            return Err("the two legs' seams cross".into());
        }
        // The fans turn over the graph's faces only, so that they stop at
        // the ankle's opening.
        let alive: Vec<bool> = faces.iter().map(|f| f.iter().all(|&v| keep[v as usize])).collect();
        let edges = directed(faces, &alive);
        // Which side of S is the front: the face left of the left leg's
        // middle seam edge, if its third corner is ahead of the edge.
        let mid = top / 2;
        let (u, w) = (seam[mid], seam[mid + 1]);
        let left_face = *edges.get(&(u, w)).ok_or("a seam edge has no face")?;
        let third = faces[left_face].iter().copied().find(|&x| x != u && x != w).unwrap();
        let ahead = (positions[third as usize] - 0.5 * (positions[u as usize] + positions[w as usize])).dot(front);
        let front_left = ahead > 0.0;
        // The front fans, and their rims F.
        let mut removed = HashSet::new();
        let mut rims = Vec::new();
        let last = seam.len() - 1;
        for i in 0..=last {
            let (fs, rim) = match i {
                0 => {
                    let (fs, mut rim) = fan(faces, &edges, seam[0], seam[1], None, !front_left)?;
                    rim.reverse();
                    (fs, rim)
                }
                i if i == last => fan(faces, &edges, seam[i], seam[i - 1], None, front_left)?,
                i => fan(faces, &edges, seam[i], seam[i - 1], Some(seam[i + 1]), front_left)?,
            };
            removed.extend(fs);
            rims.push(rim);
        }
        let apex = *rims[top].get(rims[top].len() / 2).ok_or("the crotch's front fan is a single face")?;
        let mut front: Vec<u32> = Vec::new();
        for r in &rims {
            for &v in r {
                if front.last() != Some(&v) {
                    front.push(v);
                }
            }
        }
        let on_seam: HashSet<u32> = seam.iter().copied().collect();
        if front.iter().any(|v| on_seam.contains(v)) || front.iter().collect::<HashSet<_>>().len() != front.len() {
            return Err("the cut's front rim runs into the seam or into itself".into());
        }
        let ia = front.iter().position(|&v| v == apex).unwrap();
        let front_left_half: Vec<u32> = front[..=ia].iter().rev().copied().collect();
        let front_right_half: Vec<u32> = front[ia..].to_vec();
        let mut out: Vec<[u32; 3]> =
            faces.iter().enumerate().filter(|(i, _)| !removed.contains(i)).map(|(_, f)| *f).collect();
        let kept_count = out.len();
        let mut have: HashSet<(u32, u32)> =
            out.iter().flat_map(|f| (0..3).map(move |k| (f[k], f[(k + 1) % 3]))).collect();
        let bridge = zip(positions, &halves[0], &halves[1]).into_iter().chain(zip(
            positions,
            &front_left_half,
            &front_right_half,
        ));
        for f in bridge {
            // A face the mesh has already (where the chains' ends are
            // neighbours) is not added twice.
            let undirected = |a: u32, b: u32| have.contains(&(a, b)) || have.contains(&(b, a));
            if (0..3).all(|k| undirected(f[k], f[(k + 1) % 3])) {
                continue;
            }
            // Wound against the faces it borders: a directed edge already
            // present means the face must turn the other way.
            let clash = (0..3).any(|k| have.contains(&(f[k], f[(k + 1) % 3])));
            let f = if clash { [f[0], f[2], f[1]] } else { f };
            if (0..3).any(|k| have.contains(&(f[k], f[(k + 1) % 3]))) {
                return Err(format!(
                    "a bridge face (vertices {f:?}) cannot be wound consistently with the faces it borders"
                ));
            }
            have.extend((0..3).map(|k| (f[k], f[(k + 1) % 3])));
            out.push(f);
        }
        let bridge = out.len() - kept_count;
        // Vertices to smooth: the legs' inner sides, off the boundary.
        let inward_of = |v: usize| {
            if LEFT_LEG.contains(&parts[v]) {
                Some(-Vec3::X)
            } else if RIGHT_LEG.contains(&parts[v]) {
                Some(Vec3::X)
            } else {
                None
            }
        };
        let smoothed: Vec<u32> = (0..n)
            .filter(|&v| keep[v] && !boundary.contains(&(v as u32)))
            .filter(|&v| {
                inward_of(v).is_some_and(|d| normals[v].dot(d) > SMOOTH_FACING) || on_seam.contains(&(v as u32))
            })
            .map(|v| v as u32)
            .collect();
        let graph: Vec<[u32; 3]> = out.iter().filter(|f| f.iter().all(|&v| keep[v as usize])).copied().collect();
        let mut nbr = neighbours_of(n, &graph);
        let neighbours = smoothed.iter().map(|&v| std::mem::take(&mut nbr[v as usize])).collect();
        Ok(SkirtLegs { faces: out, bridge, seam, smoothed, neighbours })
    }

    /// `body` (all the body's vertices) with the legs' inner sides
    /// relaxed over the skirt topology: what skirts register against.
    pub fn smooth(&self, body: &[Vec3]) -> Vec<Vec3> {
        let mut p = body.to_vec();
        let mut next = vec![Vec3::ZERO; self.smoothed.len()];
        for _ in 0..SMOOTH_ITERATIONS {
            for (k, (&v, nb)) in self.smoothed.iter().zip(&self.neighbours).enumerate() {
                let mean = nb.iter().map(|&j| p[j as usize]).sum::<Vec3>() / nb.len().max(1) as f32;
                next[k] = p[v as usize] + SMOOTH_STEP * (mean - p[v as usize]);
            }
            for (&v, &q) in self.smoothed.iter().zip(&next) {
                p[v as usize] = q;
            }
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zipping_takes_every_vertex_of_both_chains_once_in_order() {
        let a: Vec<Vec3> = (0..5).map(|i| Vec3::new(-1.0, -(i as f32), 0.0)).collect();
        let b: Vec<Vec3> = (0..3).map(|i| Vec3::new(1.0, -2.0 * i as f32, 0.0)).collect();
        // Vertex 0 is the shared apex.
        let mut positions = vec![Vec3::ZERO];
        positions.extend(&a[1..]);
        positions.extend(&b[1..]);
        let ca: Vec<u32> = (0..5).collect();
        let cb: Vec<u32> = [0, 5, 6].to_vec();
        let f = zip(&positions, &ca, &cb);
        // A strip between chains of 4 and 2 edges has 4 + 2 − 1 faces
        // (the apex's face takes one edge of each).
        assert_eq!(f.len(), 5);
        let used: HashSet<u32> = f.iter().flatten().copied().collect();
        assert_eq!(used.len(), 7);
    }
}
