//! `c3d simulate`.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use c3d::sim::{Config, Fabric, Gpu};
use c3d::simulate::Dressing;
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};

use crate::human::{BodyArgs, MotionArgs};
use crate::Outcome;

#[derive(Clone, Copy, ValueEnum)]
pub enum BackendArg {
    /// A hardware GPU if there is one, else the CPU twin (on a software
    /// adapter such as lavapipe the twin is about 3x faster).
    Auto,
    Gpu,
    Cpu,
}

/// The solver's work per frame, as `simulate` and `dataset generate` take it.
#[derive(Args)]
pub struct SolverArgs {
    /// Solver substeps per frame.
    #[arg(long, default_value_t = Config::default().substeps, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub steps_per_frame: u32,
    /// Conjugate-gradient iterations per substep (the implicit solve's
    /// cap). Fewer are faster, and a released cloth's stretch settles
    /// slower: see the README's table of the CG cap.
    #[arg(long, default_value_t = Config::default().cg_iterations, value_parser = clap::value_parser!(u32).range(1..=500))]
    pub cg_iterations: u32,
}

#[derive(Args)]
pub struct SimulateArgs {
    /// Fabric preset: cotton, denim, leather, rubber or silk.
    #[arg(long, default_value = "cotton")]
    fabric: String,
    /// A custom fabric (TOML with the fields of c3d::sim::Fabric); overrides --fabric.
    #[arg(long, value_name = "FILE.toml")]
    fabric_file: Option<PathBuf>,
    /// A garment OBJ in the body's rest pose (default: a built-in skirt).
    /// Repeat it for an outfit, inner garment first: they are simulated
    /// together, each kept outside the one before it.
    #[arg(long, value_name = "FILE")]
    garment_obj: Vec<PathBuf>,
    /// A generated garment (its template on this body; a lower garment's
    /// waist is held to the body). Repeat for an outfit, inner first; these
    /// come before any --garment-obj.
    #[arg(long, value_enum)]
    garment: Vec<crate::outfit::KindArg>,
    /// An outfit written by `c3d outfit sample` (its gender and shape are
    /// used; the body runs the shape transition from β + γ to β first).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["garment", "garment_obj"])]
    outfit: Option<PathBuf>,
    /// A built-in motion name, an AMASS .npz or a CMU .bvh.
    #[arg(long, default_value = "walk")]
    motion: String,
    #[command(flatten)]
    motion_args: MotionArgs,
    #[command(flatten)]
    body: BodyArgs,
    /// Replace the body by this mesh (topology) ...
    #[arg(long, value_name = "FILE.obj", requires_all = ["collider_cache", "garment_obj"], conflicts_with_all = ["outfit", "garment"])]
    collider_obj: Option<PathBuf>,
    /// ... animated by this point cache (same vertex count and order).
    #[arg(long, value_name = "FILE.pc2", requires = "collider_obj")]
    collider_cache: Option<PathBuf>,
    /// Frames to record (default: the whole motion).
    #[arg(long)]
    frames: Option<usize>,
    /// Record the shape and pose transitions too, from the first simulated
    /// frame, with the body's cache beside them: the run replays frame for
    /// frame (in Blender: Body.pc16 and each garment's cache through Mesh
    /// Cache modifiers). --frames then counts from the first transition frame.
    #[arg(long)]
    record_transitions: bool,
    /// Solve the body's self-collisions on every frame, as `c3d dataset
    /// generate` does (a frame they can't be solved on is an error); off, the
    /// body is posed as the motion says, limbs through each other included.
    #[arg(long)]
    solve_self_collisions: bool,
    /// Vertex spacing of the built-in skirt, m (0.01 gives about 5k vertices, 0.005 about 20k).
    #[arg(long, default_value_t = 0.01, value_parser = spacing)]
    skirt_spacing: f32,
    #[command(flatten)]
    solver: SolverArgs,
    #[arg(long, value_enum, default_value = "auto")]
    backend: BackendArg,
    /// Also keep each garment from passing through itself (slow: a
    /// per-frame search over the garment's own triangles).
    #[arg(long)]
    self_contact: bool,
    /// Output folder (must not exist or be empty).
    #[arg(long, default_value = "out/sim")]
    out: PathBuf,
}

fn spacing(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if (0.002..=0.1).contains(&v) => Ok(v),
        _ => Err(format!("{s:?} is not a spacing in 0.002..=0.1 m")),
    }
}

/// The GPU for `backend` (`auto`: the CPU twin when there is none, or when
/// the best adapter is a software one), named on `w`.
pub fn device(backend: BackendArg, w: &mut dyn Write) -> anyhow::Result<Option<Gpu>> {
    let gpu = match backend {
        BackendArg::Gpu => {
            let g = Gpu::new()?;
            g.check_solver()?;
            Some(g)
        }
        BackendArg::Cpu => None,
        BackendArg::Auto => match Gpu::new().and_then(|g| g.check_solver().map(|()| g)) {
            Ok(g) if g.adapter.is_software() => {
                writeln!(
                    w,
                    "adapter {} is software; the CPU twin is faster there (--backend gpu to use it)",
                    g.adapter
                )?;
                None
            }
            Ok(g) => Some(g),
            Err(e) => {
                writeln!(w, "warning: {e}; using the CPU twin")?;
                None
            }
        },
    };
    match &gpu {
        Some(g) => writeln!(w, "adapter: {}", g.adapter)?,
        None => writeln!(w, "backend: cpu (the solver's CPU twin)")?,
    }
    Ok(gpu)
}

pub fn run(a: SimulateArgs, w: &mut dyn Write) -> anyhow::Result<Outcome> {
    let fabric = match &a.fabric_file {
        Some(f) => Fabric::from_toml_file(f)?,
        None => Fabric::preset(&a.fabric)?,
    };
    let gpu = device(a.backend, w)?;
    let outfit = a.outfit.as_deref().map(c3d::outfit::read_outfit).transpose()?;
    let (gender, shape) = match &outfit {
        Some(o) => (o.gender.parse::<c3d::Gender>()?, o.shape.clone()),
        None => (a.body.gender(), a.body.shape().to_vec()),
    };
    let garments =
        a.garment_obj.iter().map(|p| c3d::simulate::Garment::from_obj(p, &fabric)).collect::<Result<Vec<_>, _>>()?;
    let req = c3d::simulate::Request {
        self_collision: a.solve_self_collisions,
        stop_if: None,
        slide_limit: None,
        dressing: match &outfit {
            Some(o) => Dressing::Outfit(o.outfit.clone()),
            None if garments.is_empty() && a.garment.is_empty() => Dressing::Skirt { fabric, spacing: a.skirt_spacing },
            None => {
                Dressing::Garments { kinds: a.garment.iter().map(|&k| k.into()).collect(), fabric, meshes: garments }
            }
        },
        motion: a.motion_args.request(&a.motion),
        gender,
        shape: &shape,
        body_model: a.body.model_path(),
        collider: a.collider_obj.as_deref().zip(a.collider_cache.as_deref()),
        frames: a.frames,
        record_transitions: a.record_transitions,
        config: Config {
            substeps: a.solver.steps_per_frame,
            cg_iterations: a.solver.cg_iterations,
            self_contact: a.self_contact,
            ..Default::default()
        },
        out: &a.out,
    };
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} frames  {per_sec}  eta {eta}")
            .context("progress bar template")?,
    );
    let report = c3d::simulate::simulate(&req, gpu.as_ref(), &mut |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    });
    bar.finish_and_clear();
    let report = report?;
    let worst_inside = report.quality.iter().map(|q| q.q.inside_body).max().unwrap_or(0);
    let most = |f: fn(&c3d::sim::FrameQuality) -> f32| report.quality.iter().map(|q| f(&q.q)).fold(0.0, f32::max);
    let deepest = most(|q| q.deepest_inside);
    let (strain, p99, p999, mean) =
        (most(|q| q.max_strain), most(|q| q.p99_strain), most(|q| q.p999_strain), most(|q| q.mean_strain));
    let layers = report.quality.iter().map(|q| q.q.inside_inner).max().unwrap_or(0);
    let spanning = report.quality.iter().map(|q| q.q.spanning_edges).max().unwrap_or(0);
    let mut names: Vec<&str> = report.garments.iter().map(|g| g.fabric.name.as_str()).collect();
    names.dedup();
    let fabrics = names.join("+");
    writeln!(
        w,
        "simulated {} frames ({} recorded) of a {}-vertex {} in {} at {} substeps/frame: {:.1} s ({:.1} frames/s)",
        report.frames_simulated,
        report.frames_recorded,
        report.garment_vertices,
        report.garment,
        fabrics,
        report.substeps_per_frame,
        report.seconds,
        report.frames_simulated as f64 / report.seconds
    )?;
    writeln!(
        w,
        "quality: at most {worst_inside} vertices inside the body (winding number; deepest {:.1} mm), {layers} through an \
         inner garment, {spanning} edges spanning a limb; edge strain at most: mean {:.1}%, p99 {:.1}%, p99.9 {:.1}%, \
         max {:.1}%",
        deepest * 1000.0,
        mean * 100.0,
        p99 * 100.0,
        p999 * 100.0,
        strain * 100.0
    )?;
    let files: Vec<String> = report.garments.iter().map(|g| format!("{0}.obj, {0}.pc16, ", g.name)).collect();
    writeln!(w, "wrote {}/{{{}Body.obj, Body.pc16, quality.json, preview.png}}", a.out.display(), files.concat())?;
    Ok(Outcome::Success)
}
