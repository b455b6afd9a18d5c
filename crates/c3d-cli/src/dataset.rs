//! `c3d dataset generate | verify | merge`.

use std::io::Write;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use anyhow::Context;
use c3d::dataset::{Event, Options, Plan, Thresholds};
use clap::{Args, Subcommand};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::simulate::BackendArg;
use crate::Outcome;

#[derive(Subcommand)]
pub enum DatasetCmd {
    /// Generate samples in CLOTH3D's layout: <out>/{train,test}/<sample>/{info.mat, info.json,
    /// <Garment>.obj, <Garment>.pc16, quality.json, preview.png}, plus manifest.jsonl.
    #[command(after_help = "Examples:\n  c3d dataset generate --out samples --sequences 2\n  \
        c3d dataset generate --out big --sequences 1000 --seed 7 --jobs 2\n  \
        c3d dataset generate --out part3 --sequences 1000 --shard 3/8   # one of 8 machines\n  \
        c3d dataset generate --out mine --sequences 50 --motions ~/amass/CMU/01 --frames 120\n  \
        c3d dataset generate --out big --sequences 1000 --resume         # after a crash")]
    Generate(GenerateArgs),
    /// Check every sample of a dataset: PC16 headers and sizes, point counts against the OBJs,
    /// frame counts against info.mat, finite values within [-2, 2] m, info.mat's fields, a
    /// disjoint split, the manifest. Exits 1 on any problem.
    #[command(after_help = "Example:\n  c3d dataset verify samples")]
    Verify { dir: PathBuf },
    /// Print one draw of a run (slot, attempt), drawn again from its dataset.json, and the
    /// `c3d outfit sample` and `c3d simulate` commands that make it again, with the frame
    /// numbers the manifest's reasons use: how to look at a rejected draw.
    #[command(after_help = "Example:\n  c3d dataset draw samples --slot 0 --attempt 1")]
    Draw {
        dir: PathBuf,
        #[arg(long)]
        slot: usize,
        #[arg(long, default_value_t = 0)]
        attempt: u32,
    },
    /// Join the folders of `generate --shard i/n` runs (every i once) into one dataset.
    #[command(after_help = "Example:\n  c3d dataset merge part0 part1 --out full")]
    Merge {
        #[arg(required = true)]
        parts: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Args)]
pub struct GenerateArgs {
    /// Output folder (must be empty, or pass --resume).
    #[arg(long, default_value = "samples")]
    out: PathBuf,
    /// Samples to make (rejected draws are replaced).
    #[arg(long, default_value_t = 2)]
    sequences: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Recorded frames per sample, at most (CLOTH3D: 300) [default: 300, or 1 with --static]
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    frames: Option<u64>,
    /// Static samples (SVAE's training data): each outfit draped in the
    /// rest pose after the shape transition, with no motion (the body held
    /// still for the pose transition's second, then recorded)
    #[arg(long = "static", conflicts_with = "motions")]
    still: bool,
    /// Render each sample as it is written, inside its folder: comma-separated rgb, segm
    /// (<sample>.mkv and <sample>_segm.mkv, through ffmpeg), depth, normals, velocity (PNG
    /// sequences); see `c3d render`
    #[arg(long, value_name = "MODES")]
    renders: Option<String>,
    /// A folder of AMASS .npz / CMU .bvh motions (default: built-in motions).
    #[arg(long, value_name = "DIR")]
    motions: Option<PathBuf>,
    /// Samples simulated at once (CPU stages in parallel, one shared GPU).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=64))]
    jobs: u64,
    /// i/n: make only the slots s with s mod n = i (n machines, each one i).
    #[arg(long, default_value = "0/1", value_parser = parse_shard)]
    shard: (usize, usize),
    /// Continue a run in --out (same settings), skipping finished samples.
    #[arg(long)]
    resume: bool,
    /// No progress bars, only the summary.
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    solver: crate::simulate::SolverArgs,
    #[arg(long, value_enum, default_value = "auto")]
    backend: BackendArg,
    /// The user's female SMPL-layout .npz (with --body-model-male): the
    /// whole dataset is made on the user's models.
    #[arg(long, value_name = "FILE", requires = "body_model_male", conflicts_with = "body_models")]
    body_model_female: Option<PathBuf>,
    #[arg(long, value_name = "FILE", requires = "body_model_female")]
    body_model_male: Option<PathBuf>,
    /// A folder holding both models: one .npz named *female* and one *male*
    /// (SMPL's SMPL_FEMALE.npz and SMPL_MALE.npz).
    #[arg(long, value_name = "DIR", conflicts_with = "body_model_male")]
    body_models: Option<PathBuf>,
}

fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("{s:?} is not i/n with 0 <= i < n");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n) = (i.trim().parse::<usize>().map_err(|_| bad())?, n.trim().parse::<usize>().map_err(|_| bad())?);
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

pub fn run(cmd: DatasetCmd, w: &mut dyn Write) -> anyhow::Result<Outcome> {
    match cmd {
        DatasetCmd::Generate(a) => generate(a, w),
        DatasetCmd::Verify { dir } => {
            let v = c3d::dataset::verify(&dir)?;
            if dir.join("dataset.json").exists() && dir.join("manifest.jsonl").exists() {
                print_acceptance(&c3d::dataset::acceptance(&dir)?, w)?;
            }
            for p in &v.problems {
                writeln!(w, "problem: {p}")?;
            }
            writeln!(
                w,
                "{}: {} samples, {} garments, {} frames; {} problems",
                dir.display(),
                v.samples,
                v.garments,
                v.frames,
                v.problems.len()
            )?;
            Ok(if v.problems.is_empty() {
                Outcome::Success
            } else {
                Outcome::Failed { path: dir, reason: format!("{} problems", v.problems.len()) }
            })
        }
        DatasetCmd::Draw { dir, slot, attempt } => {
            let (plan, d) = c3d::dataset::redraw(&dir, slot, attempt)?;
            print_draw(&plan, &d, w)?;
            Ok(Outcome::Success)
        }
        DatasetCmd::Merge { parts, out } => {
            let n = c3d::dataset::merge(&parts, &out)?;
            writeln!(w, "merged {} parts: {n} samples in {}", parts.len(), out.display())?;
            Ok(Outcome::Success)
        }
    }
}

/// `dataset draw`: the draw, then the commands that make it again.
fn print_draw(plan: &Plan, d: &c3d::dataset::Draw, w: &mut dyn Write) -> anyhow::Result<()> {
    let gender = match d.gender {
        c3d::Gender::Female => "female",
        c3d::Gender::Male => "male",
    };
    let shape = d.shape.iter().map(|b| b.to_string()).collect::<Vec<_>>().join(",");
    writeln!(w, "slot {} attempt {}: {} ({}), draw seed {}", d.slot, d.attempt, d.sample, d.sequence, d.seed)?;
    writeln!(w, "  {gender}, β = [{shape}], zrot {}", d.zrot)?;
    writeln!(w, "  outfit seed {}, tightness {:?}", d.outfit.seed, d.outfit.tightness)?;
    let tag = format!("draw-{}-{}", d.slot, d.attempt);
    let body = match &plan.body_models {
        Some(m) => format!(" --body-model {}", m.path(d.gender).display()),
        None => String::new(),
    };
    writeln!(w, "again (the frames as the manifest numbers them; zrot only turns the written files):")?;
    writeln!(
        w,
        "  c3d outfit sample --seed {} --gender {gender} --shape={shape}{body} --out {tag}/outfit",
        d.outfit.seed
    )?;
    let motion = match &d.motion {
        c3d::dataset::MotionSource::Builtin { name, speed, amplitude, seed, seconds } => {
            format!("--motion {name} --speed {speed} --amplitude {amplitude} --seed {seed} --seconds {seconds}")
        }
        c3d::dataset::MotionSource::File { file, chunk } => {
            writeln!(w, "  (the motion is 300-frame chunk {chunk} of {file}; simulate takes the file's first)")?;
            format!("--motion {file}")
        }
    };
    writeln!(
        w,
        "  c3d simulate --outfit {tag}/outfit {motion} --frames {} --steps-per-frame {} --cg-iterations {} --solve-self-collisions --out {tag}/sim",
        plan.frames, plan.substeps, plan.cg_iterations
    )?;
    Ok(())
}

fn generate(a: GenerateArgs, w: &mut dyn Write) -> anyhow::Result<Outcome> {
    let opts = Options {
        out: &a.out,
        plan: Plan {
            seed: a.seed,
            sequences: a.sequences,
            frames: a.frames.unwrap_or(if a.still { 1 } else { 300 }) as usize,
            motions: a.motions.clone(),
            substeps: a.solver.steps_per_frame,
            cg_iterations: a.solver.cg_iterations,
            body_models: match (&a.body_model_female, &a.body_model_male, &a.body_models) {
                (Some(f), Some(m), _) => Some(c3d::dataset::BodyModels { female: f.clone(), male: m.clone() }),
                (_, _, Some(dir)) => Some(c3d::dataset::BodyModels::in_folder(dir)?),
                _ => None,
            },
            still: a.still,
            renders: a.renders.as_deref().map(c3d::render::Mode::parse_list).transpose()?.unwrap_or_default(),
        },
        shard: a.shard,
        jobs: a.jobs as usize,
        resume: a.resume,
        thresholds: Thresholds::default(),
        render_gpu: None,
    };
    if let Some(m) = &opts.plan.body_models {
        // Before the device: a bad model file is reported at once.
        c3d::io::read_body_model(&m.female)?;
        c3d::io::read_body_model(&m.male)?;
    }
    let gpu = crate::simulate::device(a.backend, w)?;
    // Renders run on a GPU adapter even where the solver runs on the CPU
    // twin (lavapipe renders faster than the CPU preview rasteriser).
    let render_device = match (&gpu, opts.plan.renders.is_empty()) {
        (None, false) => Some(c3d::sim::Gpu::new()?),
        _ => None,
    };
    let opts = Options {
        render_gpu: if opts.plan.renders.is_empty() { None } else { gpu.as_ref().or(render_device.as_ref()) },
        ..opts
    };
    let bars = MultiProgress::with_draw_target(if a.quiet {
        ProgressDrawTarget::hidden()
    } else {
        ProgressDrawTarget::stderr()
    });
    let total = bars.add(ProgressBar::new(0));
    total.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} samples  {msg}  eta {eta}").context("progress template")?,
    );
    let frames_style = ProgressStyle::with_template("  {prefix} {bar:30} {pos}/{len} frames  {per_sec}")
        .context("progress template")?;
    let per_slot: Mutex<std::collections::HashMap<usize, ProgressBar>> = Mutex::default();
    let start = Instant::now();
    let (done, rejected) = (Mutex::new(0usize), Mutex::new(0usize));
    let resumed: Mutex<Option<String>> = Mutex::default();
    // Stage totals over the accepted samples, and the time rejected draws took.
    let stages = Mutex::new((c3d::simulate::Timings::default(), 0.0f64, 0.0f64));
    let on = |e: Event| match e {
        Event::Planned { todo, done: before } => {
            total.set_length((todo + before) as u64);
            total.set_position(before as u64);
        }
        Event::Frame { slot, done, total: n } => {
            let mut map = per_slot.lock().unwrap_or_else(|p| p.into_inner());
            let bar = map.entry(slot).or_insert_with(|| {
                let b = bars.insert_from_back(0, ProgressBar::new(n as u64));
                b.set_style(frames_style.clone());
                b.set_prefix(format!("slot {slot}"));
                b
            });
            bar.set_length(n as u64);
            bar.set_position(done as u64);
        }
        Event::Done { slot, sample, timings, write, .. } => {
            {
                let mut st = stages.lock().unwrap_or_else(|p| p.into_inner());
                st.0 += timings;
                st.1 += write;
            }
            if let Some(b) = per_slot.lock().unwrap_or_else(|p| p.into_inner()).remove(&slot) {
                b.finish_and_clear();
            }
            let n = {
                let mut d = done.lock().unwrap_or_else(|p| p.into_inner());
                *d += 1;
                *d
            };
            total.inc(1);
            let hours = start.elapsed().as_secs_f64() / 3600.0;
            total.set_message(format!("{:.1} samples/hour, last {sample}", n as f64 / hours.max(1e-9)));
        }
        Event::Rejected { slot, attempt, reason, seconds } => {
            *rejected.lock().unwrap_or_else(|p| p.into_inner()) += 1;
            stages.lock().unwrap_or_else(|p| p.into_inner()).2 += seconds;
            if let Some(b) = per_slot.lock().unwrap_or_else(|p| p.into_inner()).remove(&slot) {
                b.finish_and_clear();
            }
            let _ = bars.println(format!("slot {slot} attempt {attempt} rejected: {reason}"));
        }
        Event::Resumed { done, rejected, temporaries, cut_bytes } => {
            let cut =
                if cut_bytes > 0 { format!("; dropped a {cut_bytes}-byte line cut by a kill") } else { String::new() };
            let line = format!(
                "resumed: {done} slots already finished, {rejected} draws already rejected; removed {temporaries} \
                 unfinished samples{cut}"
            );
            let _ = bars.println(&line);
            *resumed.lock().unwrap_or_else(|p| p.into_inner()) = Some(line);
        }
        Event::Skipped { file, reason } => {
            let _ = bars.println(format!("skipped {}: {reason}", file.display()));
        }
    };
    let added = c3d::dataset::generate(&opts, gpu.as_ref(), &on);
    total.finish_and_clear();
    // The library names its fields; here they become flags.
    let added = added.map_err(|e| match e {
        c3d::dataset::DatasetError::NotEmpty(p) => {
            anyhow::anyhow!("{}: the output folder is not empty; pass --resume to continue the run in it", p.display())
        }
        c3d::dataset::DatasetError::OtherSettings(what) => anyhow::anyhow!("{what}; --resume needs the same ones"),
        e => e.into(),
    })?;
    let failed = added.iter().filter(|e| e.status == c3d::dataset::Status::Failed).count();
    let done = done.into_inner().unwrap_or_else(|p| p.into_inner());
    let rejected = rejected.into_inner().unwrap_or_else(|p| p.into_inner());
    let secs = start.elapsed().as_secs_f64();
    if let Some(line) = resumed.into_inner().unwrap_or_else(|p| p.into_inner()) {
        writeln!(w, "{line}")?;
    }
    writeln!(
        w,
        "made {done} samples in {secs:.1} s ({:.1} samples/hour), {rejected} draws rejected and replaced",
        done as f64 * 3600.0 / secs.max(1e-9)
    )?;
    let (t, write, wasted) = stages.into_inner().unwrap_or_else(|p| p.into_inner());
    writeln!(
        w,
        "time by stage (accepted samples): body {:.1} s, outfit {:.1} s, solver {:.1} s (of which body proximity {:.1} s), \
         quality and recording {:.1} s, writing {write:.1} s; rejected draws {wasted:.1} s",
        t.body, t.outfit, t.solver, t.proximity, t.record
    )?;
    writeln!(
        w,
        "look at {}/train and {}/test (preview.png in each sample), {}/manifest.jsonl",
        a.out.display(),
        a.out.display(),
        a.out.display()
    )?;
    writeln!(w, "check with: c3d dataset verify {}", a.out.display())?;
    if opts.plan.renders.is_empty() {
        writeln!(
            w,
            "no videos: CLOTH3D's frame extractor wants <sample>.mkv and <sample>_segm.mkv (c3d render SAMPLE, or \
             --renders rgb,segm)"
        )?;
    }
    if failed > 0 {
        return Ok(Outcome::Failed {
            path: a.out.join("manifest.jsonl"),
            reason: format!("{failed} slots had every draw rejected"),
        });
    }
    Ok(Outcome::Success)
}

#[derive(Subcommand)]
pub enum ExportCmd {
    /// One sample as an animated .glb: the body re-posed from info.mat and each garment from its
    /// PC16, in world coordinates (frames as morph targets, switched by one animation). Opens
    /// in Blender (File > Import > glTF 2.0) and three.js (GLTFLoader).
    #[command(after_help = "Example:\n  c3d export gltf samples/train/walk00000_s0 --out walk.glb")]
    Gltf {
        sample: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// The SMPL-layout .npz the sample was made with (default: c3d's open body).
        #[arg(long, value_name = "FILE")]
        body_model: Option<PathBuf>,
    },
}

pub fn export(cmd: ExportCmd, w: &mut dyn Write) -> anyhow::Result<Outcome> {
    match cmd {
        ExportCmd::Gltf { sample, out, body_model } => {
            let model = body_model.as_deref().map(c3d::io::read_body_model).transpose()?;
            let (meshes, frames) = c3d::export::gltf(&sample, &out, model.as_ref())?;
            writeln!(w, "wrote {} ({meshes} meshes, {frames} frames)", out.display())?;
            Ok(Outcome::Success)
        }
    }
}

/// The acceptance table `verify` prints: draws, rejections by reason, and
/// drawn against accepted shares by motion, gender and garment.
fn print_acceptance(a: &c3d::dataset::Acceptance, w: &mut dyn Write) -> anyhow::Result<()> {
    let pct = |n: usize, of: usize| 100.0 * n as f64 / of.max(1) as f64;
    let accepted = a.draws - a.rejected;
    writeln!(
        w,
        "draws: {}, accepted {accepted}, rejected {} ({:.1} %)",
        a.draws,
        a.rejected,
        pct(a.rejected, a.draws)
    )?;
    for (kind, n) in &a.reasons {
        writeln!(w, "  rejected for {kind}: {n}")?;
    }
    for (title, map) in [("motion", &a.motions), ("gender", &a.genders), ("garment", &a.garments)] {
        writeln!(w, "{title:<12} drawn accepted  kept   share drawn  share accepted")?;
        for (k, t) in map {
            writeln!(
                w,
                "  {k:<10} {:>5} {:>8} {:>5.0} % {:>9.1} % {:>12.1} %",
                t.drawn,
                t.accepted,
                pct(t.accepted, t.drawn),
                pct(t.drawn, a.draws),
                pct(t.accepted, accepted)
            )?;
        }
    }
    let (gap, what) = a.worst_shift();
    // Every share accepted as drawn leaves no value to name.
    let named = if what.is_empty() { String::new() } else { format!(" ({what})") };
    writeln!(w, "largest shift from the drawn mix: {gap:.1} percentage points{named}")?;
    Ok(())
}
