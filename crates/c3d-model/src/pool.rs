//! The GCVAE's pooling hierarchy (paper §4.3, "Pooling"): coarser and
//! coarser versions of the body graph in which no vertex ever merges
//! across the body's segments, ending with one node per segment. Pooling
//! takes the maximum over a coarse node's members; unpooling copies a
//! coarse node's features back to each member.
//!
//! **Segments.** The paper drew 21 segments on SMPL, smaller where offsets
//! vary most. Here they come from the body's parts (the skinning's dominant
//! joint): the 19 parts the graph keeps, with the pelvis and the lower
//! spine each split into left and right halves, since skirts, dresses and
//! waistbands vary most there: 21 segments.
//!
//! **Coarsening.** The paper used edge-collapse simplification (Garland and
//! Heckbert) with cross-segment edges locked. This builds the same kind of
//! hierarchy by clustering, which gives each coarse node its member list
//! directly: in each segment, seeds by farthest-point sampling (a quarter of
//! the segment's vertices per level), every vertex joined to its nearest
//! seed along the graph's edges inside the segment. Written here because no
//! maintained crate simplifies a mesh and reports which vertices merged.

use std::cmp::Reverse;
use std::collections::{BTreeSet, BinaryHeap};

use c3d_core::glam::Vec3;
use c3d_core::BodyModel;

use crate::register::BodyGraph;

/// How many segments [`segments`] makes.
pub const SEGMENTS: usize = 21;

/// Each graph vertex's segment, 0..[`SEGMENTS`], on the rest body of
/// `rest` vertices: its part, renumbered, with the pelvis (part 0) and the
/// lower spine (part 3) split at the body's midplane x = root's x.
pub fn segments(model: &BodyModel, graph: &BodyGraph, rest: &[Vec3], root: Vec3) -> Vec<u8> {
    let kept: Vec<u8> = (0..24u8).filter(|p| !crate::register::DROPPED_PARTS.contains(p)).collect();
    graph
        .vertices
        .iter()
        .map(|&v| {
            let part = model.parts[v as usize];
            let base = kept.iter().position(|&p| p == part).unwrap_or(0) as u8;
            let right = rest[v as usize].x < root.x;
            match part {
                0 if right => kept.len() as u8,
                3 if right => kept.len() as u8 + 1,
                _ => base,
            }
        })
        .collect()
}

/// One level of the hierarchy: its nodes' positions and segments, and its
/// edges (each pair once, smaller index first).
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    pub positions: Vec<Vec3>,
    pub segment: Vec<u8>,
    pub edges: Vec<[u32; 2]>,
}

/// Levels from the graph down to one node per segment; `parent[l][i]` is
/// the node of level l + 1 that node i of level l pools into.
#[derive(Clone, Debug, PartialEq)]
pub struct Hierarchy {
    pub levels: Vec<Level>,
    pub parent: Vec<Vec<u32>>,
}

impl Hierarchy {
    /// The members of each node of level l + 1 (nodes of level l), padded
    /// to the longest by repeating the first member (max-pooling is
    /// unchanged by a repeat): the table the ONNX export's Gather and
    /// ReduceMax take. Returns (rows, width, flat table).
    pub fn pool_table(&self, l: usize) -> (usize, usize, Vec<u32>) {
        let rows = self.levels[l + 1].positions.len();
        let mut members = vec![Vec::new(); rows];
        for (i, &p) in self.parent[l].iter().enumerate() {
            members[p as usize].push(i as u32);
        }
        let width = members.iter().map(Vec::len).max().unwrap_or(0);
        let table = members.iter().flat_map(|m| (0..width).map(move |k| *m.get(k).unwrap_or(&m[0]))).collect();
        (rows, width, table)
    }
}

impl Hierarchy {
    /// `fine` (edges of level 0, e.g. another topology's on the same
    /// vertices) carried up the levels through the same pooling: at each
    /// level the distinct pairs of the members' coarse nodes.
    pub fn carry_edges(&self, fine: &[[u32; 2]]) -> Vec<Vec<[u32; 2]>> {
        let mut out = vec![fine.to_vec()];
        for parent in &self.parent {
            let set: BTreeSet<[u32; 2]> = out
                .last()
                .unwrap()
                .iter()
                .map(|&[a, b]| (parent[a as usize], parent[b as usize]))
                .filter(|(a, b)| a != b)
                .map(|(a, b)| [a.min(b), a.max(b)])
                .collect();
            out.push(set.into_iter().collect());
        }
        out
    }
}

/// Edges of a triangle mesh, each once.
pub fn mesh_edges(faces: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let set: BTreeSet<[u32; 2]> =
        faces.iter().flat_map(|f| (0..3).map(move |k| [f[k].min(f[(k + 1) % 3]), f[k].max(f[(k + 1) % 3])])).collect();
    set.into_iter().collect()
}

/// The next level: in each segment, `keep(count)` seeds by farthest-point
/// sampling (starting from the vertex farthest from the segment's
/// centroid), then every vertex to its nearest seed along edges inside the
/// segment (Dijkstra from all seeds; a vertex the segment's edges do not
/// reach goes to its nearest seed in space).
fn coarsen(level: &Level, keep: impl Fn(usize) -> usize) -> (Level, Vec<u32>) {
    let n = level.positions.len();
    let mut adjacent = vec![Vec::new(); n];
    for &[a, b] in &level.edges {
        if level.segment[a as usize] == level.segment[b as usize] {
            let d = level.positions[a as usize].distance(level.positions[b as usize]);
            adjacent[a as usize].push((b, d));
            adjacent[b as usize].push((a, d));
        }
    }
    let mut parent = vec![u32::MAX; n];
    let (mut positions, mut segment) = (Vec::new(), Vec::new());
    for s in 0..=level.segment.iter().copied().max().unwrap_or(0) {
        let members: Vec<usize> = (0..n).filter(|&i| level.segment[i] == s).collect();
        if members.is_empty() {
            continue;
        }
        let centroid = members.iter().map(|&i| level.positions[i]).sum::<Vec3>() / members.len() as f32;
        let far = |from: &dyn Fn(usize) -> f32| {
            *members.iter().max_by(|&&a, &&b| from(a).total_cmp(&from(b)).then(b.cmp(&a))).unwrap()
        };
        let mut seeds = vec![far(&|i| level.positions[i].distance(centroid))];
        let mut nearest: Vec<f32> =
            members.iter().map(|&i| level.positions[i].distance(level.positions[seeds[0]])).collect();
        while seeds.len() < keep(members.len()).clamp(1, members.len()) {
            let k = (0..members.len()).max_by(|&a, &b| nearest[a].total_cmp(&nearest[b]).then(b.cmp(&a))).unwrap();
            let seed = members[k];
            seeds.push(seed);
            for (m, &i) in members.iter().enumerate() {
                nearest[m] = nearest[m].min(level.positions[i].distance(level.positions[seed]));
            }
        }
        let first = positions.len() as u32;
        // Dijkstra from every seed at once; ties go to the lower seed.
        let mut dist = vec![f32::INFINITY; n];
        let mut heap = BinaryHeap::new();
        for (k, &seed) in seeds.iter().enumerate() {
            dist[seed] = 0.0;
            parent[seed] = first + k as u32;
            heap.push(Reverse((0u32, k as u32, seed as u32)));
        }
        while let Some(Reverse((d, k, i))) = heap.pop() {
            let d = f32::from_bits(d);
            if d > dist[i as usize] {
                continue;
            }
            for &(j, w) in &adjacent[i as usize] {
                let nd = d + w;
                if nd < dist[j as usize] {
                    dist[j as usize] = nd;
                    parent[j as usize] = first + k;
                    // Non-negative f32s order as their bits do.
                    heap.push(Reverse((nd.to_bits(), k, j)));
                }
            }
        }
        for &i in &members {
            if parent[i] == u32::MAX {
                let p = level.positions[i];
                let k = (0..seeds.len())
                    .min_by(|&a, &b| {
                        p.distance(level.positions[seeds[a]]).total_cmp(&p.distance(level.positions[seeds[b]]))
                    })
                    .unwrap();
                parent[i] = first + k as u32;
            }
        }
        for k in 0..seeds.len() {
            let of: Vec<usize> = members.iter().copied().filter(|&i| parent[i] == first + k as u32).collect();
            positions.push(of.iter().map(|&i| level.positions[i]).sum::<Vec3>() / of.len().max(1) as f32);
            segment.push(s);
        }
    }
    let edges: BTreeSet<[u32; 2]> = level
        .edges
        .iter()
        .map(|&[a, b]| (parent[a as usize], parent[b as usize]))
        .filter(|(a, b)| a != b)
        .map(|(a, b)| [a.min(b), a.max(b)])
        .collect();
    (Level { positions, segment, edges: edges.into_iter().collect() }, parent)
}

/// The hierarchy of `levels` levels (the graph itself included): each
/// level keeps about a quarter of each segment's nodes, and the last one
/// node per segment (paper: 14,475 → 3,618 → 904 → 226 → 56 → 21).
pub fn hierarchy(positions: &[Vec3], faces: &[[u32; 3]], segment: &[u8], levels: usize) -> Hierarchy {
    let mut h = Hierarchy {
        levels: vec![Level { positions: positions.to_vec(), segment: segment.to_vec(), edges: mesh_edges(faces) }],
        parent: Vec::new(),
    };
    for l in 1..levels.max(1) {
        let last = l + 1 == levels;
        let (next, parent) = coarsen(&h.levels[l - 1], |n| if last { 1 } else { n.div_ceil(4) });
        h.levels.push(next);
        h.parent.push(parent);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 12 × 12 grid cut into two segments (left and right halves).
    fn grid() -> (Vec<Vec3>, Vec<[u32; 3]>, Vec<u8>) {
        let (mut v, mut f, mut s) = (Vec::new(), Vec::new(), Vec::new());
        for y in 0..12 {
            for x in 0..12 {
                v.push(Vec3::new(x as f32, y as f32, 0.0));
                s.push((x >= 6) as u8);
            }
        }
        for y in 0..11u32 {
            for x in 0..11u32 {
                let a = y * 12 + x;
                f.push([a, a + 1, a + 13]);
                f.push([a, a + 13, a + 12]);
            }
        }
        (v, f, s)
    }

    #[test]
    fn levels_shrink_by_four_within_segments_down_to_one_node_each() {
        let (v, f, s) = grid();
        let h = hierarchy(&v, &f, &s, 4);
        let sizes: Vec<usize> = h.levels.iter().map(|l| l.positions.len()).collect();
        assert_eq!(sizes, [144, 36, 10, 2]);
        for (l, parent) in h.parent.iter().enumerate() {
            for (i, &p) in parent.iter().enumerate() {
                assert_eq!(h.levels[l].segment[i], h.levels[l + 1].segment[p as usize], "level {l} node {i}");
            }
            // Each coarse node's row of the pool table holds its members
            // only, every member is in its parent's row, and the coarse
            // graph stays connected across the segments' border.
            let (rows, width, table) = h.pool_table(l);
            assert_eq!((rows, table.len()), (h.levels[l + 1].positions.len(), rows * width));
            for (r, row) in table.chunks(width).enumerate() {
                assert!(row.iter().all(|&m| parent[m as usize] as usize == r), "level {l} row {r}");
            }
            for (i, &p) in parent.iter().enumerate() {
                assert!(table[p as usize * width..][..width].contains(&(i as u32)));
            }
        }
        assert_eq!(h.levels[3].edges, [[0, 1]]);
        // The graph's own edges carried up are each level's edges.
        let carried = h.carry_edges(&h.levels[0].edges);
        assert!(carried.iter().zip(&h.levels).all(|(c, l)| *c == l.edges));
        assert_eq!(h, hierarchy(&v, &f, &s, 4), "deterministic");
    }
}
