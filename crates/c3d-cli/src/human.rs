//! `c3d body` and `c3d motion …`.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use c3d::body::{JOINTS, JOINT_NAMES};
use c3d::human::{body_model, load_motion, MotionRequest};
use c3d::io::{PointCache, Precision, Range};
use c3d::motion::{procedural, rest_pose};
use c3d::selfcollision::{FrameClass, SelfCollision};
use c3d::{Gender, TriMesh};
use clap::{Args, Subcommand};

use crate::Outcome;

/// Which body: gender, shape, model file.
#[derive(Args, Clone)]
pub struct BodyArgs {
    /// female or male.
    #[arg(long, default_value = "female", value_parser = parse_gender)]
    gender: Gender,
    /// Shape β as comma-separated numbers (β1 size, β2 fatness; missing ones are 0).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    shape: Vec<f32>,
    /// A user's SMPL-layout .npz instead of c3d's open body.
    #[arg(long, value_name = "FILE")]
    body_model: Option<PathBuf>,
}

/// `c3d body`'s subcommands.
#[derive(clap::Subcommand)]
pub enum BodyCmd {
    /// Write a body model as an SMPL-layout pickle (v_template, shapedirs,
    /// posedirs, J_regressor, weights, kintree_table, f as numpy arrays),
    /// which CLOTH3D-style Python readers load with pickle.load and pose
    /// with SMPL's LBS: the body c3d's garments were simulated on.
    #[command(after_help = "Examples:\n  c3d body export-model --gender female --out model_f.pkl\n  \
        python3 -c \"import pickle; m = pickle.load(open('model_f.pkl', 'rb')); print(m['v_template'].shape)\"")]
    ExportModel {
        /// female or male.
        #[arg(long, default_value = "female", value_parser = parse_gender)]
        gender: Gender,
        /// A user's SMPL-layout .npz instead of c3d's open body.
        #[arg(long, value_name = "FILE")]
        body_model: Option<PathBuf>,
        #[arg(long)]
        out: PathBuf,
    },
}

pub fn body_cmd(cmd: BodyCmd, w: &mut dyn Write) -> anyhow::Result<Outcome> {
    match cmd {
        BodyCmd::ExportModel { gender, body_model: path, out } => {
            let model = body_model(gender, path.as_deref())?;
            c3d::io::pickle::write_model_pickle(&out, &model)?;
            writeln!(
                w,
                "wrote {} ({}, {} vertices, {} shape coefficients)",
                out.display(),
                gender.name(),
                model.vertex_count(),
                model.num_betas
            )?;
            Ok(Outcome::Success)
        }
    }
}

/// How to make a motion.
#[derive(Args, Clone)]
pub struct MotionArgs {
    /// Tempo of a built-in motion (0.5..=2).
    #[arg(long, default_value_t = 1.0)]
    speed: f32,
    /// Amplitude of a built-in motion (0.5..=1.5).
    #[arg(long, default_value_t = 1.0)]
    amplitude: f32,
    /// Seed of a built-in motion's variations.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Length of a built-in motion, s.
    #[arg(long, default_value_t = 10.0)]
    seconds: f32,
    /// Metres per BVH unit (CMU: 0.0254/0.45).
    #[arg(long, default_value_t = c3d::io::CMU_SCALE)]
    bvh_scale: f32,
}

impl MotionArgs {
    pub fn request<'a>(&self, source: &'a str) -> MotionRequest<'a> {
        let params = procedural::Params {
            speed: self.speed,
            amplitude: self.amplitude,
            seed: self.seed,
            seconds: self.seconds,
            ..Default::default()
        };
        MotionRequest { source, params, bvh_scale: self.bvh_scale, loaded: None }
    }
}

impl BodyArgs {
    pub fn gender(&self) -> Gender {
        self.gender
    }
    pub fn shape(&self) -> &[f32] {
        &self.shape
    }
    pub fn model_path(&self) -> Option<&Path> {
        self.body_model.as_deref()
    }

    /// Checks --shape against the model, naming the flag.
    fn check(&self, model: &c3d::BodyModel) -> anyhow::Result<()> {
        if self.shape.len() > model.num_betas {
            bail!(
                "--shape: {} values, but the body model has {} shape coefficients",
                self.shape.len(),
                model.num_betas
            );
        }
        if let Some(b) = self.shape.iter().find(|b| !b.is_finite()) {
            bail!("--shape: {b} is not a finite number");
        }
        Ok(())
    }
}

pub fn parse_gender(s: &str) -> Result<Gender, String> {
    s.parse::<Gender>().map_err(|e| e.to_string())
}

#[derive(Subcommand)]
pub enum MotionCmd {
    /// List the built-in motions.
    #[command(after_help = "Example:\n  c3d motion list")]
    List,
    /// Print a motion's frames, fps, duration and the range of each joint.
    #[command(after_help = "Examples:\n  c3d motion show walk --speed 1.2\n  c3d motion show 01_01.bvh")]
    Show {
        /// A built-in name, an AMASS .npz or a CMU .bvh.
        motion: String,
        #[command(flatten)]
        motion_args: MotionArgs,
        /// The body whose self-collisions are counted.
        #[command(flatten)]
        body: BodyArgs,
    },
    /// Write the posed body animation as a point cache (.pc16 or .pc2) plus its OBJ.
    #[command(after_help = "Writes OUT and, beside it, an OBJ of the first frame with the same name.\n\
        In Blender: import the OBJ (Z up), add a Mesh Cache modifier, pick the .pc2.\n\nExamples:\n  \
        c3d motion export walk --out walk.pc2\n  c3d motion export jump --gender male --out jump.pc16")]
    Export {
        motion: String,
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        motion_args: MotionArgs,
        #[command(flatten)]
        body: BodyArgs,
    },
}

pub fn body(
    body: &BodyArgs,
    motion: Option<&str>,
    frame: Option<usize>,
    motion_args: &MotionArgs,
    out: &Path,
    w: &mut dyn Write,
) -> anyhow::Result<Outcome> {
    let model = body_model(body.gender, body.body_model.as_deref())?;
    body.check(&model)?;
    let (mut vertices, what) = match motion {
        None => {
            if frame.is_some() {
                bail!("--frame needs --motion");
            }
            let m = c3d::Motion::new("rest", 30.0, vec![rest_pose()], vec![c3d::glam::Vec3::ZERO])?;
            (model.pose_motion(&body.shape, &m)?.frames.swap_remove(0).vertices, "rest pose".to_string())
        }
        Some(src) => {
            let m = load_motion(&motion_args.request(src))?;
            let f = frame.unwrap_or(0);
            if f >= m.frames() {
                bail!("{src}: frame {f} out of range: the motion has {} frames at 30 fps", m.frames());
            }
            let posed = model.pose_motion(&body.shape, &m)?;
            (posed.frames[f].vertices.clone(), format!("{} frame {f} of {}", m.name, m.frames()))
        }
    };
    let class = SelfCollision::new(&model).solve(&mut vertices);
    let mesh = TriMesh { positions: vertices, faces: model.faces.clone(), ..Default::default() };
    c3d::io::write_obj(out, &mesh)?;
    let r = Range::of(&mesh.positions);
    writeln!(w, "wrote {} ({}, {}, {} vertices)", out.display(), body.gender.name(), what, mesh.positions.len())?;
    writeln!(w, "height {:.3} m, feet at z = {:.3}", r.max.z - r.min.z, r.min.z)?;
    match class {
        FrameClass::Clean => writeln!(w, "self-collision: none")?,
        FrameClass::Solved { moved, depth } => {
            writeln!(w, "self-collision: solved ({moved} vertices moved; deepest {:.1} mm)", depth * 1000.0)?
        }
        FrameClass::Unsolvable { reason } => writeln!(w, "warning: unsolvable self-collision: {reason}")?,
    }
    Ok(Outcome::Success)
}

pub fn motion(cmd: MotionCmd, w: &mut dyn Write) -> anyhow::Result<Outcome> {
    match cmd {
        MotionCmd::List => {
            for (name, about) in procedural::descriptions() {
                writeln!(w, "{name:<12} {about}")?;
            }
        }
        MotionCmd::Show { motion, motion_args, body } => {
            let m = load_motion(&motion_args.request(&motion))?;
            let model = body_model(body.gender, body.body_model.as_deref())?;
            body.check(&model)?;
            let mut posed = model.pose_motion(&body.shape, &m)?;
            let (_, report) = SelfCollision::new(&model).solve_frames(&mut posed.frames);
            writeln!(w, "motion    {}", m.name)?;
            writeln!(w, "frames    {} at {} fps ({:.2} s)", m.frames(), m.fps, m.duration())?;
            let t = Range::of(&m.trans);
            writeln!(
                w,
                "root path x {:.3}..{:.3}  y {:.3}..{:.3}  z {:.3}..{:.3} m",
                t.min.x, t.max.x, t.min.y, t.max.y, t.min.z, t.max.z
            )?;
            writeln!(w, "joint            axis-angle min (x y z)          max (x y z)           rad")?;
            let ranges = m.joint_ranges();
            for j in 0..JOINTS {
                let (lo, hi) = ranges[j];
                writeln!(
                    w,
                    "{:<15} {:>7.3} {:>7.3} {:>7.3}   {:>7.3} {:>7.3} {:>7.3}",
                    JOINT_NAMES[j], lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
                )?;
            }
            writeln!(
                w,
                "self-collision ({}): {} clean, {} solvable, {} unsolvable frames",
                body.gender.name(),
                report.clean,
                report.solved,
                report.unsolvable
            )?;
            if let Some((frame, reason)) = report.first_unsolvable {
                writeln!(w, "first unsolvable frame {frame}: {reason}")?;
            }
        }
        MotionCmd::Export { motion, out, motion_args, body } => {
            let precision = Precision::from_path(&out)?;
            let m = load_motion(&motion_args.request(&motion))?;
            let model = body_model(body.gender, body.body_model.as_deref())?;
            body.check(&model)?;
            let posed = model.pose_motion(&body.shape, &m)?;
            let points = model.vertex_count();
            let data = posed.frames.iter().flat_map(|f| f.vertices.iter().copied()).collect();
            let cache = PointCache::from_frames(points, data).map_err(|e| c3d::io::Error::new(&out, e))?;
            cache.write(&out)?;
            let obj = out.with_extension("obj");
            let mesh = TriMesh {
                positions: posed.frames[0].vertices.clone(),
                faces: model.faces.clone(),
                ..Default::default()
            };
            c3d::io::write_obj(&obj, &mesh).context("writing the first frame's OBJ")?;
            writeln!(w, "wrote {} ({} frames x {points} points) and {}", out.display(), m.frames(), obj.display())?;
            let r = Range::of(cache.positions());
            if precision == Precision::F16 && r.max_abs > 2.0 {
                writeln!(w, "warning: world positions reach {:.2} m; f16 error grows to {:e} m there (use .pc2 for full precision)", r.max_abs, c3d::io::f16_error_bound(r.max_abs))?;
            }
        }
    }
    Ok(Outcome::Success)
}
