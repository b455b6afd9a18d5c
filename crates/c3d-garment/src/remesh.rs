//! Removing slivers: edges much shorter than the mesh's mean, left where
//! plane cuts and necklines cross triangles near a vertex. A short edge is a
//! stiff spring (k ∝ 1/L²) that slows the cloth solve, and its strain is
//! noise: f16's rounding in a PC16 alone moves a 0.2 mm edge by 250 %.
//!
//! Each short edge is collapsed onto one of its ends, which keeps its
//! position (a vertex is never moved, so nothing is pushed into the body): a
//! boundary vertex is kept over an interior one, and an edge between two
//! boundary vertices collapses only along the boundary. A collapse is
//! skipped where it would make the surface non-manifold (the link
//! condition) or fold a triangle over. Written here because the mesh
//! carries garment data (regions, loops, source body vertices) that a
//! general remeshing crate would not keep.

use c3d_core::glam::Vec3;

use crate::template::Template;

/// `t` with its edges shorter than `ratio` × the mean edge collapsed, as
/// far as the rules above allow, with 10 % to spare: the mean grows as the
/// slivers go.
pub fn collapse_short_edges(t: &Template, ratio: f32) -> Template {
    collapse_shorter_than(t, 1.1 * ratio * mean_edge(&t.mesh.positions, &t.mesh.faces))
}

/// The same with an absolute length, m (pieces sewn into one garment share
/// one measure).
pub fn collapse_shorter_than(t: &Template, shortest: f32) -> Template {
    let mut t = t.clone();
    for _ in 0..16 {
        if !collapse_pass(&mut t, shortest) {
            break;
        }
    }
    t
}

/// The mean length of a mesh's edges (each counted once).
pub fn mean_edge(p: &[Vec3], faces: &[[u32; 3]]) -> f32 {
    let edges = edges_of(faces);
    edges.keys().map(|&(a, b)| p[a as usize].distance(p[b as usize])).sum::<f32>() / edges.len().max(1) as f32
}

/// Each edge (lower index first) and how many faces hold it, in index
/// order: sums over it then come out the same in every process (a
/// HashMap's order is random per process, and a mean summed in that order
/// moved the threshold and the dataset's bytes between runs).
fn edges_of(faces: &[[u32; 3]]) -> std::collections::BTreeMap<(u32, u32), u32> {
    let mut count = std::collections::BTreeMap::new();
    for f in faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    count
}

/// One pass: collapses disjoint edges shorter than `shortest`; false when
/// none was.
fn collapse_pass(t: &mut Template, shortest: f32) -> bool {
    let p = &t.mesh.positions;
    let n = p.len();
    let edges = edges_of(&t.mesh.faces);
    if edges.is_empty() {
        return false;
    }
    let mut boundary = vec![false; n];
    for (&(a, b), &c) in &edges {
        if c == 1 {
            boundary[a as usize] = true;
            boundary[b as usize] = true;
        }
    }
    let mut vertex_faces: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (i, f) in t.mesh.faces.iter().enumerate() {
        for &v in f {
            vertex_faces[v as usize].push(i as u32);
        }
    }
    let mut short: Vec<(f32, u32, u32)> = edges
        .iter()
        .map(|(&(a, b), _)| (p[a as usize].distance(p[b as usize]), a, b))
        .filter(|e| e.0 < shortest)
        .collect();
    // Shortest first; ties by index, so the result is deterministic.
    short.sort_by(|x, y| x.0.total_cmp(&y.0).then((x.1, x.2).cmp(&(y.1, y.2))));
    let mut faces = t.mesh.faces.clone();
    let mut dead = vec![false; faces.len()];
    let mut locked = vec![false; n];
    let mut into: Vec<u32> = (0..n as u32).collect();
    let mut changed = false;
    for &(_, a, b) in &short {
        if locked[a as usize] || locked[b as usize] {
            continue;
        }
        let (ba, bb) = (boundary[a as usize], boundary[b as usize]);
        if ba && bb && edges[&(a.min(b), a.max(b))] != 1 {
            continue; // an interior edge across the boundary would pinch it
        }
        // Keep the boundary end (or the lower index), remove the other.
        let (keep, gone) = if bb && !ba { (b, a) } else { (a, b) };
        let ring = |v: u32| -> Vec<u32> {
            let mut r: Vec<u32> =
                vertex_faces[v as usize].iter().flat_map(|&f| faces[f as usize]).filter(|&u| u != v).collect();
            r.sort_unstable();
            r.dedup();
            r
        };
        let shared: Vec<u32> =
            vertex_faces[gone as usize].iter().filter(|&&f| faces[f as usize].contains(&keep)).copied().collect();
        // Link condition: the common neighbours are exactly the edge's
        // opposite vertices.
        let (rk, rg) = (ring(keep), ring(gone));
        let common = rk.iter().filter(|u| rg.binary_search(u).is_ok()).count();
        if common != shared.len() || shared.is_empty() {
            continue;
        }
        // No triangle of the removed end may fold over or vanish.
        let folds = vertex_faces[gone as usize].iter().filter(|f| !shared.contains(f)).any(|&f| {
            let old = faces[f as usize];
            let new = old.map(|v| if v == gone { keep } else { v });
            let normal = |g: [u32; 3]| {
                let [x, y, z] = g.map(|v| p[v as usize]);
                (y - x).cross(z - x)
            };
            let (n0, n1): (Vec3, Vec3) = (normal(old), normal(new));
            n1.length() <= 1e-4 * n0.length() || n0.normalize().dot(n1.normalize()) < 0.2
        });
        if folds {
            continue;
        }
        for &f in &vertex_faces[gone as usize] {
            if shared.contains(&f) {
                dead[f as usize] = true;
            } else {
                for v in &mut faces[f as usize] {
                    if *v == gone {
                        *v = keep;
                    }
                }
            }
        }
        into[gone as usize] = keep;
        for v in rk.iter().chain(&rg).chain([&keep, &gone]) {
            locked[*v as usize] = true;
        }
        changed = true;
    }
    if !changed {
        return false;
    }
    // Compact: drop dead faces and removed vertices, remap everything.
    let mut new_index = vec![u32::MAX; n];
    let mut order = Vec::new();
    for v in 0..n {
        if into[v] == v as u32 {
            new_index[v] = order.len() as u32;
            order.push(v);
        }
    }
    let map = |v: u32| new_index[into[v as usize] as usize];
    t.mesh.faces = faces.iter().zip(&dead).filter(|(_, &d)| !d).map(|(f, _)| f.map(map)).collect();
    t.mesh.positions = order.iter().map(|&v| t.mesh.positions[v]).collect();
    if t.mesh.uvs.len() == n {
        t.mesh.uvs = order.iter().map(|&v| t.mesh.uvs[v]).collect();
        t.mesh.uv_faces = t.mesh.faces.clone();
    }
    t.region = order.iter().map(|&v| t.region[v]).collect();
    t.x = order.iter().map(|&v| t.x[v]).collect();
    t.body_vertex = order.iter().map(|&v| t.body_vertex[v]).collect();
    for (_, l) in &mut t.loops {
        let mut out: Vec<u32> = Vec::with_capacity(l.len());
        for &v in l.iter() {
            let m = map(v);
            if out.last() != Some(&m) {
                out.push(m);
            }
        }
        if out.len() > 1 && out.first() == out.last() {
            out.pop();
        }
        *l = out;
    }
    true
}
