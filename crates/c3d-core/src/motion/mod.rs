//! Motions: per-frame poses θ and root translations, their resampling and
//! splitting (paper §7.3), and the shape and pose transitions the simulator
//! runs before the recorded frames.
//!
//! **Translation convention.** `trans[f]` is the world position (Z up) of the
//! root joint at frame f, up to a constant that [`crate::BodyModel::pose_motion`]
//! removes by standing the sequence on the ground (its lowest vertex over all
//! frames at z = 0). That makes a motion independent of the body it drives.

pub mod procedural;

use glam::{Quat, Vec3};

use crate::body::{Theta, JOINTS, JOINT_NAMES, UPRIGHT};

/// CLOTH3D's frame rate.
pub const FPS: f32 = 30.0;
/// CLOTH3D's sequence length; longer motions are split (paper §7.3).
pub const CHUNK_FRAMES: usize = 300;
/// A trailing chunk shorter than this (1 s) is dropped.
pub const MIN_CHUNK_FRAMES: usize = 30;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MotionError {
    #[error("motion has no frames")]
    Empty,
    #[error("{poses} poses but {trans} translations")]
    LengthMismatch { poses: usize, trans: usize },
    #[error("frame {frame}: non-finite value at joint {joint} ({name})", name = JOINT_NAMES[*joint])]
    NonFinite { frame: usize, joint: usize },
    #[error("frame {frame}: non-finite root translation")]
    NonFiniteTrans { frame: usize },
    #[error("invalid frame rate {0} (must be positive and finite)")]
    BadFps(f32),
    #[error("unknown motion {name:?}; built-in motions: {}, {}", procedural::names().join(", "), procedural::REST)]
    Unknown { name: String },
    #[error("invalid parameter: {0}")]
    BadParameter(String),
}

/// A motion: fps, and per frame a pose θ and a root translation.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    pub name: String,
    pub fps: f32,
    pub poses: Vec<Theta>,
    pub trans: Vec<Vec3>,
}

/// Axis-angle of a rotation, with the angle in [0, π].
pub fn axis_angle(q: Quat) -> Vec3 {
    let q = if q.w < 0.0 { -q } else { q };
    q.to_scaled_axis()
}

fn slerp_theta(a: &Theta, b: &Theta, t: f32) -> Theta {
    std::array::from_fn(|j| axis_angle(Quat::from_scaled_axis(a[j]).slerp(Quat::from_scaled_axis(b[j]), t)))
}

impl Motion {
    /// A checked motion.
    pub fn new(name: impl Into<String>, fps: f32, poses: Vec<Theta>, trans: Vec<Vec3>) -> Result<Self, MotionError> {
        let m = Motion { name: name.into(), fps, poses, trans };
        m.validate()?;
        Ok(m)
    }

    pub fn validate(&self) -> Result<(), MotionError> {
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return Err(MotionError::BadFps(self.fps));
        }
        if self.poses.is_empty() {
            return Err(MotionError::Empty);
        }
        if self.poses.len() != self.trans.len() {
            return Err(MotionError::LengthMismatch { poses: self.poses.len(), trans: self.trans.len() });
        }
        for (frame, (p, t)) in self.poses.iter().zip(&self.trans).enumerate() {
            if let Some(joint) = p.iter().position(|r| !r.is_finite()) {
                return Err(MotionError::NonFinite { frame, joint });
            }
            if !t.is_finite() {
                return Err(MotionError::NonFiniteTrans { frame });
            }
        }
        Ok(())
    }

    pub fn frames(&self) -> usize {
        self.poses.len()
    }

    /// Seconds from the first frame to the last.
    pub fn duration(&self) -> f32 {
        (self.frames() - 1) as f32 / self.fps
    }

    /// The motion at another frame rate: joint rotations by quaternion slerp,
    /// translations linearly, over the same duration.
    pub fn resample(&self, fps: f32) -> Result<Motion, MotionError> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(MotionError::BadFps(fps));
        }
        let n = (self.duration() * fps + 1e-3).floor() as usize + 1;
        let last = self.frames() - 1;
        let (mut poses, mut trans) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for k in 0..n {
            let s = (k as f32 / fps * self.fps).min(last as f32);
            let i = (s.floor() as usize).min(last);
            let (j, a) = ((i + 1).min(last), s - i as f32);
            poses.push(slerp_theta(&self.poses[i], &self.poses[j], a));
            trans.push(self.trans[i].lerp(self.trans[j], a));
        }
        Motion::new(self.name.clone(), fps, poses, trans)
    }

    /// Splits into chunks of `len` frames named `<name>_s<k>`; a trailing
    /// chunk shorter than [`MIN_CHUNK_FRAMES`] is dropped (unless it is the
    /// only one).
    pub fn chunks(&self, len: usize) -> Vec<Motion> {
        let len = len.max(1);
        let mut out = Vec::new();
        for (k, start) in (0..self.frames()).step_by(len).enumerate() {
            let end = (start + len).min(self.frames());
            if k > 0 && end - start < MIN_CHUNK_FRAMES.min(len) {
                break;
            }
            out.push(Motion {
                name: format!("{}_s{k}", self.name),
                fps: self.fps,
                poses: self.poses[start..end].to_vec(),
                trans: self.trans[start..end].to_vec(),
            });
        }
        out
    }

    /// Per joint, the range of each axis-angle component over all frames.
    pub fn joint_ranges(&self) -> [(Vec3, Vec3); JOINTS] {
        let mut r = [(Vec3::INFINITY, Vec3::NEG_INFINITY); JOINTS];
        for p in &self.poses {
            for (j, v) in p.iter().enumerate() {
                r[j] = (r[j].0.min(*v), r[j].1.max(*v));
            }
        }
        r
    }
}

/// The pose CLOTH3D fits garments in: upright, T-pose arms, legs slightly
/// open (each hip abducted 0.15 rad, 8.6°).
pub fn rest_pose() -> Theta {
    let mut t = [Vec3::ZERO; JOINTS];
    t[0] = UPRIGHT;
    t[1] = Vec3::new(0.0, 0.0, 0.15);
    t[2] = Vec3::new(0.0, 0.0, -0.15);
    t
}

/// Default shape-transition length, frames (1 s at 30 fps).
pub const SHAPE_TRANSITION_FRAMES: usize = 30;
/// Default pose-transition length, frames (1 s at 30 fps).
pub const POSE_TRANSITION_FRAMES: usize = 30;

/// Every frame the simulator runs, in order: the shape transition
/// (β_from → β_to in the rest pose), the pose transition (rest pose → the
/// motion's first pose, slerped), then the recorded motion.
#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    pub betas: Vec<Vec<f32>>,
    pub poses: Vec<Theta>,
    pub trans: Vec<Vec3>,
    /// Index of the first recorded frame.
    pub recorded_from: usize,
}

impl Schedule {
    /// `shape_frames` frames from `from` to `to`, both included (padded to the same
    /// length with zeros), then `pose_frames` frames from [`rest_pose`] to the
    /// motion's first frame, then the motion with shape `to`, easing in from
    /// standing still over its first [`RUN_UP_FRAMES`].
    pub fn new(motion: &Motion, from: &[f32], to: &[f32], shape_frames: usize, pose_frames: usize) -> Schedule {
        let n = from.len().max(to.len());
        let pad = |b: &[f32]| (0..n).map(|i| b.get(i).copied().unwrap_or(0.0)).collect::<Vec<f32>>();
        let (from, to) = (pad(from), pad(to));
        let rest = rest_pose();
        let (first_pose, first_trans) = (motion.poses[0], motion.trans[0]);
        let mut s = Schedule { betas: vec![], poses: vec![], trans: vec![], recorded_from: 0 };
        for k in 0..shape_frames {
            // From exactly `from` on the first frame (the garments are made
            // for it) to exactly `to` on the last.
            let a = if shape_frames > 1 { k as f32 / (shape_frames - 1) as f32 } else { 1.0 };
            s.betas.push(from.iter().zip(&to).map(|(f, t)| f + (t - f) * a).collect());
            s.poses.push(rest);
            s.trans.push(first_trans);
        }
        for k in 0..pose_frames {
            let a = (k + 1) as f32 / pose_frames as f32;
            // Smoothstep, so the body starts and ends the transition at rest.
            let a = a * a * (3.0 - 2.0 * a);
            s.betas.push(to.clone());
            s.poses.push(slerp_theta(&rest, &first_pose, a));
            s.trans.push(first_trans);
        }
        s.recorded_from = s.poses.len();
        // The pose transition ends at rest, but a motion starts at its own
        // speed (a run's hands at 4 m/s on its first frame): a jump in
        // velocity in one frame that whips loose cloth. So the motion eases
        // in: over its first `run_up` frames its time runs from standing
        // still up to its own pace (τ = j²/2R), then on as recorded, R/2
        // frames behind.
        let n = motion.poses.len();
        let run_up = RUN_UP_FRAMES.min(n / 2);
        for j in 0..n {
            let tau = if j < run_up { (j * j) as f32 / (2 * run_up) as f32 } else { j as f32 - run_up as f32 / 2.0 };
            let (i, f) = (tau.floor() as usize, tau.fract());
            let k = (i + 1).min(n - 1);
            s.betas.push(to.clone());
            s.poses.push(if f == 0.0 { motion.poses[i] } else { slerp_theta(&motion.poses[i], &motion.poses[k], f) });
            s.trans.push(motion.trans[i].lerp(motion.trans[k], f));
        }
        s
    }
}

/// Frames over which a motion eases in after the pose transition (see
/// [`Schedule::new`]), 2/3 s at 30 fps.
pub const RUN_UP_FRAMES: usize = 20;

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(frames: usize, fps: f32) -> Motion {
        let poses = (0..frames)
            .map(|f| {
                let mut t = [Vec3::ZERO; JOINTS];
                t[4] = Vec3::new(f as f32 * 0.01, 0.0, 0.0);
                t
            })
            .collect();
        let trans = (0..frames).map(|f| Vec3::new(f as f32 * 0.1, 0.0, 0.0)).collect();
        Motion::new("ramp", fps, poses, trans).unwrap()
    }

    #[test]
    fn resample_keeps_duration_and_interpolates() {
        let m = ramp(121, 120.0);
        let r = m.resample(30.0).unwrap();
        assert_eq!(r.frames(), 31);
        assert!((r.duration() - m.duration()).abs() < 1e-6);
        // Frame 10 at 30 fps is frame 40 at 120 fps.
        assert!((r.poses[10][4].x - 0.40).abs() < 1e-5);
        assert!((r.trans[10].x - 4.0).abs() < 1e-4);
        let up = m.resample(240.0).unwrap();
        assert!((up.poses[1][4].x - 0.005).abs() < 1e-6, "halfway by slerp");
    }

    #[test]
    fn chunks_are_named_and_short_tails_dropped() {
        let m = ramp(650, 30.0);
        let c = m.chunks(CHUNK_FRAMES);
        let names: Vec<_> = c.iter().map(|c| (c.name.as_str(), c.frames())).collect();
        assert_eq!(names, [("ramp_s0", 300), ("ramp_s1", 300), ("ramp_s2", 50)]);
        assert_eq!(ramp(610, 30.0).chunks(300).len(), 2, "a 10-frame tail is dropped");
        assert_eq!(ramp(10, 30.0).chunks(300).len(), 1, "a short motion is kept whole");
    }

    #[test]
    fn schedule_orders_shape_then_pose_then_motion() {
        let m = ramp(5, 30.0);
        let s = Schedule::new(&m, &[1.0, -1.0], &[0.0, 0.0, 0.5], 4, 3);
        assert_eq!((s.poses.len(), s.recorded_from), (12, 7));
        assert_eq!(s.betas[0], vec![1.0, -1.0, 0.0]);
        for (got, want) in s.betas[1].iter().zip([2.0 / 3.0, -2.0 / 3.0, 0.5 / 3.0]) {
            assert!((got - want).abs() < 1e-6, "{:?}", s.betas[1]);
        }
        assert_eq!(s.betas[3], vec![0.0, 0.0, 0.5]);
        assert_eq!(s.poses[3], rest_pose());
        assert_eq!(s.poses[6], m.poses[0]);
        // A 5-frame motion eases in over 2 frames: τ = 0, 0.25, then 1, 2, 3.
        assert_eq!(s.poses[9], m.poses[1]);
        assert_eq!(s.poses[11], m.poses[3]);
        let long = ramp(100, 30.0);
        let s = Schedule::new(&long, &[], &[], 0, 3);
        // The run-up starts still and ends at the motion's pace, R/2 behind.
        let at = |k: usize| s.poses[s.recorded_from + k][4].x;
        let step = long.poses[51][4].x - long.poses[50][4].x;
        assert!((at(1) - at(0)).abs() < 0.1 * step.abs(), "the motion starts still");
        let r = RUN_UP_FRAMES;
        assert_eq!(s.poses[s.recorded_from + r], long.poses[r / 2]);
        assert!(((at(r) - at(r - 1)) - step).abs() < 0.1 * step.abs(), "at full pace after the run-up");
    }

    #[test]
    fn validation_names_the_frame() {
        let mut m = ramp(3, 30.0);
        m.poses[2][7].y = f32::NAN;
        assert_eq!(m.validate(), Err(MotionError::NonFinite { frame: 2, joint: 7 }));
        assert_eq!(Motion::new("x", 0.0, vec![], vec![]).unwrap_err(), MotionError::BadFps(0.0));
    }
}
