//! `c3d export gltf`: a sample folder (CLOTH3D's layout) as one animated
//! `.glb`: the body, re-posed from info.mat with the body model, and each
//! garment from its PC16, all in world coordinates by formats.md's rule.

use std::path::Path;

use c3d_core::body::{BodyModel, Gender, Theta};
use c3d_core::glam::{Mat3, Vec3};
use c3d_core::motion::FPS;
use c3d_io::mat::MatValue;

use crate::dataset::DatasetError;

fn bad(path: &Path, what: String) -> DatasetError {
    DatasetError::File(c3d_io::Error::new(path, c3d_io::ErrorKind::Format(what)))
}

/// What c3d's readers take from a sample's info.mat: β, gender, zrot,
/// tightness, θ and the root per frame, and the outfit's garments (name
/// and struct) in file order.
pub struct SampleInfo {
    pub path: std::path::PathBuf,
    pub shape: Vec<f32>,
    pub gender: Gender,
    pub zrot: f32,
    pub tightness: [f32; 2],
    pub poses: Vec<Theta>,
    pub trans: Vec<Vec3>,
    pub outfit: Vec<(String, MatValue)>,
    /// The kit's camera location, where info.mat has one.
    pub cam_loc: Option<Vec3>,
    /// info.mat's `lights` struct, where it has one.
    pub lights: Option<MatValue>,
}

/// Reads `<sample>/info.mat`; a missing or misshapen value is an error
/// naming the file.
pub fn read_info(sample: &Path) -> Result<SampleInfo, DatasetError> {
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
    let (_, t) = nums("tightness")?;
    let [t0, t1] = t[..] else { return Err(bad(&mat_path, format!("tightness holds {} values, not 2", t.len()))) };
    let Some(MatValue::Struct(outfit)) = get("outfit") else {
        return Err(bad(&mat_path, "no outfit struct".into()));
    };
    Ok(SampleInfo {
        shape: nums("shape")?.1.iter().map(|&b| b as f32).collect(),
        gender: if nums("gender")?.1.first() == Some(&1.0) { Gender::Male } else { Gender::Female },
        zrot: nums("zrot")?.1.first().copied().unwrap_or(0.0) as f32,
        tightness: [t0 as f32, t1 as f32],
        poses: poses
            .chunks_exact(72)
            .map(|p| std::array::from_fn(|j| Vec3::new(p[3 * j] as f32, p[3 * j + 1] as f32, p[3 * j + 2] as f32)))
            .collect(),
        trans: trans.chunks_exact(3).map(|r| Vec3::new(r[0] as f32, r[1] as f32, r[2] as f32)).collect(),
        outfit: outfit.clone(),
        cam_loc: get("camLoc")
            .and_then(MatValue::numbers)
            .filter(|(_, c)| c.len() == 3 && c.iter().all(|x| x.is_finite()))
            .map(|(_, c)| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32)),
        lights: get("lights").cloned(),
        path: mat_path,
    })
}

/// `<sample>/<name>.pc16`, checked to hold `points` points × `frames`
/// frames (its OBJ's vertices, info.mat's frames).
pub fn read_cache(sample: &Path, name: &str, points: usize, frames: usize) -> Result<c3d_io::PointCache, DatasetError> {
    let pc_path = sample.join(format!("{name}.pc16"));
    let cache = c3d_io::PointCache::read(&pc_path)?;
    if cache.points() != points || cache.samples() != frames {
        return Err(bad(
            &pc_path,
            format!("{} points × {} frames, want {points} × {frames}", cache.points(), cache.samples()),
        ));
    }
    Ok(cache)
}

/// The body on every frame of `info`, in world coordinates: posed with
/// `model`, its rest root joint subtracted, the frame's root added, then
/// turned by zrot (formats.md).
pub fn body_frames(info: &SampleInfo, model: &BodyModel) -> Result<Vec<Vec<Vec3>>, DatasetError> {
    let rz = Mat3::from_rotation_z(info.zrot);
    let mut body = Vec::with_capacity(info.poses.len());
    for (f, theta) in info.poses.iter().enumerate() {
        let posed = model.pose(&info.shape, theta, Vec3::ZERO).map_err(|e| bad(&info.path, e.to_string()))?;
        let r0 = posed.joints[0];
        body.push(posed.vertices.iter().map(|p| rz * (*p - r0 + info.trans[f])).collect::<Vec<Vec3>>());
    }
    Ok(body)
}

/// One garment of a sample: its rest OBJ, its struct in info.mat, and its
/// PC16's frames in world coordinates.
pub struct GarmentFrames {
    pub name: String,
    pub mesh: c3d_core::TriMesh,
    pub info: MatValue,
    pub world: Vec<Vec<Vec3>>,
}

/// Every garment of `info`'s outfit, read from `sample`, in world
/// coordinates: Rz(zrot) · (pc16[f] + trans[:, f]).
pub fn garment_frames(sample: &Path, info: &SampleInfo) -> Result<Vec<GarmentFrames>, DatasetError> {
    let rz = Mat3::from_rotation_z(info.zrot);
    let mut garments = Vec::new();
    for (name, g) in &info.outfit {
        let mesh = c3d_io::read_obj(sample.join(format!("{name}.obj")))?;
        let cache = read_cache(sample, name, mesh.positions.len(), info.poses.len())?;
        let world =
            cache.frames().enumerate().map(|(f, p)| p.iter().map(|q| rz * (*q + info.trans[f])).collect()).collect();
        garments.push(GarmentFrames { name: name.clone(), mesh, info: g.clone(), world });
    }
    Ok(garments)
}

/// A garment's plain colour in info.mat (`texture.data`), if it has one.
pub fn texture_colour(g: &MatValue) -> Option<[f32; 3]> {
    match g.field("texture").and_then(|t| t.field("data")) {
        Some(MatValue::Double { data, .. }) if data.len() == 3 => {
            Some([data[0] as f32, data[1] as f32, data[2] as f32])
        }
        _ => None,
    }
}

/// Writes `sample`'s body and garments, animated, to `out`. `model`
/// replaces the open body of the sample's gender (for SMPL data).
pub fn gltf(sample: &Path, out: &Path, model: Option<&BodyModel>) -> Result<(usize, usize), DatasetError> {
    let info = read_info(sample)?;
    let model = model.unwrap_or_else(|| c3d_io::default_model(info.gender));
    let body = body_frames(&info, model)?;
    let garments = garment_frames(sample, &info)?;
    let mut meshes =
        vec![c3d_io::glb::Animated { name: "Body", faces: &model.faces, frames: &body, colour: [0.6, 0.6, 0.6] }];
    for g in &garments {
        let colour = texture_colour(&g.info).unwrap_or(crate::outfit::PALETTE[0]);
        meshes.push(c3d_io::glb::Animated { name: &g.name, faces: &g.mesh.faces, frames: &g.world, colour });
    }
    c3d_io::glb::write_glb(out, &meshes, FPS)?;
    Ok((meshes.len(), info.poses.len()))
}
