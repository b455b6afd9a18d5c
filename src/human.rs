//! Stage 1 (paper §3.1): choosing a body model and a motion.

use std::borrow::Cow;
use std::path::Path;

use c3d_core::body::{BodyModel, Gender};
use c3d_core::motion::{procedural, Motion, MotionError, FPS};

/// Where a motion comes from and how to make it.
#[derive(Clone, Debug)]
pub struct MotionRequest<'a> {
    /// A built-in name (`c3d motion list`) or a `.npz` (AMASS) / `.bvh` (CMU) file.
    pub source: &'a str,
    /// Parameters of a built-in motion.
    pub params: procedural::Params,
    /// Metres per BVH unit.
    pub bvh_scale: f32,
    /// A motion already in memory (a chunk of a longer one); `source` then
    /// only names it.
    pub loaded: Option<Motion>,
}

impl<'a> MotionRequest<'a> {
    pub fn new(source: &'a str) -> Self {
        MotionRequest { source, params: Default::default(), bvh_scale: c3d_io::CMU_SCALE, loaded: None }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum HumanError {
    #[error(transparent)]
    File(#[from] c3d_io::Error),
    #[error(transparent)]
    Motion(#[from] MotionError),
}

/// The motion, resampled to CLOTH3D's 30 fps.
pub fn load_motion(req: &MotionRequest) -> Result<Motion, HumanError> {
    let path = Path::new(req.source);
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let motion = match ext.as_deref() {
        _ if req.loaded.is_some() => req.loaded.clone().expect("checked"),
        Some("npz") => c3d_io::read_amass(path)?.motion,
        Some("bvh") => c3d_io::read_bvh(path, req.bvh_scale)?,
        _ => procedural::generate(req.source, &req.params)?,
    };
    if (motion.fps - FPS).abs() < 1e-3 {
        return Ok(motion);
    }
    Ok(motion.resample(FPS)?)
}

/// The user's SMPL-layout model if a path is given, else c3d's open model.
pub fn body_model(gender: Gender, path: Option<&Path>) -> Result<Cow<'static, BodyModel>, c3d_io::Error> {
    match path {
        Some(p) => Ok(Cow::Owned(c3d_io::read_body_model(p)?)),
        None => Ok(Cow::Borrowed(c3d_io::default_model(gender))),
    }
}
