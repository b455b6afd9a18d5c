//! Body models in SMPL's npz layout: a user's SMPL file or c3d's embedded
//! open model (`assets/body/`, derived from MakeHuman's CC0 assets).
//!
//! Keys: `v_template` (V×3), `shapedirs` (V×3×B), optional `posedirs`
//! (V×3×207), `J_regressor` (24×V), `weights` (V×24), `kintree_table` (2×24),
//! `f` (F×3), and c3d's optional `parts` (V). Every model, SMPL's and c3d's,
//! is in SMPL's canonical frame (Y up, +Z forward, metres), so no axes are
//! converted: the Z-up world comes from the root orientation, as in AMASS
//! and CLOTH3D (see `c3d_core::body`).

use std::io::Cursor;
use std::path::Path;
use std::sync::OnceLock;

use c3d_core::body::{BodyModel, Gender, SparseRows, JOINTS, POSE_FEATURES};
use c3d_core::glam::Vec3;

use crate::error::{AtPath, ErrorKind, Result};
use crate::npz::{Array, Npz};

/// Reads a user's SMPL-layout `.npz`.
pub fn read_body_model(path: impl AsRef<Path>) -> Result<BodyModel> {
    let path = path.as_ref();
    let file = std::fs::File::open(path).at(path)?;
    parse_body_model(std::io::BufReader::new(file)).at(path)
}

/// c3d's open body model of the given gender, embedded in the binary.
pub fn default_model(gender: Gender) -> &'static BodyModel {
    static FEMALE: OnceLock<BodyModel> = OnceLock::new();
    static MALE: OnceLock<BodyModel> = OnceLock::new();
    let (cell, bytes): (_, &'static [u8]) = match gender {
        Gender::Female => (&FEMALE, include_bytes!("../../../assets/body/female.npz")),
        Gender::Male => (&MALE, include_bytes!("../../../assets/body/male.npz")),
    };
    cell.get_or_init(|| parse_body_model(Cursor::new(bytes)).expect("the embedded body model is valid (tested)"))
}

fn expect_shape(name: &str, a: &Array<f32>, want: &[Option<usize>]) -> Result<(), ErrorKind> {
    let ok = a.shape.len() == want.len() && a.shape.iter().zip(want).all(|(&s, w)| w.is_none_or(|w| w == s));
    if ok {
        return Ok(());
    }
    let want: Vec<String> = want.iter().map(|w| w.map_or("N".into(), |w| w.to_string())).collect();
    Err(ErrorKind::Format(format!("array {name:?} has shape {:?}, expected ({})", a.shape, want.join(", "))))
}

/// Vertex-major directions from a (V, 3, K) array.
fn directions(a: &Array<f32>) -> Vec<Vec3> {
    let (v, k) = (a.shape[0], a.shape[2]);
    let mut out = Vec::with_capacity(v * k);
    for i in 0..v {
        for j in 0..k {
            let at = |c: usize| a.data[(i * 3 + c) * k + j];
            out.push(Vec3::new(at(0), at(1), at(2)));
        }
    }
    out
}

fn sparse_rows(data: &[f32], rows: usize, cols: usize) -> SparseRows {
    (0..rows)
        .map(|r| {
            (0..cols)
                .filter_map(|c| {
                    let w = data[r * cols + c];
                    (w.abs() > 1e-9).then_some((c as u32, w))
                })
                .collect()
        })
        .collect()
}

/// Parses an SMPL-layout npz from any reader.
pub fn parse_body_model<R: std::io::Read + std::io::Seek>(reader: R) -> Result<BodyModel, ErrorKind> {
    let mut npz = Npz::new(reader)?;
    let t = npz.f32("v_template")?;
    expect_shape("v_template", &t, &[None, Some(3)])?;
    let v = t.shape[0];
    let template: Vec<Vec3> = t.data.chunks_exact(3).map(Vec3::from_slice).collect();

    let s = npz.f32("shapedirs")?;
    expect_shape("shapedirs", &s, &[Some(v), Some(3), None])?;
    let num_betas = s.shape[2];
    let posedirs = if npz.has("posedirs") {
        let p = npz.f32("posedirs")?;
        expect_shape("posedirs", &p, &[Some(v), Some(3), Some(POSE_FEATURES)])?;
        Some(directions(&p))
    } else {
        None
    };

    let kt = npz.i64("kintree_table")?;
    if kt.shape != [2, JOINTS] {
        return Err(ErrorKind::Format(format!(
            "kintree_table has shape {:?}: c3d uses SMPL's 24 joints (SMPL-H and SMPL-X files are not supported)",
            kt.shape
        )));
    }
    let mut parents = [None; JOINTS];
    for col in 0..JOINTS {
        let (parent, joint) = (kt.data[col], kt.data[JOINTS + col]);
        let joint = usize::try_from(joint).ok().filter(|&j| j < JOINTS);
        let Some(joint) = joint else {
            return Err(ErrorKind::Format(format!("kintree_table names joint {}", kt.data[JOINTS + col])));
        };
        parents[joint] = usize::try_from(parent).ok().filter(|&p| p < JOINTS);
    }

    let jr = npz.f32("J_regressor")?;
    expect_shape("J_regressor", &jr, &[Some(JOINTS), Some(v)])?;
    let w = npz.f32("weights")?;
    expect_shape("weights", &w, &[Some(v), Some(JOINTS)])?;
    let weights = sparse_rows(&w.data, v, JOINTS);

    let f = npz.i64("f")?;
    if f.shape.len() != 2 || f.shape[1] != 3 {
        return Err(ErrorKind::Format(format!("array \"f\" has shape {:?}, expected (F, 3)", f.shape)));
    }
    let mut faces = Vec::with_capacity(f.shape[0]);
    for tri in f.data.chunks_exact(3) {
        let idx = |i: i64| u32::try_from(i).ok().filter(|&i| (i as usize) < v);
        match (idx(tri[0]), idx(tri[1]), idx(tri[2])) {
            (Some(a), Some(b), Some(c)) => faces.push([a, b, c]),
            _ => return Err(ErrorKind::Format(format!("face {tri:?} indexes past {v} vertices"))),
        }
    }

    let parts = if npz.has("parts") {
        let p = npz.i64("parts")?;
        if p.data.len() != v || p.data.iter().any(|&j| !(0..JOINTS as i64).contains(&j)) {
            return Err(ErrorKind::Format("array \"parts\" must hold a joint index per vertex".into()));
        }
        p.data.iter().map(|&j| j as u8).collect()
    } else {
        weights.iter().map(|row| row.iter().max_by(|a, b| a.1.total_cmp(&b.1)).map_or(0, |&(j, _)| j as u8)).collect()
    };

    let model = BodyModel {
        template,
        shapedirs: directions(&s),
        num_betas,
        posedirs,
        regressor: sparse_rows(&jr.data, JOINTS, v),
        weights,
        parents,
        faces,
        parts,
    };
    model.validate()?;
    Ok(model)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use npyz::WriterBuilder;
    use std::io::Cursor;

    /// Writes named f64 arrays (C order) into an in-memory npz, as numpy would.
    pub fn npz_bytes(arrays: &[(&str, &[usize], Vec<f64>)]) -> Vec<u8> {
        let mut buf = Cursor::new(Vec::new());
        {
            let mut npz = npyz::npz::NpzWriter::new(&mut buf);
            for (name, shape, data) in arrays {
                let shape: Vec<u64> = shape.iter().map(|&s| s as u64).collect();
                let mut w = npz
                    .array::<f64>(name, Default::default())
                    .unwrap()
                    .default_dtype()
                    .shape(&shape)
                    .begin_nd()
                    .unwrap();
                w.extend(data.iter().copied()).unwrap();
                w.finish().unwrap();
            }
            npz.zip_writer().finish().unwrap();
        }
        buf.into_inner()
    }

    /// A tiny SMPL-layout model: 4 vertices, 2 betas, posedirs, a line of joints.
    pub fn tiny_smpl(with_posedirs: bool) -> Vec<u8> {
        const V: usize = 4;
        let v = V;
        let template = vec![0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 0.0, 1.0, 0.0, 0.0];
        let mut shapedirs = vec![0.0; v * 3 * 2];
        for i in 0..v {
            shapedirs[(i * 3 + 1) * 2] = template[i * 3 + 1] * 0.1; // beta1 stretches along Y
        }
        let mut regressor = vec![0.0; 24 * v];
        for j in 0..24 {
            regressor[j * v + if j == 3 { 1 } else { 0 }] = 1.0;
        }
        let mut weights = vec![0.0; v * 24];
        weights[0] = 1.0;
        weights[24 + 3] = 1.0;
        weights[2 * 24 + 3] = 1.0;
        weights[3 * 24] = 1.0;
        let parents = [-1i64, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21];
        let mut kintree: Vec<f64> = parents.iter().map(|&p| p as f64).collect();
        kintree[0] = 4294967295.0;
        kintree.extend((0..24).map(|j| j as f64));
        let mut arrays = vec![
            ("v_template", &[V, 3][..], template),
            ("shapedirs", &[V, 3, 2][..], shapedirs),
            ("J_regressor", &[24, V][..], regressor),
            ("weights", &[V, 24][..], weights),
            ("kintree_table", &[2, 24][..], kintree),
            ("f", &[2, 3][..], vec![0.0, 1.0, 3.0, 1.0, 2.0, 3.0]),
        ];
        if with_posedirs {
            let mut posedirs = vec![0.0; v * 3 * POSE_FEATURES];
            // Vertex 2 moves +X by (R_spine1 - I)[0][0].
            posedirs[(2 * 3) * POSE_FEATURES + 2 * 9] = 1.0;
            arrays.push(("posedirs", &[V, 3, POSE_FEATURES][..], posedirs));
        }
        npz_bytes(&arrays)
    }

    #[test]
    fn tiny_smpl_loads_and_poses_with_blend_shapes() {
        let m = parse_body_model(Cursor::new(tiny_smpl(true))).unwrap();
        assert_eq!((m.vertex_count(), m.num_betas, m.faces.len()), (4, 2, 2));
        assert_eq!(m.parents[15], Some(12));
        assert_eq!(m.parts, vec![0, 3, 3, 0]);
        let shaped = m.shape(&[1.0]).unwrap();
        assert!((shaped.vertices[2].y - 2.2).abs() < 1e-6);
        assert!((shaped.joints[3].y - 1.1).abs() < 1e-6, "joints follow the regressor");
        let mut theta = [Vec3::ZERO; JOINTS];
        theta[3] = Vec3::new(0.0, 0.0, std::f32::consts::FRAC_PI_2);
        let p = m.pose(&[], &theta, Vec3::ZERO).unwrap();
        // Rest offset (0,1,0) from spine1 turns to (-1,0,0); the pose blend shape
        // adds (cos 90° - 1) = -1 along X before skinning, which turns into -Y.
        assert!(p.vertices[2].abs_diff_eq(Vec3::new(-1.0, 0.0, 0.0), 1e-5), "{}", p.vertices[2]);
    }

    #[test]
    fn malformed_models_get_clear_errors() {
        let e = parse_body_model(Cursor::new(b"not a zip".to_vec())).unwrap_err().to_string();
        assert!(e.contains("not an npz"), "{e}");
        let full = tiny_smpl(false);
        let missing = npz_bytes(&[("v_template", &[1, 3], vec![0.0; 3])]);
        let e = parse_body_model(Cursor::new(missing)).unwrap_err().to_string();
        assert!(e.contains("missing array \"shapedirs\""), "{e}");
        let wrong = npz_bytes(&[("v_template", &[3], vec![0.0; 3])]);
        let e = parse_body_model(Cursor::new(wrong)).unwrap_err().to_string();
        assert!(e.contains("v_template") && e.contains("expected (N, 3)"), "{e}");
        assert!(parse_body_model(Cursor::new(full)).is_ok());
    }

    #[test]
    fn embedded_models_are_valid() {
        for g in [Gender::Female, Gender::Male] {
            let m = default_model(g);
            assert_eq!((m.vertex_count(), m.num_betas, m.faces.len()), (13_380, 10, 26_756));
            assert!(m.posedirs.is_none());
        }
    }
}
