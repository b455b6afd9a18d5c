//! Stage 3 (paper §3.3) joined to stage 1: a garment simulated on a moving
//! body, written as a CLOTH3D-style sample.
//!
//! Frames run are the pose transition (rest pose → the motion's first pose,
//! [`POSE_TRANSITION_FRAMES`]) and then the motion; only the motion's frames
//! are recorded. Garment and body caches hold positions relative to the root
//! joint (world = value + root path), so they stay inside f16's safe range.

use std::path::Path;
use std::time::Instant;

use c3d_core::body::{BodyModel, Gender};
use c3d_core::glam::Vec3;
use c3d_core::motion::{Schedule, POSE_TRANSITION_FRAMES};
use c3d_core::{Motion, TriMesh};
use c3d_sim::cloth::{Cloth, ClothSpec};
use c3d_sim::solver::{Backend, Config, FrameQuality, SimError, Solver};
use c3d_sim::{Fabric, Gpu};

use crate::human::{self, HumanError, MotionRequest};

/// One garment of an outfit, in the body's rest pose.
#[derive(Clone, Debug)]
pub struct Garment {
    /// File name stem of its outputs (`Tshirt`, `Skirt`, …).
    pub name: String,
    pub mesh: TriMesh,
    pub spec: ClothSpec,
    pub fabric: Fabric,
}

impl Garment {
    /// A garment read from an OBJ, named after the file.
    pub fn from_obj(path: &Path, fabric: &Fabric) -> Result<Garment, SimulateError> {
        let mesh = c3d_io::read_obj(path)?;
        let name = path.file_stem().map_or("Garment".into(), |s| s.to_string_lossy().into_owned());
        Ok(Garment { name, mesh, spec: ClothSpec::default(), fabric: fabric.clone() })
    }
}

/// What the body wears.
#[derive(Clone, Debug)]
pub enum Dressing {
    /// The built-in tube skirt of `fabric`, its vertices `spacing` apart.
    Skirt { fabric: Fabric, spacing: f32 },
    /// Templates of `kinds` made on the body at frame 0 (of `fabric`, a
    /// lower garment's waist held to the body), then `meshes`; all inner
    /// to outer, simulated together, each kept outside the one before it.
    Garments { kinds: Vec<c3d_garment::Kind>, fabric: Fabric, meshes: Vec<Garment> },
    /// A sampled outfit, each garment of its own fabric: the body runs the
    /// shape transition from β + γ to β, then the pose transition.
    Outfit(c3d_garment::outfit::OutfitParams),
}

/// What to simulate.
pub struct Request<'a> {
    pub dressing: Dressing,
    pub motion: MotionRequest<'a>,
    pub gender: Gender,
    pub shape: &'a [f32],
    pub body_model: Option<&'a Path>,
    /// Replaces the body: an OBJ for topology and a PC2/PC16 for positions.
    pub collider: Option<(&'a Path, &'a Path)>,
    /// Recorded frames (at most the motion's).
    pub frames: Option<usize>,
    /// Record the shape and pose transitions too (frame 0 is then the first
    /// simulated frame), so that a run can be replayed frame for frame,
    /// e.g. in Blender over the written Body.pc16.
    pub record_transitions: bool,
    pub config: Config,
    /// Solve body self-collisions on every frame (unsolvable: `Rejected`).
    pub self_collision: bool,
    /// Checked on each recorded frame with the garments' names and vertex counts: a
    /// reason stops the run as `Rejected` (a dataset's thresholds).
    pub stop_if: Option<StopIf<'a>>,
    /// Stops the run as `Rejected` on any simulated frame, the transitions
    /// included, where a garment has slid further than this down the body
    /// (m; see [`Slide`]).
    pub slide_limit: Option<f32>,
    pub out: &'a Path,
}

/// How far each garment has slid down the body: about 500 of its vertices,
/// each anchored at rest to its nearest body vertex; a frame's slide is
/// the mean drop of the anchors' height above their body vertices.
pub struct Slide {
    anchors: Vec<Vec<(usize, usize, f32)>>,
}

impl Slide {
    /// Anchors `garments` (their rest meshes, in the body's frame) on `body` at rest.
    pub fn new(garments: &[&TriMesh], body: &[Vec3]) -> Slide {
        let anchors = garments
            .iter()
            .map(|m| {
                let step = (m.positions.len() / 500).max(1);
                m.positions
                    .iter()
                    .enumerate()
                    .step_by(step)
                    .map(|(v, p)| {
                        let (b, q) = body
                            .iter()
                            .enumerate()
                            .min_by(|a, b| a.1.distance_squared(*p).total_cmp(&b.1.distance_squared(*p)))
                            .expect("a body");
                        (v, b, p.z - q.z)
                    })
                    .collect()
            })
            .collect();
        Slide { anchors }
    }

    /// Per garment, how far it has slid (m) with its vertices `garments[k]`
    /// on `body`.
    pub fn falls<'p>(&self, garments: impl Iterator<Item = &'p [Vec3]>, body: &[Vec3]) -> Vec<f32> {
        self.anchors
            .iter()
            .zip(garments)
            .map(|(a, p)| {
                a.iter().map(|&(v, b, rest)| rest - (p[v].z - body[b].z)).sum::<f32>() / a.len().max(1) as f32
            })
            .collect()
    }
}

/// See [`Request::stop_if`].
pub type StopIf<'a> = &'a (dyn Fn(&FrameQualityRecord, &[(&str, usize)]) -> Option<String> + Sync);

/// A finished simulation, in memory.
pub struct Simulated {
    /// The garments as simulated, in the body's rest pose (their OBJs).
    pub garments: Vec<Garment>,
    /// Per garment: the recorded frames relative to the root joint.
    pub caches: Vec<c3d_io::PointCache>,
    pub body_faces: Vec<[u32; 3]>,
    /// Whether the body model's β1 and β2 grow the body (for γ's signs;
    /// see `c3d_garment::garment_betas`).
    pub size_betas_grow: [bool; 2],
    /// The body at the first simulated frame, and its root joint.
    pub body_rest: Vec<Vec3>,
    pub body_rest_root: Vec3,
    /// The body's recorded frames relative to the root joint.
    pub body_cache: c3d_io::PointCache,
    /// θ and the root joint's position per recorded frame (empty θ for a
    /// collider).
    pub poses: Vec<c3d_core::body::Theta>,
    pub roots: Vec<Vec3>,
    pub report: Report,
    /// Where the time went (wall seconds; not in any output file).
    pub timings: Timings,
}

/// Wall seconds by stage of one simulation.
#[derive(Clone, Copy, Debug, Default)]
pub struct Timings {
    /// Motion, posing and body self-collision.
    pub body: f64,
    /// Building the outfit on the body.
    pub outfit: f64,
    /// Solver steps, including the body proximity queries below.
    pub solver: f64,
    pub proximity: f64,
    /// The quality report and recording frames.
    pub record: f64,
}

impl std::ops::AddAssign for Timings {
    fn add_assign(&mut self, o: Timings) {
        self.body += o.body;
        self.outfit += o.outfit;
        self.solver += o.solver;
        self.proximity += o.proximity;
        self.record += o.record;
    }
}

/// What was done.
#[derive(Debug, serde::Serialize)]
pub struct Report {
    pub backend: String,
    pub adapter: Option<String>,
    /// The garments' names joined with `+`, inner to outer.
    pub garment: String,
    pub garments: Vec<GarmentReport>,
    pub garment_vertices: usize,
    pub body_vertices: usize,
    pub frames_simulated: usize,
    pub frames_recorded: usize,
    pub substeps_per_frame: u32,
    /// The implicit solve's conjugate-gradient iterations per substep.
    pub cg_iterations: u32,
    pub seconds: f64,
    pub fabric: Fabric,
    pub quality: Vec<FrameQualityRecord>,
}

#[derive(Debug, serde::Serialize)]
pub struct GarmentReport {
    pub name: String,
    pub vertices: usize,
    pub fabric: Fabric,
}

/// Per recorded frame: the solver's figures plus body penetration.
#[derive(Debug, serde::Serialize)]
pub struct FrameQualityRecord {
    pub frame: usize,
    #[serde(flatten)]
    pub q: FrameQuality,
}

#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    #[error(transparent)]
    Human(#[from] HumanError),
    #[error(transparent)]
    File(#[from] c3d_io::Error),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("{0}")]
    Input(String),
    /// The sample can't be made physically plausible (a dataset draws
    /// another).
    #[error("rejected: {0}")]
    Rejected(String),
}

/// The body's frames: vertex positions per frame, faces, root path, and the
/// index of the first recorded frame.
struct BodyFrames {
    faces: Vec<[u32; 3]>,
    frames: Vec<Vec<Vec3>>,
    roots: Vec<Vec3>,
    /// θ per frame (empty for a collider).
    poses: Vec<c3d_core::body::Theta>,
    recorded_from: usize,
    model: Option<BodyModel>,
}

/// Poses `req`'s body through the transitions and the motion, solving its
/// self-collisions when asked, without cloth: `Rejected` when that fails.
pub fn pose_body(req: &Request) -> Result<(), SimulateError> {
    body_frames(req).map(|_| ())
}

fn body_frames(req: &Request) -> Result<BodyFrames, SimulateError> {
    if let Some((obj, cache)) = req.collider {
        let mesh = c3d_io::read_obj(obj)?;
        let pc = c3d_io::PointCache::read(cache)?;
        if pc.points() != mesh.positions.len() {
            return Err(SimulateError::Input(format!(
                "{}: vertex count mismatch: {} points, but {} has {} vertices",
                cache.display(),
                pc.points(),
                obj.display(),
                mesh.positions.len()
            )));
        }
        if pc.samples() == 0 {
            return Err(SimulateError::Input(format!("{}: the cache has no frames", cache.display())));
        }
        let frames: Vec<Vec<Vec3>> = pc.frames().map(<[Vec3]>::to_vec).collect();
        let roots = vec![Vec3::ZERO; frames.len()];
        return Ok(BodyFrames { faces: mesh.faces, frames, roots, poses: Vec::new(), recorded_from: 0, model: None });
    }
    let model = human::body_model(req.gender, req.body_model)?.into_owned();
    if req.shape.len() > model.num_betas {
        return Err(SimulateError::Input(format!(
            "shape: {} values, but the body model has {} shape coefficients",
            req.shape.len(),
            model.num_betas
        )));
    }
    // A built-in motion is fitted to the body: arms held clear of a wide
    // torso, crouches no deeper than thick legs allow.
    let mut wanted = req.motion.clone();
    if wanted.loaded.is_none() && c3d_core::motion::procedural::names().contains(&wanted.source) {
        wanted.params.fit =
            c3d_core::motion::procedural::fit(&model, req.shape).map_err(|e| SimulateError::Input(e.to_string()))?;
    }
    let motion = &human::load_motion(&wanted)?;
    let (from, shape_frames) = match &req.dressing {
        Dressing::Outfit(o) => (garment_shape(req, &model, o), c3d_core::motion::SHAPE_TRANSITION_FRAMES),
        _ => (req.shape.to_vec(), 0),
    };
    let sched = Schedule::new(motion, &from, req.shape, shape_frames, POSE_TRANSITION_FRAMES);
    let all = Motion::new(motion.name.clone(), motion.fps, sched.poses.clone(), sched.trans.clone())
        .map_err(HumanError::from)?;
    // The shape transition: each frame posed with its own β (β + γ on the
    // first, which the garments are made for, to β).
    let mut posed = model.pose_schedule(&sched.betas, &all).map_err(|e| SimulateError::Input(e.to_string()))?;
    if req.self_collision {
        let (_, report) = c3d_core::selfcollision::SelfCollision::new(&model).solve_frames(&mut posed.frames);
        if let Some((frame, reason)) = report.first_unsolvable {
            return Err(SimulateError::Rejected(format!("body self-collision unsolvable at frame {frame}: {reason}")));
        }
    }
    let roots = posed.frames.iter().map(|f| f.joints[0]).collect();
    let frames = posed.frames.into_iter().map(|f| f.vertices).collect();
    Ok(BodyFrames {
        faces: model.faces.clone(),
        frames,
        roots,
        poses: all.poses,
        recorded_from: if req.record_transitions { 0 } else { sched.recorded_from },
        model: Some(model),
    })
}

/// The shape an outfit's garments are made for: β + γ.
fn garment_shape(req: &Request, model: &BodyModel, o: &c3d_garment::outfit::OutfitParams) -> Vec<f32> {
    c3d_garment::garment_betas(req.shape, o.tightness, model.size_betas_grow())
}

/// Runs the simulation and writes `<out>/{<Garment>.obj, <Garment>.pc16,
/// Body.obj, Body.pc16, quality.json, preview.png}` atomically (a temporary folder renamed
/// into place). `progress(done, total)` is called after each frame.
pub fn simulate(
    req: &Request,
    gpu: Option<&Gpu>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Report, SimulateError> {
    let s = run(req, gpu, progress)?;
    write_sample(req.out, &s)?;
    Ok(s.report)
}

/// Runs the simulation; nothing is written.
pub fn run(
    req: &Request,
    gpu: Option<&Gpu>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Simulated, SimulateError> {
    let start = Instant::now();
    let body = body_frames(req)?;
    let t_body = start.elapsed().as_secs_f64();
    let model = body.model.as_ref();
    let garments = match &req.dressing {
        Dressing::Outfit(o) => {
            let Some(model) = model else {
                return Err(SimulateError::Input("an outfit needs the body model, not a collider mesh".into()));
            };
            let built = crate::outfit::build(model, &garment_shape(req, model, o), o, &body.frames[0])
                .map_err(|e| SimulateError::Input(format!("outfit: {e}")))?;
            let mut out = Vec::new();
            for b in built {
                let fabric = Fabric::preset(&b.fabric).map_err(|e| SimulateError::Input(e.to_string()))?;
                out.push(Garment { name: b.name, mesh: b.mesh, spec: b.spec, fabric });
            }
            out
        }
        Dressing::Garments { kinds, fabric, meshes } => {
            let mut out = Vec::new();
            for &kind in kinds {
                let Some(model) = model else {
                    return Err(SimulateError::Input(
                        "a collider mesh needs garments given as meshes (generated garments fit the body model)".into(),
                    ));
                };
                let t = crate::outfit::template_on(model, &body.frames[0], kind)
                    .map_err(|e| SimulateError::Input(format!("{}: {e}", kind.name())))?;
                let spec = crate::outfit::cloth_spec(&t, &body.frames[0]);
                out.push(Garment { name: kind.name().into(), mesh: t.mesh, spec, fabric: fabric.clone() });
            }
            out.extend(meshes.iter().cloned());
            if out.is_empty() {
                return Err(SimulateError::Input("no garments to simulate".into()));
            }
            out
        }
        Dressing::Skirt { fabric, spacing } => {
            let Some(model) = model else {
                return Err(SimulateError::Input(
                    "a collider mesh needs garments given as meshes (the built-in skirt fits the body model)".into(),
                ));
            };
            let s = crate::standin::skirt(model, &body.frames[0], body.roots[0], 0.42, *spacing, 0.02);
            let spec = ClothSpec { elastic: s.elastic, attach: s.attach, ..Default::default() };
            vec![Garment { name: "Skirt".into(), mesh: s.mesh, spec, fabric: fabric.clone() }]
        }
    };
    let mut names = std::collections::HashSet::new();
    if let Some(g) = garments.iter().find(|g| {
        let lower = g.name.to_lowercase();
        lower == "body" || !names.insert(lower)
    }) {
        return Err(SimulateError::Input(format!("two garments would both write {}.obj", g.name)));
    }
    let name = garments.iter().map(|g| g.name.as_str()).collect::<Vec<_>>().join("+");
    let parts: Vec<(&TriMesh, &Fabric, &ClothSpec)> = garments.iter().map(|g| (&g.mesh, &g.fabric, &g.spec)).collect();
    let cloth = Cloth::layered(&parts).map_err(|e| SimulateError::Input(format!("{name}: {e}")))?;
    let ranges: Vec<std::ops::Range<usize>> =
        cloth.parts.iter().map(|&(first, count)| first as usize..(first + count) as usize).collect();
    let body_vertices = body.frames[0].len();
    let outer = garments.last().expect("at least one garment").fabric.clone();
    let outer_fabric = outer.clone();
    let slide =
        req.slide_limit.map(|_| Slide::new(&garments.iter().map(|g| &g.mesh).collect::<Vec<_>>(), &body.frames[0]));
    let mut solver = Solver::new(gpu, cloth, outer, req.config.clone(), &body.faces, body_vertices);
    if let Some(model) = &body.model {
        solver.set_body_parts(&model.parts);
    }
    let available = body.frames.len() - body.recorded_from;
    let recorded = req.frames.map_or(available, |n| n.min(available));
    if recorded == 0 {
        return Err(SimulateError::Input("no frames to record".into()));
    }
    let total = body.recorded_from + recorded;
    let points = ranges.last().map_or(0, |r| r.end);
    let mut caches: Vec<c3d_io::PointCache> = ranges.iter().map(|r| c3d_io::PointCache::new(r.len())).collect();
    let mut body_cache = c3d_io::PointCache::new(body_vertices);
    let mut quality = Vec::with_capacity(recorded);
    let counts: Vec<(&str, usize)> = garments.iter().zip(&ranges).map(|(g, r)| (g.name.as_str(), r.len())).collect();
    let rel = |v: &[Vec3], root: Vec3| v.iter().map(|p| *p - root).collect::<Vec<Vec3>>();
    let timing = std::env::var_os("C3D_TIMING").is_some();
    let (mut t_step, mut t_quality) = (0.0f64, 0.0f64);
    let t_outfit = start.elapsed().as_secs_f64() - t_body;
    for f in 0..total {
        let t0 = Instant::now();
        // Frame f moves the body from frame f-1 to f (the first frame starts at rest).
        let from = &body.frames[f.saturating_sub(1)];
        let to = &body.frames[f];
        solver.step_frame(from, to).map_err(|e| match e {
            SimError::Unstable { what, .. } => SimError::Unstable { frame: f, what },
            other => other,
        })?;
        t_step += t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let recording = f >= body.recorded_from;
        // One copy of the positions per frame, for the slide check and the record.
        let p = if slide.is_some() || recording { solver.positions() } else { Vec::new() };
        if let (Some(limit), Some(slide)) = (req.slide_limit, &slide) {
            let falls = slide.falls(ranges.iter().map(|r| &p[r.clone()]), to);
            if let Some((g, fall)) = garments.iter().zip(falls).find(|(_, fall)| *fall > limit) {
                let at = match f.checked_sub(body.recorded_from) {
                    Some(k) => format!("frame {k}"),
                    None => format!("transition frame {f}"),
                };
                return Err(SimulateError::Rejected(format!(
                    "{at}: the {} slid {:.0} cm down the body",
                    g.name,
                    fall * 100.0
                )));
            }
        }
        if recording {
            let q = solver.quality();
            let record = FrameQualityRecord { frame: f - body.recorded_from, q };
            if let Some(reason) = req.stop_if.and_then(|stop| stop(&record, &counts)) {
                return Err(SimulateError::Rejected(reason));
            }
            quality.push(record);
            let root = body.roots[f];
            for (cache, r) in caches.iter_mut().zip(&ranges) {
                cache.push_frames(&rel(&p[r.clone()], root)).map_err(|e| c3d_io::Error::new(req.out, e))?;
            }
            body_cache.push_frames(&rel(to, root)).map_err(|e| c3d_io::Error::new(req.out, e))?;
        }
        t_quality += t1.elapsed().as_secs_f64();
        progress(f + 1, total);
    }
    if timing {
        eprintln!(
            "timing: solver {t_step:.2} s (proximity {:.2} s, {} frames solved again), quality",
            solver.prox_seconds, solver.resolved_frames
        );
        eprintln!("timing: and recording {t_quality:.2} s, total {:.2} s", start.elapsed().as_secs_f64());
    }
    let report = Report {
        backend: match solver.backend() {
            Backend::Gpu => "gpu".into(),
            Backend::Cpu => "cpu".into(),
        },
        adapter: gpu.map(|g| g.adapter.to_string()),
        garment: name.clone(),
        garments: garments
            .iter()
            .map(|g| GarmentReport { name: g.name.clone(), vertices: g.mesh.positions.len(), fabric: g.fabric.clone() })
            .collect(),
        garment_vertices: points,
        body_vertices,
        frames_simulated: total,
        frames_recorded: recorded,
        substeps_per_frame: req.config.substeps,
        cg_iterations: req.config.cg_iterations.max(1),
        seconds: start.elapsed().as_secs_f64(),
        fabric: outer_fabric,
        quality,
    };
    let recorded_frames = body.recorded_from..body.recorded_from + recorded;
    Ok(Simulated {
        garments,
        caches,
        size_betas_grow: body.model.as_ref().map_or([true; 2], |m| m.size_betas_grow()),
        body_rest: body.frames[0].clone(),
        body_rest_root: body.roots[0],
        body_cache,
        poses: body.poses.get(recorded_frames.clone()).map(<[_]>::to_vec).unwrap_or_default(),
        roots: body.roots[recorded_frames].to_vec(),
        body_faces: body.faces,
        report,
        timings: Timings {
            body: t_body,
            outfit: t_outfit,
            solver: t_step,
            proximity: solver.prox_seconds,
            record: t_quality,
        },
    })
}

/// The last recorded frame of each garment over the body, front, side and
/// back.
pub fn preview(s: &Simulated) -> c3d_io::preview::Image {
    let last = |c: &c3d_io::PointCache| c.frame(c.samples().saturating_sub(1)).map(|f| f.to_vec()).unwrap_or_default();
    let shown: Vec<TriMesh> = s
        .garments
        .iter()
        .zip(&s.caches)
        .map(|(g, c)| TriMesh { positions: last(c), faces: g.mesh.faces.clone(), ..Default::default() })
        .collect();
    let layers: Vec<(&TriMesh, [f32; 3])> =
        shown.iter().enumerate().map(|(k, m)| (m, crate::outfit::PALETTE[k % crate::outfit::PALETTE.len()])).collect();
    crate::outfit::preview(&s.body_faces, &last(&s.body_cache), &layers)
}

fn write_sample(out: &Path, s: &Simulated) -> Result<(), SimulateError> {
    let (garments, caches, body_cache, report) = (&s.garments, &s.caches, &s.body_cache, &s.report);
    c3d_io::atomic::write_dir(out, None, c3d_io::atomic::Existing::RefuseUnlessEmpty, |dir| {
        for (g, cache) in garments.iter().zip(caches) {
            c3d_io::write_obj(dir.join(format!("{}.obj", g.name)), &crate::outfit::at_root(&g.mesh, s.body_rest_root))?;
            cache.write(dir.join(format!("{}.pc16", g.name)))?;
        }
        let body_mesh = crate::outfit::at_root(
            &TriMesh { positions: s.body_rest.clone(), faces: s.body_faces.clone(), ..Default::default() },
            s.body_rest_root,
        );
        c3d_io::write_obj(dir.join("Body.obj"), &body_mesh)?;
        body_cache.write(dir.join("Body.pc16"))?;
        c3d_io::preview::write_png(dir.join("preview.png"), &preview(s))?;
        let json = serde_json::to_string_pretty(report).map_err(|e| SimulateError::Input(e.to_string()))?;
        std::fs::write(dir.join("quality.json"), json).map_err(|e| c3d_io::Error::new(dir, e))?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A garment that drops 15 cm while the body stays, or moves with a
    /// body that moves, is measured as 15 cm and 0 cm of slide.
    #[test]
    fn slide_is_the_fall_relative_to_the_body() {
        let body: Vec<Vec3> = (0..50).map(|k| Vec3::new(0.01 * k as f32, 0.0, 1.0 + 0.01 * k as f32)).collect();
        let garment =
            TriMesh { positions: body.iter().map(|p| *p + Vec3::new(0.0, -0.02, 0.0)).collect(), ..Default::default() };
        let slide = Slide::new(&[&garment], &body);
        let dropped: Vec<Vec3> = garment.positions.iter().map(|p| *p - 0.15 * Vec3::Z).collect();
        let fall = slide.falls(std::iter::once(dropped.as_slice()), &body);
        assert!((fall[0] - 0.15).abs() < 1e-5, "{fall:?}");
        let lifted: Vec<Vec3> = body.iter().map(|p| *p + 0.3 * Vec3::Z).collect();
        let carried: Vec<Vec3> = garment.positions.iter().map(|p| *p + 0.3 * Vec3::Z).collect();
        let fall = slide.falls(std::iter::once(carried.as_slice()), &lifted);
        assert!(fall[0].abs() < 1e-5, "{fall:?}");
    }
}
