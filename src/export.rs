//! `c3d export gltf`: a sample folder (CLOTH3D's layout) as one animated
//! `.glb`: the body, re-posed from info.mat with the body model, and each
//! garment from its PC16, all in world coordinates by formats.md's rule.

use std::path::Path;

use c3d_core::body::{BodyModel, Gender};
use c3d_core::glam::{Mat3, Vec3};
use c3d_core::motion::FPS;
use c3d_io::mat::MatValue;

use crate::dataset::DatasetError;

fn bad(path: &Path, what: String) -> DatasetError {
    DatasetError::File(c3d_io::Error::new(path, c3d_io::ErrorKind::Format(what)))
}

/// Writes `sample`'s body and garments, animated, to `out`. `model`
/// replaces the open body of the sample's gender (for SMPL data).
pub fn gltf(sample: &Path, out: &Path, model: Option<&BodyModel>) -> Result<(usize, usize), DatasetError> {
    let mat_path = sample.join("info.mat");
    let vars = c3d_io::mat::read_mat(&mat_path)?;
    let get = |name: &str| vars.iter().find(|(n, _)| n == name).map(|(_, v)| v);
    let nums = |name: &str| match get(name).and_then(MatValue::numbers) {
        Some((dims, data)) => Ok((dims.to_vec(), data)),
        None => Err(bad(&mat_path, format!("no numeric {name}"))),
    };
    let (pdims, poses) = nums("poses")?;
    let (tdims, trans) = nums("trans")?;
    let frames = pdims.get(1).copied().unwrap_or(0);
    if pdims.first() != Some(&72) || tdims != [3, frames] || frames == 0 {
        return Err(bad(&mat_path, format!("poses {pdims:?} and trans {tdims:?} are not 72 × N and 3 × N")));
    }
    let shape: Vec<f32> = nums("shape")?.1.iter().map(|&b| b as f32).collect();
    let gender = if nums("gender")?.1.first() == Some(&1.0) { Gender::Male } else { Gender::Female };
    let zrot = nums("zrot")?.1.first().copied().unwrap_or(0.0) as f32;
    let rz = Mat3::from_rotation_z(zrot);
    let root = |f: usize| Vec3::new(trans[3 * f] as f32, trans[3 * f + 1] as f32, trans[3 * f + 2] as f32);
    let model = model.unwrap_or_else(|| c3d_io::default_model(gender));
    let mut body = Vec::with_capacity(frames);
    for f in 0..frames {
        let mut theta = [Vec3::ZERO; 24];
        for (j, t) in theta.iter_mut().enumerate() {
            let k = 72 * f + 3 * j;
            *t = Vec3::new(poses[k] as f32, poses[k + 1] as f32, poses[k + 2] as f32);
        }
        let posed = model.pose(&shape, &theta, Vec3::ZERO).map_err(|e| bad(&mat_path, e.to_string()))?;
        let r0 = posed.joints[0];
        body.push(posed.vertices.iter().map(|p| rz * (*p - r0 + root(f))).collect::<Vec<Vec3>>());
    }
    let Some(MatValue::Struct(outfit)) = get("outfit") else {
        return Err(bad(&mat_path, "no outfit struct".into()));
    };
    let mut garments = Vec::new();
    for (name, g) in outfit {
        let mesh = c3d_io::read_obj(sample.join(format!("{name}.obj")))?;
        let pc_path = sample.join(format!("{name}.pc16"));
        let cache = c3d_io::PointCache::read(&pc_path)?;
        if cache.points() != mesh.positions.len() || cache.samples() != frames {
            return Err(bad(
                &pc_path,
                format!(
                    "{} points × {} frames, want {} × {frames}",
                    cache.points(),
                    cache.samples(),
                    mesh.positions.len()
                ),
            ));
        }
        let world: Vec<Vec<Vec3>> =
            cache.frames().enumerate().map(|(f, p)| p.iter().map(|q| rz * (*q + root(f))).collect()).collect();
        let colour = match g.field("texture").and_then(|t| t.field("data")) {
            Some(MatValue::Double { data, .. }) if data.len() == 3 => [data[0] as f32, data[1] as f32, data[2] as f32],
            _ => crate::outfit::PALETTE[0],
        };
        garments.push((name.clone(), mesh.faces, world, colour));
    }
    let mut meshes =
        vec![c3d_io::glb::Animated { name: "Body", faces: &model.faces, frames: &body, colour: [0.6, 0.6, 0.6] }];
    for (name, faces, world, colour) in &garments {
        meshes.push(c3d_io::glb::Animated { name, faces, frames: world, colour: *colour });
    }
    c3d_io::glb::write_glb(out, &meshes, FPS)?;
    Ok((meshes.len(), frames))
}
