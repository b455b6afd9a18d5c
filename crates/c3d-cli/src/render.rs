//! `c3d render`: a sample's RGB and segmentation videos and its depth,
//! normal and velocity maps, from its camLoc.

use std::io::Write;
use std::ops::Range;
use std::path::PathBuf;

use c3d::render::{Mode, RenderOptions};

use crate::Outcome;

#[derive(clap::Args)]
#[command(after_help = "Writes <sample>.mkv and <sample>_segm.mkv (the videos CLOTH3D's kit extracts with \
    ffmpeg) and PNG sequences depth/, depth_view/, normals/ and velocity/ (0001.png is the first rendered frame), \
    with render.json (labels and encodings). With --no-video, rgb/ and segm/ are PNG sequences too.\n\n\
    Examples:\n  c3d render samples/train/walk00000_s0\n  \
    c3d render samples/train/walk00000_s0 --modes depth,normals --frames 0..30 --out maps")]
pub struct RenderArgs {
    /// A sample folder (CLOTH3D's layout: info.mat, <Garment>.obj and .pc16).
    pub sample: PathBuf,
    /// Comma-separated: rgb, segm, depth, normals, velocity.
    #[arg(long, default_value = "rgb,segm")]
    pub modes: String,
    /// Frames a..b (from 0, b excluded); default all.
    #[arg(long, value_name = "A..B", value_parser = parse_range)]
    pub frames: Option<Range<usize>>,
    /// Output folder (default: the sample folder, where CLOTH3D's kit looks).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write rgb/ and segm/ as PNG sequences instead of piping them to ffmpeg.
    #[arg(long)]
    pub no_video: bool,
    /// The SMPL-layout .npz the sample was made with (default: c3d's open body).
    #[arg(long, value_name = "FILE")]
    pub body_model: Option<PathBuf>,
}

fn parse_range(s: &str) -> Result<Range<usize>, String> {
    let (a, b) = s.split_once("..").ok_or_else(|| format!("{s:?} is not A..B"))?;
    let num = |t: &str| t.trim().parse::<usize>().map_err(|_| format!("{t:?} in {s:?} is not a frame number"));
    Ok(num(a)?..num(b)?)
}

pub fn run(args: RenderArgs, w: &mut dyn Write) -> anyhow::Result<Outcome> {
    let modes = Mode::parse_list(&args.modes)?;
    let model = args.body_model.as_deref().map(c3d::io::read_body_model).transpose()?;
    let gpu = c3d::sim::Gpu::new()?;
    let out = args.out.clone().unwrap_or_else(|| args.sample.clone());
    let opts = RenderOptions { modes, frames: args.frames, video: !args.no_video, name: None };
    let s = c3d::render::render_sample(&gpu, &args.sample, &out, &opts, model.as_ref())?;
    writeln!(
        w,
        "rendered {} frames on {} ({:.1} ms a frame per mode)",
        s.frames,
        gpu.adapter.name,
        1e3 * s.render_seconds / (s.frames * opts.modes.len()).max(1) as f64
    )?;
    for f in &s.files {
        writeln!(w, "wrote {}", f.display())?;
    }
    let labels: Vec<String> = s.labels.iter().map(|(n, l)| format!("{l} {n}")).collect();
    writeln!(w, "labels: 0 background, {}", labels.join(", "))?;
    Ok(Outcome::Success)
}
