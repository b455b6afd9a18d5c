//! `c3d pc16 …`: point-cache tools.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use c3d::io::{f16_error_bound, Distance, PointCache, Precision, Range};
use clap::Subcommand;
use serde::Serialize;

use crate::Outcome;

/// CLOTH3D keeps positions relative to the root joint so they stay here.
const SAFE_RANGE: f32 = 2.0;

#[derive(Subcommand)]
pub enum Pc16 {
    /// Print a point cache's header, size, value range and f16 precision.
    #[command(after_help = "Accepts .pc16 (f16) and .pc2 (f32).\n\nExamples:\n  \
        c3d pc16 inspect out/demo/Sheet.pc16\n  c3d pc16 inspect Tshirt.pc16 --json")]
    Inspect {
        file: PathBuf,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Convert between .pc2 and .pc16 by extension; prints the largest error.
    #[command(after_help = "Examples:\n  c3d pc16 convert Tshirt.pc16 Tshirt.pc2\n  \
        c3d pc16 convert anim.pc2 anim.pc16")]
    Convert { input: PathBuf, output: PathBuf },
    /// Compare two caches vertex by vertex; exits 1 if they differ beyond --tol.
    #[command(after_help = "Distances are per vertex, in the files' units (metres).\n\nExamples:\n  \
        c3d pc16 diff a.pc16 b.pc16\n  c3d pc16 diff anim.pc2 anim.pc16 --tol 0.001")]
    Diff {
        a: PathBuf,
        b: PathBuf,
        /// Largest vertex distance that still counts as equal.
        #[arg(long, default_value_t = 0.0, value_parser = non_negative)]
        tol: f32,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Write a demo sheet (Sheet.obj + Sheet.pc16, an analytic wave) and inspect it.
    #[command(after_help = "Example:\n  c3d pc16 demo out/demo")]
    Demo {
        #[arg(default_value = "out/demo")]
        dir: PathBuf,
        /// Frames to write (30 fps).
        #[arg(long, default_value_t = 60)]
        frames: usize,
    },
}

fn non_negative(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("{s:?} is not a finite, non-negative number")),
    }
}

pub fn run(cmd: Pc16, out: &mut dyn Write) -> anyhow::Result<Outcome> {
    match cmd {
        Pc16::Inspect { file, json } => inspect(&file, json, out),
        Pc16::Convert { input, output } => {
            let c = c3d::io::convert(&input, &output)?;
            writeln!(out, "{} -> {}", input.display(), output.display())?;
            writeln!(out, "{} -> {}, {} points x {} samples", c.from, c.to, c.points, c.samples)?;
            writeln!(out, "largest conversion error: {:e}", c.max_error)?;
            Ok(Outcome::Success)
        }
        Pc16::Diff { a, b, tol, json } => diff(&a, &b, tol, json, out),
        Pc16::Demo { dir, frames } => {
            let sheet = c3d::demo::WaveSheet { frames, ..Default::default() };
            let (obj, pc16) = sheet.write(&dir)?;
            writeln!(out, "wrote {} and {}\n", obj.display(), pc16.display())?;
            inspect(&pc16, false, out)
        }
    }
}

#[derive(Serialize)]
struct Inspection {
    file: PathBuf,
    format: &'static str,
    version: i32,
    points: u32,
    samples: u32,
    start: f32,
    sample_rate: f32,
    expected_bytes: u64,
    actual_bytes: u64,
    /// Per-axis minimum; null when the cache holds no values.
    min: Option<[f32; 3]>,
    max: Option<[f32; 3]>,
    max_abs: f32,
    /// Largest f16 rounding error for values of this range, m.
    f16_error_bound: f32,
    within_safe_range: bool,
    warnings: Vec<String>,
}

fn inspect(file: &Path, json: bool, out: &mut dyn Write) -> anyhow::Result<Outcome> {
    let precision = Precision::from_path(file)?;
    let cache = PointCache::read(file)?;
    let header = cache.header().with_context(|| file.display().to_string())?;
    let actual_bytes = std::fs::metadata(file).map_err(|e| c3d::io::Error::new(file, e))?.len();
    let range = Range::of(cache.positions());
    let has_values = !cache.positions().is_empty();
    let within_safe_range = range.max_abs <= SAFE_RANGE;
    let bound = f16_error_bound(range.max_abs);
    let mut warnings = Vec::new();
    if !within_safe_range {
        warnings.push(format!(
            "values leave [-{SAFE_RANGE}, {SAFE_RANGE}] (max |value| {}): f16 error grows to {bound:e}; \
             CLOTH3D stores positions relative to the root joint to stay inside",
            range.max_abs
        ));
    }
    let r = Inspection {
        file: file.to_path_buf(),
        format: precision.extension(),
        version: header.version,
        points: header.points,
        samples: header.samples,
        start: header.start,
        sample_rate: header.sample_rate,
        expected_bytes: header.file_size(precision),
        actual_bytes,
        min: has_values.then(|| range.min.to_array()),
        max: has_values.then(|| range.max.to_array()),
        max_abs: range.max_abs,
        f16_error_bound: bound,
        within_safe_range,
        warnings,
    };
    if json {
        writeln!(out, "{}", serde_json::to_string(&r)?)?;
        return Ok(Outcome::Success);
    }
    writeln!(out, "file         {}", r.file.display())?;
    writeln!(out, "format       {precision}, version {}", r.version)?;
    writeln!(out, "points       {}", r.points)?;
    writeln!(out, "samples      {}", r.samples)?;
    writeln!(out, "start        {}", r.start)?;
    writeln!(out, "sample rate  {}", r.sample_rate)?;
    writeln!(out, "size         {} bytes (expected {})", r.actual_bytes, r.expected_bytes)?;
    match (r.min, r.max) {
        (Some(min), Some(max)) => {
            for (axis, (lo, hi)) in ["x", "y", "z"].iter().zip(min.iter().zip(max)) {
                writeln!(out, "{axis}            min {lo:>10.6}  max {hi:>10.6}")?;
            }
        }
        _ => writeln!(out, "range        (no values)")?,
    }
    writeln!(out, "max |value|  {}", r.max_abs)?;
    writeln!(out, "f16 error    <= {bound:e} (half the f16 spacing at max |value|)")?;
    for w in &r.warnings {
        writeln!(out, "warning: {w}")?;
    }
    Ok(Outcome::Success)
}

#[derive(Serialize)]
struct DiffReport {
    a: PathBuf,
    b: PathBuf,
    tol: f32,
    max: f32,
    mean: f32,
    /// Per frame: [max, mean].
    frames: Vec<[f32; 2]>,
    differ: bool,
}

fn diff(a: &Path, b: &Path, tol: f32, json: bool, out: &mut dyn Write) -> anyhow::Result<Outcome> {
    let (ca, cb) = (PointCache::read(a)?, PointCache::read(b)?);
    let d = Distance::between(&ca, &cb).map_err(|e| c3d::io::Error::new(b, e))?;
    let differ = d.max > tol;
    if json {
        let frames = d.frames.iter().map(|f| [f.max, f.mean]).collect();
        let r = DiffReport { a: a.into(), b: b.into(), tol, max: d.max, mean: d.mean, frames, differ };
        writeln!(out, "{}", serde_json::to_string(&r)?)?;
    } else {
        writeln!(out, "frame         max          mean")?;
        for (k, f) in d.frames.iter().enumerate() {
            writeln!(out, "{k:>5}  {:>12.6e}  {:>12.6e}", f.max, f.mean)?;
        }
        writeln!(out, "  all  {:>12.6e}  {:>12.6e}", d.max, d.mean)?;
    }
    Ok(if differ {
        Outcome::Failed {
            path: b.to_path_buf(),
            reason: format!("differs from {}: max vertex distance {:e} > --tol {tol:e}", a.display(), d.max),
        }
    } else {
        Outcome::Success
    })
}
