//! Cutting a triangle mesh along a plane, and finding its boundary loops.
//!
//! Templates are cut out of the body's surface and garments are cut to
//! length with the same operation: triangles crossing the plane are split
//! where their edges cross it, so every cut leaves a clean boundary whose
//! vertices lie exactly on the plane.

use std::collections::HashMap;

use c3d_core::glam::{Vec2, Vec3};
use c3d_core::TriMesh;

/// A mesh with, per vertex, the index of the source vertex it came from
/// (for split vertices, the nearer end of the split edge): garments use it
/// to carry body-part labels and axis coordinates through cuts.
#[derive(Clone, Debug, Default)]
pub struct Piece {
    pub mesh: TriMesh,
    pub source: Vec<u32>,
}

impl Piece {
    pub fn new(mesh: TriMesh) -> Piece {
        let source = (0..mesh.positions.len() as u32).collect();
        Piece { mesh: TriMesh { uvs: Vec::new(), uv_faces: Vec::new(), ..mesh }, source }
    }
}

/// Vertices closer than this to the cut count as on it (kept, and used as
/// the boundary), so a cut never leaves sliver edges: the solver measures
/// strain relative to rest length, and a 0.1 mm edge makes any motion look
/// like a tear.
const SNAP: f32 = 0.002;

/// Keeps the part of `piece` where `field(p) <= 0` (an affine field such as
/// a signed plane distance), splitting the triangles that cross the zero
/// level; then keeps only the largest connected part.
pub fn cut(piece: &Piece, field: impl Fn(Vec3) -> f32) -> Piece {
    cut_within(piece, SNAP, field)
}

/// [`cut`] with the vertices closer than `snap` (m, at least `SNAP`) to the
/// cut counted as on it.
pub fn cut_within(piece: &Piece, snap: f32, field: impl Fn(Vec3) -> f32) -> Piece {
    let snap = snap.max(SNAP);
    let p = &piece.mesh.positions;
    let d: Vec<f32> = p.iter().map(|&x| field(x)).map(|v| if v.abs() < snap { 0.0 } else { v }).collect();
    let mut out = Piece::default();
    let mut map: HashMap<u32, u32> = HashMap::new();
    let mut edge: HashMap<(u32, u32), u32> = HashMap::new();
    let mut keep = |v: u32, out: &mut Piece| -> u32 {
        *map.entry(v).or_insert_with(|| {
            out.mesh.positions.push(p[v as usize]);
            out.source.push(piece.source[v as usize]);
            out.mesh.positions.len() as u32 - 1
        })
    };
    let mut split = |a: u32, b: u32, out: &mut Piece| -> u32 {
        let key = (a.min(b), a.max(b));
        *edge.entry(key).or_insert_with(|| {
            let (da, db) = (d[a as usize], d[b as usize]);
            let t = da / (da - db);
            out.mesh.positions.push(p[a as usize].lerp(p[b as usize], t));
            out.source.push(piece.source[if t < 0.5 { a } else { b } as usize]);
            out.mesh.positions.len() as u32 - 1
        })
    };
    // An edge from a vertex on the cut (d = 0) needs no new vertex: the
    // vertex itself is where the edge crosses.
    let on = |v: u32| d[v as usize] == 0.0;
    for f in &piece.mesh.faces {
        let inside: Vec<bool> = f.iter().map(|&v| d[v as usize] <= 0.0).collect();
        match inside.iter().filter(|&&k| k).count() {
            3 => {
                let g = [keep(f[0], &mut out), keep(f[1], &mut out), keep(f[2], &mut out)];
                out.mesh.faces.push(g);
            }
            0 => {}
            n => {
                // Rotate so the lone vertex (kept when n = 1, dropped when
                // n = 2) comes first; the winding is kept.
                let lone = (0..3).find(|&k| inside[k] == (n == 1)).unwrap();
                let (a, b, c) = (f[lone], f[(lone + 1) % 3], f[(lone + 2) % 3]);
                if n == 1 {
                    // Only a is kept; if it lies on the cut, nothing is left.
                    if on(a) {
                        continue;
                    }
                    let (ab, ca) = (split(a, b, &mut out), split(c, a, &mut out));
                    let a = keep(a, &mut out);
                    out.mesh.faces.push([a, ab, ca]);
                } else {
                    // a is dropped; b and c are kept, and may lie on the cut.
                    let (kb, kc) = (keep(b, &mut out), keep(c, &mut out));
                    let ab = if on(b) { kb } else { split(a, b, &mut out) };
                    let ca = if on(c) { kc } else { split(c, a, &mut out) };
                    for t in [[ab, kb, kc], [ab, kc, ca]] {
                        if t[0] != t[1] && t[1] != t[2] && t[2] != t[0] {
                            out.mesh.faces.push(t);
                        }
                    }
                }
            }
        }
    }
    largest_component(&out)
}

/// The connected part (through shared vertices) with the most faces.
pub fn largest_component(piece: &Piece) -> Piece {
    let n = piece.mesh.positions.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(parent: &mut [u32], mut v: u32) -> u32 {
        while parent[v as usize] != v {
            parent[v as usize] = parent[parent[v as usize] as usize];
            v = parent[v as usize];
        }
        v
    }
    for f in &piece.mesh.faces {
        let r0 = find(&mut parent, f[0]);
        for &v in &f[1..] {
            let r = find(&mut parent, v);
            parent[r as usize] = r0;
        }
    }
    let mut count: HashMap<u32, usize> = HashMap::new();
    for f in &piece.mesh.faces {
        *count.entry(find(&mut parent, f[0])).or_default() += 1;
    }
    // Ties go to the lowest root, so the result is deterministic.
    let Some(best) = count.iter().max_by_key(|(r, c)| (**c, std::cmp::Reverse(**r))).map(|(r, _)| *r) else {
        return Piece::default();
    };
    let faces: Vec<[u32; 3]> = piece.mesh.faces.iter().copied().filter(|f| find(&mut parent, f[0]) == best).collect();
    compact(piece, &faces)
}

/// `piece`'s vertices used by `faces`, renumbered in their old order.
fn compact(piece: &Piece, faces: &[[u32; 3]]) -> Piece {
    let mut used = vec![u32::MAX; piece.mesh.positions.len()];
    for f in faces {
        for &v in f {
            used[v as usize] = 0;
        }
    }
    let mut out = Piece::default();
    for (v, slot) in used.iter_mut().enumerate() {
        if *slot == 0 {
            *slot = out.mesh.positions.len() as u32;
            out.mesh.positions.push(piece.mesh.positions[v]);
            out.source.push(piece.source[v]);
        }
    }
    out.mesh.faces = faces.iter().map(|f| f.map(|v| used[v as usize])).collect();
    out
}

/// The mesh's boundary loops (edges used by one face), each in order, as
/// vertex lists, in a deterministic order (by their smallest vertex).
pub fn boundary_loops(faces: &[[u32; 3]]) -> Vec<Vec<u32>> {
    let mut count: HashMap<(u32, u32), u32> = HashMap::new();
    for f in faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    // Directed boundary edges keep the faces' winding: next[a] = b.
    let mut next: HashMap<u32, u32> = HashMap::new();
    for f in faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            if count[&(a.min(b), a.max(b))] == 1 {
                next.insert(a, b);
            }
        }
    }
    let mut starts: Vec<u32> = next.keys().copied().collect();
    starts.sort_unstable();
    let mut seen = std::collections::HashSet::new();
    let mut loops = Vec::new();
    for s in starts {
        if seen.contains(&s) {
            continue;
        }
        let mut l = vec![s];
        seen.insert(s);
        let mut v = s;
        while let Some(&w) = next.get(&v) {
            if w == s || !seen.insert(w) {
                break;
            }
            l.push(w);
            v = w;
        }
        loops.push(l);
    }
    loops
}

/// Each vertex's neighbours along the faces' edges (an edge shared by two
/// faces lists its ends twice, which weights a Laplacian mean the same way
/// for every interior vertex).
pub fn neighbours(n: usize, faces: &[[u32; 3]]) -> Vec<Vec<u32>> {
    let mut nbrs: Vec<Vec<u32>> = vec![Vec::new(); n];
    for f in faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            nbrs[a as usize].push(b);
            nbrs[b as usize].push(a);
        }
    }
    nbrs
}

/// Is every edge shared by at most two faces, with consistent winding
/// (each directed edge used once)?
pub fn is_oriented_manifold(faces: &[[u32; 3]]) -> bool {
    let mut directed = std::collections::HashSet::new();
    let mut count: HashMap<(u32, u32), u32> = HashMap::new();
    for f in faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            if !directed.insert((a, b)) {
                return false;
            }
            let c = count.entry((a.min(b), a.max(b))).or_default();
            *c += 1;
            if *c > 2 {
                return false;
            }
        }
    }
    true
}

/// Cylindrical UVs around an axis: u = angle / 2π, v = position along the
/// axis scaled to 0..1 over the mesh.
pub fn cylinder_uvs(positions: &[Vec3], origin: Vec3, axis: Vec3) -> Vec<Vec2> {
    let axis = axis.normalize();
    let side = axis.any_orthonormal_vector();
    let up = axis.cross(side);
    let along: Vec<f32> = positions.iter().map(|p| (*p - origin).dot(axis)).collect();
    let (lo, hi) = along.iter().fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    positions
        .iter()
        .zip(&along)
        .map(|(p, &t)| {
            let r = *p - origin;
            let u = (r.dot(up).atan2(r.dot(side)) / std::f32::consts::TAU).rem_euclid(1.0);
            Vec2::new(u, (t - lo) / (hi - lo).max(1e-6))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tube(rings: usize, cols: usize) -> TriMesh {
        let mut m = TriMesh::default();
        for r in 0..rings {
            for c in 0..cols {
                let a = c as f32 / cols as f32 * std::f32::consts::TAU;
                m.positions.push(Vec3::new(a.cos(), a.sin(), r as f32 * 0.1));
            }
        }
        for r in 0..rings as u32 - 1 {
            for c in 0..cols as u32 {
                let (a, b) = (r * cols as u32 + c, r * cols as u32 + (c + 1) % cols as u32);
                m.faces.extend([[a, b, b + cols as u32], [a, b + cols as u32, a + cols as u32]]);
            }
        }
        m
    }

    #[test]
    fn a_cut_removes_what_is_beyond_and_leaves_one_clean_loop() {
        let t = Piece::new(tube(11, 16));
        assert_eq!(boundary_loops(&t.mesh.faces).len(), 2);
        let c = cut(&t, |p| p.z - 0.45);
        assert!(c.mesh.positions.iter().all(|p| p.z <= 0.45 + 1e-6), "nothing beyond the cut");
        assert_eq!(c.mesh.positions.iter().filter(|p| p.z < 0.45 - 1e-3).count(), 16 * 5, "all before it kept");
        let loops = boundary_loops(&c.mesh.faces);
        assert_eq!(loops.len(), 2, "the old bottom loop and the new one");
        let top = loops.iter().find(|l| c.mesh.positions[l[0] as usize].z > 0.4).unwrap();
        assert!(top.iter().all(|&v| (c.mesh.positions[v as usize].z - 0.45).abs() < 1e-5), "on the plane");
        assert!(is_oriented_manifold(&c.mesh.faces));
    }
}
