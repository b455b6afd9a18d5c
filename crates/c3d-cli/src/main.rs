//! `c3d`: a thin command line over the `c3d` library. It parses, calls the
//! library, and prints. Errors print once as `error: <path>: <reason>` and
//! exit 1; usage errors exit 2 (clap); a closed pipe exits 0.

mod pc16;

use std::io::{self, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "c3d", version, about = "CLOTH3D-style data of clothed 3D humans")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Inspect, convert, compare and demo PC2/PC16 point caches.
    #[command(subcommand)]
    Pc16(pc16::Pc16),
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
            ExitCode::from(1)
        }
    }
}
