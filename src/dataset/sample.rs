//! One accepted sample on disk: info.mat, info.json, OBJs, PC16s,
//! pattern images, quality.json, preview.png.

use super::*;

/// The sampled parameters of the garment named `name` (a jumpsuit or dress
/// takes its upper half's fabric and texture).
pub(super) fn params_of<'a>(o: &'a OutfitParams, name: &str) -> &'a c3d_garment::outfit::GarmentParams {
    o.garments.iter().find(|g| g.kind.name() == name).unwrap_or(&o.garments[0])
}

pub(super) fn rz(zrot: f32) -> Mat3 {
    Mat3::from_rotation_z(zrot)
}

/// What info.mat says of one sample, whoever made it (a dataset's draw
/// and simulation, or `c3d model generate`).
pub struct InfoVars<'a> {
    pub shape: &'a [f32],
    pub gender: Gender,
    pub zrot: f32,
    pub tightness: [f32; 2],
    /// Each garment's name, fabric and texture.
    pub garments: Vec<(String, &'a str, &'a Texture)>,
    /// θ and the root joint per frame.
    pub poses: &'a [Theta],
    pub roots: &'a [Vec3],
    /// The body's vertices of every frame in world space before zrot
    /// (where the camera must see it).
    pub body_world: Vec<Vec3>,
}

/// `info.mat`'s variables of a dataset sample.
pub(super) fn info_mat(d: &Draw, s: &Simulated, names: &[String]) -> Vec<(&'static str, MatValue)> {
    let body_world = s.body_cache.frames().zip(&s.roots).flat_map(|(f, t)| f.iter().map(move |p| *p + *t)).collect();
    info_vars(&InfoVars {
        shape: &d.shape,
        gender: d.gender,
        zrot: d.zrot,
        tightness: d.outfit.tightness,
        garments: names
            .iter()
            .map(|name| {
                let g = params_of(&d.outfit, name);
                (name.clone(), g.fabric.as_str(), &g.texture)
            })
            .collect(),
        poses: &s.poses,
        roots: &s.roots,
        body_world,
    })
}

/// `info.mat`'s variables, in CLOTH3D's names and layout.
pub fn info_vars(v: &InfoVars) -> Vec<(&'static str, MatValue)> {
    let n = v.roots.len();
    let poses: Vec<f64> =
        v.poses.iter().flat_map(|t: &Theta| t.iter().flat_map(|j| j.to_array())).map(f64::from).collect();
    let trans: Vec<f64> = v.roots.iter().flat_map(|r| r.to_array()).map(f64::from).collect();
    let texture = |t: &Texture| match t {
        Texture::Color(c) => MatValue::Struct(vec![
            ("type".into(), MatValue::Char("color".into())),
            ("data".into(), MatValue::row(&c.map(f64::from))),
        ]),
        // The image is `<Garment>.png`, mapped by the OBJ's UVs.
        Texture::Pattern => MatValue::Struct(vec![("type".into(), MatValue::Char("pattern".into()))]),
    };
    let garments: Vec<(String, MatValue)> = v
        .garments
        .iter()
        .map(|(name, fabric, tex)| {
            (
                name.clone(),
                MatValue::Struct(vec![
                    ("fabric".into(), MatValue::Char(fabric.to_string())),
                    ("texture".into(), texture(tex)),
                ]),
            )
        })
        .collect();
    // The kit's camera (on +X, looking along −X) placed to see the body on
    // every frame, and a sun from above, as CLOTH3D's renders had.
    let r = rz(v.zrot);
    let root = r * v.roots.first().copied().unwrap_or(Vec3::ZERO);
    let world: Vec<Vec3> = v.body_world.iter().map(|p| r * *p).collect();
    let cam = c3d_core::camera::place(&world, root);
    vec![
        ("poses", MatValue::matrix(72, n, poses)),
        ("shape", MatValue::row(&v.shape.iter().map(|&b| b as f64).collect::<Vec<_>>())),
        ("gender", MatValue::int(i64::from(v.gender == Gender::Male))),
        ("trans", MatValue::matrix(3, n, trans)),
        ("zrot", MatValue::scalar(v.zrot as f64)),
        ("tightness", MatValue::row(&v.tightness.map(f64::from))),
        ("outfit", MatValue::Struct(garments)),
        ("camLoc", MatValue::row(&cam.to_array().map(f64::from))),
        (
            "lights",
            MatValue::Struct(vec![
                ("type".into(), MatValue::Char("sun".into())),
                (
                    "data".into(),
                    MatValue::Struct(vec![
                        ("pwr".into(), MatValue::scalar(3.0)),
                        ("rot".into(), MatValue::row(&[0.6, 0.0, v.zrot as f64 + 0.8])),
                    ]),
                ),
            ]),
        ),
    ]
}

/// `info.json`: info.mat's content and c3d's own fields.
#[derive(serde::Serialize)]
pub(super) struct InfoJson<'a> {
    c3d_version: &'static str,
    sample: &'a str,
    sequence: &'a str,
    split: &'a str,
    dataset_seed: u64,
    slot: usize,
    attempt: u32,
    seed: u64,
    body_model: String,
    gender: u8,
    shape: &'a [f32],
    zrot: f32,
    tightness: [f32; 2],
    /// β + γ, the garments' shape.
    garment_shape: Vec<f32>,
    motion: &'a MotionSource,
    frames: usize,
    /// θ per frame (N × 72) and the root joint per frame (N × 3).
    poses: Vec<Vec<f32>>,
    trans: Vec<[f32; 3]>,
    outfit: BTreeMap<String, GarmentInfo<'a>>,
    sampled: &'a OutfitParams,
    conventions: &'static str,
    thresholds: &'a Thresholds,
    substeps: u32,
    cg_iterations: u32,
}

#[derive(serde::Serialize)]
pub(super) struct GarmentInfo<'a> {
    fabric: &'a str,
    texture: &'a Texture,
    physical: &'a Fabric,
    vertices: usize,
}

pub(super) const CONVENTIONS: &str =
    "Z up. <Garment>.pc16 frame f holds positions relative to the root joint, before zrot: \
world = Rz(zrot) (pc16[f] + trans[:, f]). <Garment>.obj is the rest-pose garment, fitted to the garments' shape \
(shape + tightness), relative to its rest body's root joint, before zrot (the frame of the .pc16 values). camLoc is \
the kit's camera (on +X, looking along -X, Z up, 640 x 480, 50 mm lens on a 36 mm sensor), placed to see the body on \
every frame. poses and shape are in the spaces of the body model info.json names (c3d's open body, SMPL layout, \
unless the dataset was made on the user's SMPL).";

/// Writes one accepted sample into `<out>/<split>/<sample>` atomically.
pub(super) fn write_sample(
    out: &Path,
    d: &Draw,
    s: &Simulated,
    plan: &Plan,
    t: &Thresholds,
    render_gpu: Option<&Gpu>,
) -> Result<PathBuf, DatasetError> {
    let split = split_of(&d.sequence);
    let dest = out.join(split).join(&d.sample);
    // Temporary folders in the dataset's root, where --resume and verify
    // look; a whole sample from a run killed before its manifest line is
    // replaced.
    c3d_io::atomic::write_dir(&dest, Some(out), c3d_io::atomic::Existing::Replace, |dir| {
        fill_sample(dir, d, s, plan, t)?;
        render(dir, d, plan, render_gpu)
    })?;
    Ok(dest)
}

fn fill_sample(dir: &Path, d: &Draw, s: &Simulated, plan: &Plan, t: &Thresholds) -> Result<(), DatasetError> {
    let split = split_of(&d.sequence);
    let names: Vec<String> = s.garments.iter().map(|g| g.name.clone()).collect();
    for (g, cache) in s.garments.iter().zip(&s.caches) {
        c3d_io::write_obj(dir.join(format!("{}.obj", g.name)), &crate::outfit::at_root(&g.mesh, s.body_rest_root))?;
        cache.write(dir.join(format!("{}.pc16", g.name)))?;
    }
    for name in &names {
        if params_of(&d.outfit, name).texture == Texture::Pattern {
            let p = c3d_garment::pattern::image(d.outfit.seed, name);
            let image = c3d_io::preview::Image { width: p.width, height: p.height, rgb: p.rgb };
            c3d_io::preview::write_png(dir.join(format!("{name}.png")), &image)?;
        }
    }
    let vars = info_mat(d, s, &names);
    c3d_io::mat::write_mat(dir.join("info.mat"), &vars)?;
    let garment_shape = c3d_garment::garment_betas(&d.shape, d.outfit.tightness, s.size_betas_grow);
    let outfit = s
        .garments
        .iter()
        .map(|g| (g, params_of(&d.outfit, &g.name)))
        .map(|(g, p)| {
            (
                g.name.clone(),
                GarmentInfo {
                    fabric: &p.fabric,
                    texture: &p.texture,
                    physical: &g.fabric,
                    vertices: g.mesh.positions.len(),
                },
            )
        })
        .collect();
    let info = InfoJson {
        c3d_version: env!("CARGO_PKG_VERSION"),
        sample: &d.sample,
        sequence: &d.sequence,
        split,
        dataset_seed: plan.seed,
        slot: d.slot,
        attempt: d.attempt,
        seed: d.seed,
        body_model: match &plan.body_models {
            Some(m) => m.name(d.gender),
            None => (if d.gender == Gender::Male { "c3d-open-male" } else { "c3d-open-female" }).into(),
        },
        gender: u8::from(d.gender == Gender::Male),
        shape: &d.shape,
        zrot: d.zrot,
        tightness: d.outfit.tightness,
        garment_shape,
        motion: &d.motion,
        frames: s.roots.len(),
        poses: s.poses.iter().map(|t| t.iter().flat_map(|j| j.to_array()).collect()).collect(),
        trans: s.roots.iter().map(|r| r.to_array()).collect(),
        outfit,
        sampled: &d.outfit,
        conventions: CONVENTIONS,
        thresholds: t,
        substeps: plan.substeps,
        cg_iterations: plan.cg_iterations,
    };
    let json = serde_json::to_string_pretty(&info).map_err(|e| DatasetError::Input(e.to_string()))?;
    std::fs::write(dir.join("info.json"), json).map_err(io_err(dir))?;
    let quality =
        serde_json::to_string_pretty(&QualityJson { quality: &s.report.quality, garments: &s.report.garments })
            .map_err(|e| DatasetError::Input(e.to_string()))?;
    std::fs::write(dir.join("quality.json"), quality).map_err(io_err(dir))?;
    c3d_io::preview::write_png(dir.join("preview.png"), &crate::simulate::preview(s))?;
    Ok(())
}

/// `--renders`: the written sample rendered into its own (temporary) folder.
fn render(dir: &Path, d: &Draw, plan: &Plan, gpu: Option<&Gpu>) -> Result<(), DatasetError> {
    if plan.renders.is_empty() {
        return Ok(());
    }
    let gpu = gpu.ok_or_else(|| DatasetError::Input("renders need a GPU adapter to render on".into()))?;
    let model = plan.body_models.as_ref().map(|m| c3d_io::read_body_model(m.path(d.gender))).transpose()?;
    let opts = crate::render::RenderOptions {
        modes: plan.renders.clone(),
        frames: None,
        video: true,
        name: Some(d.sample.clone()),
    };
    crate::render::render_sample(gpu, dir, dir, &opts, model.as_ref())?;
    Ok(())
}

/// quality.json: the per-frame report, no timings (the bytes are
/// deterministic).
#[derive(serde::Serialize)]
pub(super) struct QualityJson<'a> {
    garments: &'a [crate::simulate::GarmentReport],
    quality: &'a [crate::simulate::FrameQualityRecord],
}
