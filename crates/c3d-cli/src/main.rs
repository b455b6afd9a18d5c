//! `c3d`: a thin command line over the `c3d` library. It parses, calls the
//! library, and prints. Exit codes follow ripgrep's convention: 0 success;
//! 1 when a check finds problems (`dataset verify`, `pc16 diff`, or a
//! `dataset generate` that ends with slots whose every draw was rejected);
//! 2 for errors, printed once as `error: <path>: <reason>`, and usage
//! errors (clap). A closed pipe exits 0.

mod dataset;
mod human;
mod model;
mod outfit;
mod pc16;
mod render;
mod simulate;

use std::io::{self, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "c3d",
    version,
    about = "CLOTH3D-style data of clothed 3D humans",
    after_help = "Exit codes: 0 success; 1 a check found problems (dataset verify, pc16 diff, a dataset with \
        failed slots); 2 an error (one line: error: <path>: <reason>) or a usage error."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Inspect, convert, compare and demo PC2/PC16 point caches.
    #[command(subcommand)]
    Pc16(pc16::Pc16),
    /// Write a posed body as OBJ: rest pose, or one frame of a motion.
    #[command(
        after_help = "Examples:\n  c3d body --out body.obj\n  \
        c3d body --gender male --shape 1.5,-0.5 --motion walk --frame 30 --out walk30.obj\n  \
        c3d body --body-model SMPL_FEMALE.npz --motion 01_01.bvh --frame 10 --out smpl.obj\n  \
        c3d body export-model --gender female --out model_f.pkl",
        args_conflicts_with_subcommands = true,
        subcommand_negates_reqs = true
    )]
    Body {
        #[command(subcommand)]
        export: Option<human::BodyCmd>,
        #[command(flatten)]
        body: human::BodyArgs,
        /// A built-in motion name, an AMASS .npz or a CMU .bvh.
        #[arg(long)]
        motion: Option<String>,
        /// Frame of the motion (at 30 fps).
        #[arg(long)]
        frame: Option<usize>,
        #[command(flatten)]
        motion_args: human::MotionArgs,
        // Optional only for the derive's sake: clap requires it unless a
        // subcommand is given.
        #[arg(long, required = true)]
        out: Option<PathBuf>,
    },
    /// Simulate a garment on a moving body and write a CLOTH3D-style sample.
    #[command(
        after_help = "Writes <Garment>.obj and Body.obj (rest, relative to the rest body's root joint: CLOTH3D's frame, \
        the same as `c3d outfit sample` writes), <Garment>.pc16 and Body.pc16 (each frame relative to that frame's root \
        joint), quality.json and preview.png.\nFor Blender: c3d pc16 convert Skirt.pc16 Skirt.pc2, import Skirt.obj, add a Mesh Cache modifier.\n\n\
        Examples:\n  c3d simulate --fabric denim\n  c3d simulate --fabric silk --motion dance --frames 90 --out out/silk\n  \
        c3d simulate --garment-obj shirt.obj --collider-obj char.obj --collider-cache char.pc2 --out out/mine"
    )]
    Simulate(simulate::SimulateArgs),
    /// Garments: raw templates, and sampled outfits (shaped, cut, resized, sewn).
    #[command(subcommand)]
    Outfit(outfit::OutfitCmd),
    /// Generate, verify and merge datasets in CLOTH3D's layout.
    #[command(subcommand)]
    Dataset(dataset::DatasetCmd),
    /// Export a sample for other tools.
    #[command(subcommand)]
    Export(dataset::ExportCmd),
    /// Render a sample from its camera: RGB and segmentation videos, depth, normal and velocity maps.
    Render(render::RenderArgs),
    /// List, show and export motions.
    #[command(subcommand)]
    Motion(human::MotionCmd),
    /// The learned garment model's data: garments registered onto the body graph.
    #[command(subcommand)]
    Model(model::ModelCmd),
    /// Report the GPU adapter c3d would use.
    #[command(after_help = "Examples:\n  c3d device\n  C3D_ADAPTER=llvmpipe c3d device --json")]
    Device {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
}

/// What a command asks `main` to do after it printed its output.
pub enum Outcome {
    Success,
    /// Not an error, but a failed check (such as files that differ): exit 1.
    Failed {
        path: PathBuf,
        reason: String,
    },
}

fn run(cli: Cli, out: &mut dyn Write) -> anyhow::Result<Outcome> {
    match cli.command {
        Command::Pc16(cmd) => pc16::run(cmd, out),
        Command::Body { export: Some(cmd), .. } => human::body_cmd(cmd, out),
        Command::Body { export: None, body, motion, frame, motion_args, out: path } => {
            let path = anyhow::Context::context(path, "--out is required")?;
            human::body(&body, motion.as_deref(), frame, &motion_args, &path, out)
        }
        Command::Motion(cmd) => human::motion(cmd, out),
        Command::Model(cmd) => model::run(cmd, out),
        Command::Simulate(args) => simulate::run(args, out),
        Command::Outfit(cmd) => outfit::run(cmd, out),
        Command::Dataset(cmd) => dataset::run(cmd, out),
        Command::Export(cmd) => dataset::export(cmd, out),
        Command::Render(args) => render::run(args, out),
        Command::Device { json } => {
            let gpu = c3d::sim::Gpu::new()?;
            let a = &gpu.adapter;
            if json {
                let v = serde_json::json!({
                    "name": a.name, "backend": a.backend, "device_type": a.device_type, "driver": a.driver,
                });
                writeln!(out, "{v}")?;
            } else {
                writeln!(out, "adapter: {a}")?;
            }
            Ok(Outcome::Success)
        }
    }
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| c.downcast_ref::<io::Error>().is_some_and(|e| e.kind() == io::ErrorKind::BrokenPipe))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let stdout = io::stdout();
    let mut out = stdout.lock();
    match run(cli, &mut out).and_then(|o| out.flush().map(|_| o).map_err(Into::into)) {
        Ok(Outcome::Success) => ExitCode::SUCCESS,
        Ok(Outcome::Failed { path, reason }) => {
            eprintln!("error: {}: {reason}", path.display());
            ExitCode::from(1)
        }
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
