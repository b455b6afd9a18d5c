//! Renders as CLOTH3D ships them (issue 14): from a sample folder, the RGB
//! video `<sample>.mkv` and the segmentation video `<sample>_segm.mkv`
//! seen by the kit's camera at camLoc, plus the depth, normal and velocity
//! maps of the paper's Fig. 11.
//!
//! - [`gpu`]: the offscreen passes on wgpu (`shaders/render/`), one per
//!   [`Mode`], each a frame's image read back to the CPU.
//! - [`sample`]: a sample folder read into a scene (the body re-posed from
//!   info.mat, each garment from its PC16, in world coordinates as
//!   formats.md says), rendered frame by frame into PNG sequences, or
//!   piped to the `ffmpeg` executable for the two videos.

pub mod gpu;
pub mod sample;

pub use gpu::{Light, Look, Renderer, Surface};
pub use sample::{render_sample, RenderOptions, RenderSummary};

/// One kind of image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    Rgb = 0,
    Segm = 1,
    Depth = 2,
    Normals = 3,
    Velocity = 4,
}

impl Mode {
    pub const ALL: [Mode; 5] = [Mode::Rgb, Mode::Segm, Mode::Depth, Mode::Normals, Mode::Velocity];

    pub fn name(self) -> &'static str {
        ["rgb", "segm", "depth", "normals", "velocity"][self as usize]
    }

    /// A comma-separated list such as `rgb,segm`, each mode once, in
    /// [`Mode::ALL`]'s order.
    pub fn parse_list(text: &str) -> Result<Vec<Mode>, RenderError> {
        let mut modes = Vec::new();
        for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let mode = Mode::ALL.into_iter().find(|m| m.name() == part).ok_or_else(|| {
                RenderError::Scene(format!("unknown render mode {part:?} (rgb, segm, depth, normals or velocity)"))
            })?;
            if !modes.contains(&mode) {
                modes.push(mode);
            }
        }
        if modes.is_empty() {
            return Err(RenderError::Scene("no render modes given".into()));
        }
        modes.sort();
        Ok(modes)
    }
}

/// One rendered frame, WIDTH × HEIGHT pixels from the top-left, row by row.
#[derive(Clone, Debug, PartialEq)]
pub enum Frame {
    /// 8-bit RGB.
    Rgb(Vec<u8>),
    /// One label per pixel: 0 background, 1 body, 2… the garments.
    Segm(Vec<u8>),
    /// Distance along the view axis, metres; 0 where nothing is hit.
    Depth(Vec<f32>),
    /// The camera-facing unit normal in the view frame (x right, y up,
    /// z toward the camera), mapped from [−1, 1] to 0..255; 0 where nothing is hit.
    Normals(Vec<u8>),
    /// 3D velocity in the view frame, m/s; `None` where nothing is hit.
    Velocity(Vec<Option<c3d_core::glam::Vec3>>),
}

/// Velocity maps are written as 16-bit values over ±this, m/s (0.24 mm/s a step).
pub const VELOCITY_RANGE: f32 = 8.0;

#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(transparent)]
    Device(#[from] c3d_sim::DeviceError),
    #[error("the GPU rejected a render pass: {0}")]
    Gpu(String),
    #[error("{0}")]
    Scene(String),
}

/// Depth in millimetres as 16-bit values (0 where nothing is hit, the
/// largest value beyond 65.5 m).
pub fn depth_mm(depth: &[f32]) -> Vec<u16> {
    depth.iter().map(|&d| if d > 0.0 { (d * 1000.0).round().clamp(1.0, 65535.0) as u16 } else { 0 }).collect()
}

/// The paper's normalised depth view: per frame, the nearest hit is 255
/// and the farthest 1; the background 0.
pub fn depth_view(depth: &[f32]) -> Vec<u8> {
    let (lo, hi) = depth.iter().filter(|d| **d > 0.0).fold((f32::MAX, 0.0f32), |(a, b), &d| (a.min(d), b.max(d)));
    let span = (hi - lo).max(1e-6);
    depth.iter().map(|&d| if d > 0.0 { (1.0 + 254.0 * (hi - d) / span).round() as u8 } else { 0 }).collect()
}

/// Velocity as 16-bit RGBA: each component mapped from ±[`VELOCITY_RANGE`]
/// to 0..65535 (32768 is still), alpha 65535 where a surface is hit.
pub fn velocity_rgba16(v: &[Option<c3d_core::glam::Vec3>]) -> Vec<u16> {
    let q = |x: f32| ((x / VELOCITY_RANGE * 0.5 + 0.5) * 65535.0).round().clamp(0.0, 65535.0) as u16;
    v.iter()
        .flat_map(|p| match p {
            Some(p) => [q(p.x), q(p.y), q(p.z), 65535],
            None => [32768, 32768, 32768, 0],
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_pass_parses_and_validates() {
        for mode in Mode::ALL {
            let source = gpu::source(mode);
            let module = naga::front::wgsl::parse_str(&source)
                .unwrap_or_else(|e| panic!("{}", e.emit_to_string_with_path(&source, mode.name())));
            naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
                .validate(&module)
                .unwrap_or_else(|e| panic!("{}", e.emit_to_string_with_path(&source, mode.name())));
        }
        // shaders/render/ holds exactly the view stage and the passes.
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders/render");
        let mut files: Vec<String> =
            std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        files.sort();
        let mut want: Vec<String> = gpu::PASSES.iter().map(|p| p.0.to_string()).chain(["view.wgsl".into()]).collect();
        want.sort();
        assert_eq!(files, want);
    }

    #[test]
    fn the_uniform_matches_the_wgsl_layout() {
        let module = naga::front::wgsl::parse_str(&gpu::source(Mode::Rgb)).unwrap();
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).unwrap();
        let (handle, ty) = module.types.iter().find(|(_, t)| t.name.as_deref() == Some("View")).unwrap();
        let naga::TypeInner::Struct { members, .. } = &ty.inner else { panic!("View is not a struct") };
        let offsets: Vec<u32> = members.iter().map(|m| m.offset).collect();
        use std::mem::offset_of;
        let want = [
            offset_of!(gpu::ViewUniform, cam),
            offset_of!(gpu::ViewUniform, size),
            offset_of!(gpu::ViewUniform, light),
            offset_of!(gpu::ViewUniform, albedo),
            offset_of!(gpu::ViewUniform, label),
        ];
        assert_eq!(offsets, want.map(|o| o as u32));
        assert_eq!(layouter[handle].size as usize, std::mem::size_of::<gpu::ViewUniform>());
    }

    #[test]
    fn modes_parse_once_each_in_order_and_unknown_ones_are_named() {
        assert_eq!(Mode::parse_list("segm,rgb,segm").unwrap(), [Mode::Rgb, Mode::Segm]);
        let e = Mode::parse_list("rgb,albedo").unwrap_err().to_string();
        assert!(e.contains("\"albedo\""), "{e}");
        assert!(Mode::parse_list("").is_err());
    }

    #[test]
    fn encodings_keep_the_background_apart() {
        assert_eq!(depth_mm(&[0.0, 4.3215, 70.0]), [0, 4322, 65535]);
        assert_eq!(depth_view(&[0.0, 4.0, 5.0, 4.5]), [0, 255, 1, 128]);
        let v = velocity_rgba16(&[None, Some(c3d_core::glam::Vec3::new(0.0, VELOCITY_RANGE, -2.0 * VELOCITY_RANGE))]);
        assert_eq!(v, [32768, 32768, 32768, 0, 32768, 65535, 0, 65535]);
    }
}
