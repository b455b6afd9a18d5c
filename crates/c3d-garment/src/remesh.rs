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
/// one measure); then [`mend_flat_triangles`].
pub fn collapse_shorter_than(t: &Template, shortest: f32) -> Template {
    let mut t = t.clone();
    for _ in 0..16 {
        if !collapse_pass(&mut t, shortest) {
            break;
        }
    }
    mend_flat_triangles(&mut t);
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
    edge_faces(faces).into_iter().map(|(e, f)| (e, f.len() as u32)).collect()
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
    compact(t, &faces, &dead, &into);
    true
}

/// Drops the `dead` faces and the vertices merged `into` others, and remaps
/// faces, per-vertex data and loops.
fn compact(t: &mut Template, faces: &[[u32; 3]], dead: &[bool], into: &[u32]) {
    let n = t.mesh.positions.len();
    let mut new_index = vec![u32::MAX; n];
    let mut order = Vec::new();
    for v in 0..n {
        if into[v] == v as u32 {
            new_index[v] = order.len() as u32;
            order.push(v);
        }
    }
    let map = |v: u32| new_index[into[v as usize] as usize];
    t.mesh.faces = faces.iter().zip(dead).filter(|(_, &d)| !d).map(|(f, _)| f.map(map)).collect();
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
}

/// A triangle's height over its longest edge, relative to that edge: 0.87
/// for an equilateral one, 0.5 for a right isosceles one.
fn aspect(p: [Vec3; 3]) -> f32 {
    let longest = (0..3).map(|k| p[k].distance_squared(p[(k + 1) % 3])).fold(0.0, f32::max);
    (p[1] - p[0]).cross(p[2] - p[0]).length() / longest.max(1e-30)
}

/// No garment keeps a triangle flatter than this ([`aspect`]). A skirt's
/// hem held one 0.2 mm high on a 17 mm edge (three hem vertices in one
/// triangle, left by collapses), the solver crushed it to 3 µm, and its
/// bending gradient, 1/height, blew the run up; the t-shirt's shoulder
/// line, where the body's front and back meet, holds some from the body.
pub const FLAT_ASPECT: f32 = 0.1;

/// Mends the triangles flatter than [`FLAT_ASPECT`], without moving a
/// vertex: a flat triangle's longest edge, where interior, is flipped when
/// that makes both of its triangles less flat and folds neither; a flat
/// triangle at the boundary with two boundary edges (an ear over nearly
/// straight boundary) is clipped, its middle vertex merged into a
/// neighbour, where that vertex has no other triangle. Up to 8 passes.
pub fn mend_flat_triangles(t: &mut Template) {
    for _ in 0..8 {
        let flipped = flip_pass(t);
        let clipped = clip_pass(t);
        if !flipped && !clipped {
            break;
        }
    }
}

/// The triangles holding each edge (lower index first), in face order.
fn edge_faces(faces: &[[u32; 3]]) -> std::collections::BTreeMap<(u32, u32), Vec<u32>> {
    let mut m: std::collections::BTreeMap<(u32, u32), Vec<u32>> = Default::default();
    for (i, f) in faces.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            m.entry((a.min(b), a.max(b))).or_default().push(i as u32);
        }
    }
    m
}

/// Face `f`'s vertices from its longest edge's first end: [a, b, c] with
/// a–b the longest edge, in `f`'s winding.
fn from_longest(p: &[Vec3], f: [u32; 3]) -> [u32; 3] {
    let k = (0..3)
        .max_by(|&i, &j| {
            let l = |k: usize| p[f[k] as usize].distance_squared(p[f[(k + 1) % 3] as usize]);
            l(i).total_cmp(&l(j)).then(j.cmp(&i))
        })
        .unwrap_or(0);
    [f[k], f[(k + 1) % 3], f[(k + 2) % 3]]
}

fn flip_pass(t: &mut Template) -> bool {
    let p = &t.mesh.positions;
    let faces = &mut t.mesh.faces;
    let edges = edge_faces(faces);
    let at = |f: [u32; 3]| f.map(|v| p[v as usize]);
    let normal = |f: [u32; 3]| {
        let [x, y, z] = at(f);
        (y - x).cross(z - x)
    };
    let mut touched = vec![false; faces.len()];
    let mut created = std::collections::BTreeSet::new();
    let mut changed = false;
    for i in 0..faces.len() {
        if touched[i] || aspect(at(faces[i])) >= FLAT_ASPECT {
            continue;
        }
        let [a, b, c] = from_longest(p, faces[i]);
        let Some(pair) = edges.get(&(a.min(b), a.max(b))).filter(|l| l.len() == 2) else { continue };
        let j = pair[0] + pair[1] - i as u32;
        if touched[j as usize] {
            continue;
        }
        let g = faces[j as usize];
        let Some(&d) = g.iter().find(|&&v| v != a && v != b) else { continue };
        let cd = (c.min(d), c.max(d));
        if edges.contains_key(&cd) || created.contains(&cd) {
            continue;
        }
        // [a, b, c] and [b, a, d] become [a, d, c] and [d, b, c].
        let (f1, f2) = ([a, d, c], [d, b, c]);
        let before = aspect(at(faces[i])).min(aspect(at(g)));
        let after = aspect(at(f1)).min(aspect(at(f2)));
        let n = (normal(faces[i]).normalize_or_zero() + normal(g).normalize_or_zero()).normalize_or_zero();
        let folds = [f1, f2].iter().any(|&f| normal(f).normalize_or_zero().dot(n) < 0.2);
        if after <= before || folds {
            continue;
        }
        faces[i] = f1;
        faces[j as usize] = f2;
        touched[i] = true;
        touched[j as usize] = true;
        created.insert(cd);
        changed = true;
    }
    if changed && t.mesh.uvs.len() == t.mesh.positions.len() {
        t.mesh.uv_faces = t.mesh.faces.clone();
    }
    changed
}

fn clip_pass(t: &mut Template) -> bool {
    let p = &t.mesh.positions;
    let n = p.len();
    let faces = t.mesh.faces.clone();
    let edges = edges_of(&faces);
    let mut face_count = vec![0u32; n];
    for f in &faces {
        for &v in f {
            face_count[v as usize] += 1;
        }
    }
    let boundary = |a: u32, b: u32| edges.get(&(a.min(b), a.max(b))) == Some(&1);
    let mut dead = vec![false; faces.len()];
    let mut into: Vec<u32> = (0..n as u32).collect();
    let mut locked = vec![false; n];
    let mut changed = false;
    for (i, f) in faces.iter().enumerate() {
        if aspect(f.map(|v| p[v as usize])) >= FLAT_ASPECT {
            continue;
        }
        // The longest edge is the interior one, its opposite vertex the ear's tip.
        let [a, b, c] = from_longest(p, *f);
        if boundary(a, b) || !boundary(b, c) || !boundary(c, a) || face_count[c as usize] != 1 {
            continue;
        }
        if [a, b, c].iter().any(|&v| locked[v as usize]) {
            continue;
        }
        let keep = if p[c as usize].distance_squared(p[a as usize]) <= p[c as usize].distance_squared(p[b as usize]) {
            a
        } else {
            b
        };
        dead[i] = true;
        into[c as usize] = keep;
        for v in [a, b, c] {
            locked[v as usize] = true;
        }
        changed = true;
    }
    if changed {
        compact(t, &faces, &dead, &into);
    }
    changed
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::template::{Kind, LoopName, Region};
    use c3d_core::TriMesh;

    fn template(positions: Vec<Vec3>, faces: Vec<[u32; 3]>, hem: Vec<u32>) -> Template {
        let n = positions.len();
        Template {
            kind: Kind::Skirt,
            mesh: TriMesh { positions, faces, ..Default::default() },
            region: vec![Region::Skirt; n],
            x: vec![0.0; n],
            loops: vec![(LoopName::Hem, hem)],
            body_vertex: (0..n as u32).collect(),
            joints: [Vec3::ZERO; 24],
        }
    }

    fn flattest(t: &Template) -> f32 {
        t.mesh.faces.iter().map(|f| aspect(f.map(|v| t.mesh.positions[v as usize]))).fold(1.0, f32::min)
    }

    /// A hem vertex 0.2 mm off the line of its neighbours, in one triangle
    /// with them (aspect 0.01): the triangle's long edge is flipped, no
    /// vertex moves or goes, and the hem loop stays.
    #[test]
    fn a_flat_ear_is_flipped_away() {
        let v = |x: f32, y: f32| Vec3::new(x, y, 0.0);
        let p = vec![v(0.0, 0.0), v(0.01, -0.0002), v(0.02, 0.0), v(0.0, 0.01), v(0.01, 0.01), v(0.02, 0.01)];
        let faces = vec![[0, 1, 2], [0, 2, 4], [0, 4, 3], [2, 5, 4]];
        let mut t = template(p.clone(), faces, vec![0, 1, 2]);
        assert!(flattest(&t) < 0.02);
        mend_flat_triangles(&mut t);
        assert!(flattest(&t) > 0.4, "{}", flattest(&t));
        assert_eq!(t.mesh.positions, p);
        assert_eq!(t.mesh.faces.len(), 4);
        assert!(crate::cut::is_oriented_manifold(&t.mesh.faces));
        assert_eq!(t.loops[0].1, vec![0, 1, 2]);
    }

    /// Where the flip would fold (its neighbour reaches back past the
    /// ear's end), the ear is clipped: its tip joins the nearer end, and
    /// leaves the hem loop.
    #[test]
    fn an_ear_that_cannot_flip_is_clipped() {
        let v = |x: f32, y: f32| Vec3::new(x, y, 0.0);
        let p = vec![v(0.0, 0.0), v(0.0099, -0.0002), v(0.02, 0.0), v(-0.03, 0.0005)];
        let mut t = template(p, vec![[0, 1, 2], [0, 2, 3]], vec![0, 1, 2, 3]);
        mend_flat_triangles(&mut t);
        assert_eq!(t.mesh.positions.len(), 3);
        assert_eq!(t.mesh.faces, vec![[0, 1, 2]]);
        assert_eq!(t.loops[0].1, vec![0, 1, 2]);
        assert_eq!(t.body_vertex, vec![0, 2, 3]);
    }
}
