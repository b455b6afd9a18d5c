//! Wavefront OBJ: triangle meshes with optional UVs.
//!
//! The reader is written here rather than taken from `tobj`: tobj renumbers
//! positions in order of first use by a face and drops unreferenced ones
//! (`export_faces_multi_index` in tobj 4.0), but a CLOTH3D garment's vertex
//! `k` must stay point `k` of its PC16, i.e. the k-th `v` line, as in Blender
//! and the CLOTH3D starter kit. The tests check our triangles against tobj's.
//!
//! Polygons are split as a fan, so a quad `a b c d` becomes `[a,b,c]` and
//! `[a,c,d]` as CLOTH3D's readers do. Vertex normals, groups, materials,
//! lines and points are ignored; non-finite coordinates are rejected.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use c3d_core::glam::{Vec2, Vec3};
use c3d_core::TriMesh;

use crate::atomic;
use crate::error::{AtPath, ErrorKind, Result};

/// Reads an OBJ file.
pub fn read_obj(path: impl AsRef<Path>) -> Result<TriMesh> {
    let path = path.as_ref();
    let text = std::fs::read(path).at(path)?;
    let text = String::from_utf8_lossy(&text);
    parse_obj(&text).at(path)
}

/// Parses OBJ text.
pub fn parse_obj(text: &str) -> Result<TriMesh, ErrorKind> {
    let mut mesh = TriMesh::default();
    let mut faces_without_uv = 0usize;
    for (n, raw) in text.lines().enumerate() {
        let line = n + 1;
        let err = |msg: String| ErrorKind::Obj { line, msg };
        let content = raw.split('#').next().unwrap_or("");
        let mut tokens = content.split_whitespace();
        match tokens.next() {
            Some("v") => {
                let p = parse_floats::<3>(&mut tokens, 3).map_err(err)?;
                let vertex = mesh.positions.len();
                if let Some(value) = p.iter().copied().find(|c| !c.is_finite()) {
                    return Err(err(format!("vertex {vertex} has a non-finite coordinate ({value})")));
                }
                mesh.positions.push(Vec3::from_array(p));
            }
            Some("vt") => {
                let t = parse_floats::<2>(&mut tokens, 1).map_err(err)?;
                if let Some(value) = t.iter().copied().find(|c| !c.is_finite()) {
                    return Err(err(format!("texture coordinate has a non-finite value ({value})")));
                }
                mesh.uvs.push(Vec2::from_array(t));
            }
            Some("f") => {
                let mut corners = Vec::new();
                for token in tokens {
                    corners.push(parse_corner(token, mesh.positions.len(), mesh.uvs.len()).map_err(err)?);
                }
                if corners.len() < 3 {
                    return Err(err(format!("face has {} vertices, at least 3 are needed", corners.len())));
                }
                let with_uv = corners.iter().filter(|c| c.1.is_some()).count();
                if with_uv != 0 && with_uv != corners.len() {
                    return Err(err("face gives texture coordinates for some corners only".into()));
                }
                for i in 1..corners.len() - 1 {
                    let tri = [corners[0], corners[i], corners[i + 1]];
                    mesh.faces.push(tri.map(|c| c.0));
                    if with_uv != 0 {
                        mesh.uv_faces.push(tri.map(|c| c.1.unwrap_or(0)));
                    } else {
                        faces_without_uv += 1;
                    }
                }
            }
            _ => {}
        }
    }
    // A file where only some faces carry UVs has no usable UV layout.
    if faces_without_uv > 0 {
        mesh.uv_faces.clear();
    }
    mesh.validate()?;
    Ok(mesh)
}

fn parse_floats<'a, const N: usize>(
    tokens: &mut impl Iterator<Item = &'a str>,
    required: usize,
) -> Result<[f32; N], String> {
    let mut out = [0.0f32; N];
    for (i, slot) in out.iter_mut().enumerate() {
        match tokens.next() {
            Some(t) => *slot = t.parse().map_err(|_| format!("{t:?} is not a number"))?,
            None if i < required => return Err(format!("expected {required} numbers, found {i}")),
            None => break,
        }
    }
    Ok(out)
}

/// Resolves one `v`, `v/vt`, `v//vn` or `v/vt/vn` corner to 0-based indices.
/// Negative indices count back from the elements defined so far.
fn parse_corner(token: &str, positions: usize, uvs: usize) -> Result<(u32, Option<u32>), String> {
    let mut parts = token.split('/');
    let v = resolve(parts.next().unwrap_or(""), positions, "vertex")?;
    let vt = match parts.next() {
        None | Some("") => None,
        Some(t) => Some(resolve(t, uvs, "texture coordinate")?),
    };
    Ok((v, vt))
}

fn resolve(index: &str, defined: usize, what: &str) -> Result<u32, String> {
    let i: i64 = index.parse().map_err(|_| format!("{index:?} is not a {what} index"))?;
    let resolved = match i {
        0 => return Err(format!("{what} index 0 is invalid (OBJ indices start at 1)")),
        i if i > 0 => i - 1,
        i => defined as i64 + i,
    };
    u32::try_from(resolved).map_err(|_| format!("{what} index {i} is out of range ({defined} defined)"))
}

/// Writes an OBJ file atomically. Every coordinate is written in the shortest
/// form that reads back to the same f32.
pub fn write_obj(path: impl AsRef<Path>, mesh: &TriMesh) -> Result<()> {
    let path = path.as_ref();
    mesh.validate().at(path)?;
    let mut text = String::with_capacity(mesh.positions.len() * 32 + mesh.faces.len() * 24);
    text.push_str("# c3d\n");
    for p in &mesh.positions {
        let _ = writeln!(text, "v {} {} {}", p.x, p.y, p.z);
    }
    for t in &mesh.uvs {
        let _ = writeln!(text, "vt {} {}", t.x, t.y);
    }
    for (i, f) in mesh.faces.iter().enumerate() {
        let [a, b, c] = f.map(|v| v + 1);
        let _ = match mesh.uv_faces.get(i).map(|t| t.map(|v| v + 1)) {
            Some([ta, tb, tc]) => writeln!(text, "f {a}/{ta} {b}/{tb} {c}/{tc}"),
            None => writeln!(text, "f {a} {b} {c}"),
        };
    }
    atomic::write(path, |w| w.write_all(text.as_bytes()).map_err(ErrorKind::from))
}

#[cfg(test)]
mod tests {
    use super::*;

    const QUAD: &str =
        "# a unit quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n";

    #[test]
    fn quads_split_as_cloth3d() {
        let m = parse_obj(QUAD).unwrap();
        assert_eq!(m.faces, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.uv_faces, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.positions.len(), 4);
    }

    #[test]
    fn negative_and_slash_forms() {
        let m = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf -3//1 -2//1 -1//1\n").unwrap();
        assert_eq!(m.faces, vec![[0, 1, 2]]);
        assert!(m.uv_faces.is_empty());
    }

    #[test]
    fn bad_input_names_the_line() {
        let e = parse_obj("v 0 0 0\nv nan 0 0\n").unwrap_err().to_string();
        assert_eq!(e, "line 2: vertex 1 has a non-finite coordinate (NaN)");
        let e = parse_obj("v 0 0 0\nv 0 x 0\n").unwrap_err().to_string();
        assert!(e.starts_with("line 2:"), "{e}");
        let e = parse_obj("v 0 0 0\nf 1 2 3\n").unwrap_err().to_string();
        assert!(e.contains("references vertex 1"), "{e}");
        let e = parse_obj("v 0 0 0\nf 0 1 1\n").unwrap_err().to_string();
        assert!(e.contains("index 0 is invalid"), "{e}");
        let e = parse_obj("v 0 0 0\nf 1 1\n").unwrap_err().to_string();
        assert!(e.contains("at least 3"), "{e}");
    }

    /// Vertices keep file order even where faces use them out of order,
    /// which tobj would renumber.
    #[test]
    fn vertex_order_is_file_order_and_agrees_with_tobj_triangles() {
        let text = "v 0 0 0\nv 5 5 5\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 4 3 1\nf 3 5 4\n";
        let m = parse_obj(text).unwrap();
        assert_eq!(m.positions[1], Vec3::splat(5.0));
        assert_eq!(m.faces, vec![[3, 2, 0], [2, 4, 3]]);
        let opts = tobj::LoadOptions { triangulate: true, ..Default::default() };
        let (models, _) = tobj::load_obj_buf(&mut text.as_bytes(), &opts, |_| unreachable!()).unwrap();
        let t = &models[0].mesh;
        let tri_positions =
            |p: &dyn Fn(usize) -> Vec3, idx: &[u32]| -> Vec<Vec3> { idx.iter().map(|&i| p(i as usize)).collect() };
        let ours: Vec<u32> = m.faces.concat();
        let theirs = tri_positions(&|i| Vec3::from_slice(&t.positions[3 * i..3 * i + 3]), &t.indices);
        assert_eq!(tri_positions(&|i| m.positions[i], &ours), theirs);
        assert_ne!(t.positions.len() / 3, m.positions.len(), "tobj drops the unused vertex");
    }
}
