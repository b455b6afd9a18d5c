//! `c3d dataset`: the paper's generation algorithm (supplementary §7.1,
//! HUMAN → OUTFIT → SIMULATION) over many sequences, written in CLOTH3D's
//! layout (`shared/reference/formats.md`).
//!
//! **Slots and attempts.** A dataset of N sequences has slots 0..N. Slot s,
//! attempt a draws everything from one seed, `mix(seed, s, a)`: gender
//! (female:male 2:1), β uniform in [−3, 3]¹⁰, zrot uniform in (−π, π], a
//! motion, an outfit. A rejected attempt is followed by attempt a + 1, so
//! N slots give N samples; the same seed gives the same samples, in any
//! order, on any number of machines (`--shard i/n` takes the slots with
//! s mod n = i).
//!
//! **Motions.** Without `--motions`, a built-in motion with random tempo,
//! amplitude and variation seed, `frames` long; its sequence is named
//! `<motion><slot>`. With `--motions DIR`, every `.npz` (AMASS) and `.bvh`
//! (CMU) file there, in name order, is resampled to 30 fps and split into
//! 300-frame chunks (`<file>_s<k>`); slot s takes chunk s mod (chunks), and
//! a repeat of a chunk gets `_v<r>`. A file that can't be read is skipped
//! and the manifest says why.
//!
//! **Splits.** 80/20 train/test by source sequence (a hash of its name), so
//! no sequence appears in both.
//!
//! **Rejection** (see [`Thresholds`]): an unsolvable body self-collision, an
//! unstable solver, or a quality report past the thresholds on any recorded
//! frame.
//!
//! **Crash safety.** Each sample is written to `<out>/.tmp-*` and renamed
//! into `<out>/<split>/<sample>`; then a line is appended to
//! `<out>/manifest.jsonl`. A killed run leaves only whole samples and
//! temporary folders, which `--resume` removes.

mod draw;
mod manifest;
mod merge;
mod report;
mod sample;
pub use sample::{info_vars, InfoVars};
mod thresholds;
mod training;
mod verify;

pub use draw::{mix, split_of, Draw, MotionSource};
pub use manifest::{manifest, sort_entries, Entry, Status};
pub use merge::merge;
pub use report::{acceptance, reason_kind, redraw, Acceptance, Tally};
pub use thresholds::{frame_problem, Thresholds};
pub use training::{export_training, register_dataset, Exported, Registered, Rows, CLIP, GARMENT_TYPES};
pub use verify::{verify, Problem, Verified};

use draw::*;
use manifest::*;
use sample::*;
use verify::samples_of;

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use c3d_core::body::{Gender, Theta};
use c3d_core::glam::{Mat3, Vec3};
use c3d_core::motion::{procedural, Motion, CHUNK_FRAMES, FPS};
use c3d_garment::outfit::{OutfitParams, Texture};
use c3d_io::mat::MatValue;
use c3d_sim::solver::Config;
use c3d_sim::{Fabric, Gpu};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use crate::human::MotionRequest;
use crate::simulate::{Dressing, Request, SimulateError, Simulated};

/// Attempts per slot before it is given up.
pub const MAX_ATTEMPTS: u32 = 8;

/// What to generate.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct Plan {
    pub seed: u64,
    pub sequences: usize,
    /// Recorded frames per sample, at most.
    pub frames: usize,
    /// `--motions DIR`.
    pub motions: Option<PathBuf>,
    pub substeps: u32,
    /// The implicit solve's conjugate-gradient iterations per substep
    /// (`--cg-iterations`). A dataset made before this setting existed
    /// used the solver's default, which is what its record reads as.
    #[serde(default = "default_cg_iterations")]
    pub cg_iterations: u32,
    /// The user's SMPL-layout models (default: c3d's open body).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body_models: Option<BodyModels>,
    /// Static samples (`--static`; paper §4, SVAE's data): each outfit
    /// draped in the rest pose after the shape transition, the body held
    /// still ([`procedural::REST`]) instead of a drawn motion.
    #[serde(default, rename = "static", skip_serializing_if = "std::ops::Not::not")]
    pub still: bool,
    /// `--renders`: each sample is rendered in these modes as it is
    /// written, inside its atomic folder ([`crate::render`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub renders: Vec<crate::render::Mode>,
}

fn default_cg_iterations() -> u32 {
    Config::default().cg_iterations
}

/// A pair of SMPL-layout body models, one per gender: the whole dataset
/// (shapes, poses, self-collision, garments) is made on them.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct BodyModels {
    pub female: PathBuf,
    pub male: PathBuf,
}

impl BodyModels {
    pub fn path(&self, g: Gender) -> &Path {
        if g == Gender::Male {
            &self.male
        } else {
            &self.female
        }
    }

    /// The two `.npz` files in `dir` whose names say female and male (as
    /// SMPL's `SMPL_FEMALE.npz` and `SMPL_MALE.npz` do), case aside.
    pub fn in_folder(dir: &Path) -> Result<BodyModels, DatasetError> {
        let mut female = Vec::new();
        let mut male = Vec::new();
        for e in std::fs::read_dir(dir).map_err(io_err(dir))?.flatten() {
            let name = e.file_name().to_string_lossy().to_lowercase();
            if !name.ends_with(".npz") {
                continue;
            }
            if name.contains("female") {
                female.push(e.path());
            } else if name.contains("male") {
                male.push(e.path());
            }
        }
        female.sort();
        male.sort();
        match (female.as_slice(), male.as_slice()) {
            ([f], [m]) => Ok(BodyModels { female: f.clone(), male: m.clone() }),
            (f, m) => Err(DatasetError::Input(format!(
                "{}: want one .npz named *female* and one named *male*, found {} and {}",
                dir.display(),
                f.len(),
                m.len()
            ))),
        }
    }

    /// The models' names for info.json: their file names.
    fn name(&self, g: Gender) -> String {
        self.path(g).file_name().map_or_else(|| self.path(g).display().to_string(), |n| n.to_string_lossy().into())
    }
}

/// How to run it.
pub struct Options<'a> {
    pub out: &'a Path,
    pub plan: Plan,
    /// `(i, n)`: this run makes the slots with s mod n = i.
    pub shard: (usize, usize),
    pub jobs: usize,
    pub resume: bool,
    pub thresholds: Thresholds,
    /// The device that renders `plan.renders` (any adapter: the solver may
    /// run on the CPU twin while a software GPU renders).
    pub render_gpu: Option<&'a Gpu>,
}

/// Progress, for the CLI's bars.
pub enum Event<'a> {
    /// How many slots this run has to do, and how many are done already.
    Planned {
        todo: usize,
        done: usize,
    },
    Frame {
        slot: usize,
        done: usize,
        total: usize,
    },
    /// A sample written: its wall time, by stage, and the writing's.
    Done {
        slot: usize,
        sample: &'a str,
        seconds: f64,
        timings: crate::simulate::Timings,
        write: f64,
    },
    /// A draw rejected after `seconds` of work.
    Rejected {
        slot: usize,
        attempt: u32,
        reason: &'a str,
        seconds: f64,
    },
    Skipped {
        file: &'a Path,
        reason: &'a str,
    },
    /// What `--resume` found: slots done (or failed) and rejected draws in
    /// the manifest, temporary folders removed, and the bytes of a line cut
    /// by a kill that were dropped.
    Resumed {
        done: usize,
        rejected: usize,
        temporaries: usize,
        cut_bytes: u64,
    },
}

#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error(transparent)]
    File(#[from] c3d_io::Error),
    /// The output folder holds a run and `resume` is off.
    #[error("{}: the output folder is not empty (resume continues the run in it)", .0.display())]
    NotEmpty(PathBuf),
    /// `resume` on a run made with another plan or shard.
    #[error("{0}; resuming needs the same ones")]
    OtherSettings(String),
    #[error("{0}")]
    Input(String),
    #[error(transparent)]
    Simulate(#[from] SimulateError),
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> DatasetError + '_ {
    move |e| DatasetError::File(c3d_io::Error::new(path, e))
}

/// The dataset's own record (`dataset.json`), checked on `--resume`.
#[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug)]
struct DatasetJson {
    c3d_version: String,
    plan: Plan,
    shard: [usize; 2],
}

/// Runs `opts`; returns the manifest entries this run added.
pub fn generate(opts: &Options, gpu: Option<&Gpu>, on: &(dyn Fn(Event) + Sync)) -> Result<Vec<Entry>, DatasetError> {
    let out = opts.out;
    let (i, n) = opts.shard;
    if n == 0 || i >= n {
        return Err(DatasetError::Input(format!("shard {i}/{n}: want i/n with i < n")));
    }
    if opts.plan.frames == 0 {
        return Err(DatasetError::Input("frames must be at least 1".into()));
    }
    if opts.plan.still && opts.plan.motions.is_some() {
        return Err(DatasetError::Input("--static holds the rest pose; it takes no --motions".into()));
    }
    if !opts.plan.renders.is_empty() && opts.render_gpu.is_none() {
        return Err(DatasetError::Input("renders need a GPU adapter to render on".into()));
    }
    if let Some(m) = &opts.plan.body_models {
        // Read both up front: a bad file is one error, not eight rejections per slot.
        for g in [Gender::Female, Gender::Male] {
            c3d_io::read_body_model(m.path(g))?;
        }
    }
    let record = DatasetJson { c3d_version: env!("CARGO_PKG_VERSION").into(), plan: opts.plan.clone(), shard: [i, n] };
    let record_path = out.join("dataset.json");
    let non_empty = out.exists() && std::fs::read_dir(out).map_err(io_err(out))?.next().is_some();
    if non_empty && !opts.resume {
        return Err(DatasetError::NotEmpty(out.to_path_buf()));
    }
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    if non_empty {
        let text = std::fs::read_to_string(&record_path).map_err(io_err(&record_path))?;
        let old: DatasetJson =
            serde_json::from_str(&text).map_err(|e| DatasetError::Input(format!("{}: {e}", record_path.display())))?;
        if old.plan != record.plan || old.shard != record.shard {
            return Err(DatasetError::OtherSettings(format!(
                "{}: made with other settings ({:?}, shard {:?})",
                record_path.display(),
                old.plan,
                old.shard
            )));
        }
    } else {
        let json = serde_json::to_string_pretty(&record).map_err(|e| DatasetError::Input(e.to_string()))?;
        std::fs::write(&record_path, json).map_err(io_err(&record_path))?;
    }
    let manifest_path = out.join("manifest.jsonl");
    let (previous, cut_bytes) = resume_manifest(&manifest_path)?;
    if non_empty {
        // Temporary folders of a killed run.
        let mut temporaries = 0;
        for e in std::fs::read_dir(out).map_err(io_err(out))?.flatten() {
            if e.file_name().to_string_lossy().starts_with(".tmp-") {
                std::fs::remove_dir_all(e.path()).map_err(io_err(&e.path()))?;
                temporaries += 1;
            }
        }
        let count = |status: Status| previous.iter().filter(|e| e.status == status).count();
        on(Event::Resumed {
            done: count(Status::Done) + count(Status::Failed),
            rejected: count(Status::Rejected),
            temporaries,
            cut_bytes,
        });
    }
    let file =
        std::fs::OpenOptions::new().create(true).append(true).open(&manifest_path).map_err(io_err(&manifest_path))?;
    let manifest = Manifest { file: Mutex::new(file), path: manifest_path.clone() };
    let (chunks, skipped) = match &opts.plan.motions {
        Some(dir) => read_motions(dir)?,
        None => (Vec::new(), Vec::new()),
    };
    let mut added = Vec::new();
    for (file, reason) in &skipped {
        on(Event::Skipped { file, reason });
        let e = Entry {
            status: Status::Skipped,
            file: Some(file.to_string_lossy().into_owned()),
            reason: Some(reason.clone()),
            ..Default::default()
        };
        if !previous.contains(&e) {
            manifest.append(&e)?;
            added.push(e);
        }
    }
    if let (Some(dir), true) = (&opts.plan.motions, chunks.is_empty()) {
        return Err(DatasetError::Input(format!(
            "{}: no readable .npz or .bvh motion (see {})",
            dir.display(),
            manifest_path.display()
        )));
    }
    let slots: Vec<usize> = (0..opts.plan.sequences).filter(|s| s % n == i).collect();
    let finished = |s: usize| {
        previous.iter().any(|e| e.slot == Some(s) && (e.status == Status::Done || e.status == Status::Failed))
    };
    let todo: Vec<usize> = slots.iter().copied().filter(|&s| !finished(s)).collect();
    on(Event::Planned { todo: todo.len(), done: slots.len() - todo.len() });
    let added = Mutex::new(added);
    let first_error: Mutex<Option<DatasetError>> = Mutex::new(None);
    let record = |e: Entry| -> Result<(), DatasetError> {
        manifest.append(&e)?;
        added.lock().unwrap_or_else(|p| p.into_inner()).push(e);
        Ok(())
    };
    let run_slot = |slot: usize| -> Result<(), DatasetError> {
        let rejected_before = previous
            .iter()
            .filter(|e| e.slot == Some(slot) && e.status == Status::Rejected)
            .filter_map(|e| e.attempt)
            .max();
        let start = rejected_before.map_or(0, |a| a + 1);
        for attempt in start..MAX_ATTEMPTS {
            let (d, loaded) = draw(&opts.plan, &chunks, slot, attempt);
            let t0 = Instant::now();
            let result = simulate_draw(&d, loaded, &opts.plan, &opts.thresholds, out, gpu, &mut |done, total| {
                on(Event::Frame { slot, done, total })
            });
            let reason = match result {
                Ok(s) => {
                    let t1 = Instant::now();
                    write_sample(out, &d, &s, &opts.plan, &opts.thresholds, opts.render_gpu)?;
                    let write = t1.elapsed().as_secs_f64();
                    record(Entry {
                        slot: Some(slot),
                        attempt: Some(attempt),
                        status: Status::Done,
                        sample: Some(d.sample.clone()),
                        split: Some(split_of(&d.sequence).into()),
                        sequence: Some(d.sequence.clone()),
                        ..Default::default()
                    })?;
                    let seconds = t0.elapsed().as_secs_f64();
                    on(Event::Done { slot, sample: &d.sample, seconds, timings: s.timings, write });
                    return Ok(());
                }
                Err(SimulateError::Rejected(r)) => r,
                Err(SimulateError::Sim(e)) => format!("solver: {e}"),
                Err(e) => return Err(e.into()),
            };
            on(Event::Rejected { slot, attempt, reason: &reason, seconds: t0.elapsed().as_secs_f64() });
            record(Entry {
                slot: Some(slot),
                attempt: Some(attempt),
                status: Status::Rejected,
                sample: Some(d.sample.clone()),
                sequence: Some(d.sequence.clone()),
                reason: Some(reason),
                ..Default::default()
            })?;
        }
        record(Entry {
            slot: Some(slot),
            status: Status::Failed,
            reason: Some(format!("all {MAX_ATTEMPTS} attempts rejected")),
            ..Default::default()
        })?;
        Ok(())
    };
    // `jobs` workers take the slots in order; each sample's CPU stages use
    // rayon inside, and all share the one GPU.
    let next = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..opts.jobs.max(1).min(todo.len().max(1)) {
            scope.spawn(|| loop {
                if first_error.lock().unwrap_or_else(|p| p.into_inner()).is_some() {
                    return;
                }
                let k = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let Some(&slot) = todo.get(k) else { return };
                if let Err(e) = run_slot(slot) {
                    first_error.lock().unwrap_or_else(|p| p.into_inner()).get_or_insert(e);
                }
            });
        }
    });
    if let Some(e) = first_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e);
    }
    Ok(added.into_inner().unwrap_or_else(|p| p.into_inner()))
}

/// The simulation request of draw `d`.
fn request<'a>(
    d: &'a Draw,
    loaded: Option<Motion>,
    plan: &'a Plan,
    stop_if: Option<crate::simulate::StopIf<'a>>,
    slide: Option<f32>,
    out: &'a Path,
) -> Request<'a> {
    let (source, params) = match &d.motion {
        MotionSource::Builtin { name, speed, amplitude, seed, seconds } => (
            name.as_str(),
            procedural::Params {
                speed: *speed,
                amplitude: *amplitude,
                seed: *seed,
                seconds: *seconds,
                ..Default::default()
            },
        ),
        MotionSource::File { file, .. } => (file.as_str(), procedural::Params::default()),
    };
    let mut motion = MotionRequest::new(source);
    motion.params = params;
    motion.loaded = loaded;
    Request {
        dressing: Dressing::Outfit(d.outfit.clone()),
        motion,
        gender: d.gender,
        shape: &d.shape,
        body_model: plan.body_models.as_ref().map(|m| m.path(d.gender)),
        collider: None,
        frames: Some(plan.frames),
        record_transitions: false,
        config: Config { substeps: plan.substeps, cg_iterations: plan.cg_iterations, ..Default::default() },
        self_collision: true,
        stop_if,
        slide_limit: slide,
        out,
    }
}

#[allow(clippy::too_many_arguments)]
fn simulate_draw(
    d: &Draw,
    loaded: Option<Motion>,
    plan: &Plan,
    thresholds: &Thresholds,
    out: &Path,
    gpu: Option<&Gpu>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Simulated, SimulateError> {
    let stop: crate::simulate::StopIf = &|q, counts| frame_problem(q, counts, thresholds);
    crate::simulate::run(&request(d, loaded, plan, Some(stop), Some(thresholds.slide), out), gpu, progress)
}

/// The plan a dataset folder was made with (its dataset.json).
pub fn plan_of(dir: &Path) -> Result<Plan, DatasetError> {
    Ok(report::read_record(dir)?.0.plan)
}

/// What slot `slot` draws at attempt `attempt` under `plan` with built-in
/// motions (for a dataset's own plan, [`redraw`] reads it from its folder).
pub fn draw_builtin(plan: &Plan, slot: usize, attempt: u32) -> Draw {
    draw(plan, &[], slot, attempt).0
}

/// The body stage of slot `slot`, attempt `attempt` alone (built-in
/// motions): its draw, posed through the transitions and the motion with
/// body self-collisions solved, no cloth. Returns the draw's motion name
/// and, when the body stage rejects it, why. For measuring how much of
/// the motion mix rejection keeps, cheaply.
pub fn body_stage(plan: &Plan, slot: usize, attempt: u32) -> Result<(String, Option<String>), DatasetError> {
    let (d, loaded) = draw(plan, &[], slot, attempt);
    let name = match &d.motion {
        MotionSource::Builtin { name, .. } => name.clone(),
        MotionSource::File { file, .. } => file.clone(),
    };
    let out = Path::new(".");
    match crate::simulate::pose_body(&request(&d, loaded, plan, None, None, out)) {
        Ok(()) => Ok((name, None)),
        Err(SimulateError::Rejected(r)) => Ok((name, Some(r))),
        Err(e) => Err(e.into()),
    }
}
