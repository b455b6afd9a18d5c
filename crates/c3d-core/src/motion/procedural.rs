//! c3d's built-in motions, the paper's top action categories, generated as
//! smooth functions of time in SMPL's joint frames.
//!
//! **Joint conventions** (SMPL model frame: Y up, +Z forward, +X left):
//! hip flexion (leg forward) is −X, knee flexion +X, ankle dorsiflexion −X,
//! spine forward bend +X, twist about Y. A T-pose arm is lowered by −Z (left)
//! or +Z (right) at the shoulder; the elbow flexes about −Y (left) / +Y
//! (right). The root orientation is heading (about world Z) × [`UPRIGHT`].
//!
//! **Feet.** Gaits move the root at the speed the stance foot moves back
//! relative to the pelvis, at every instant (see `stance_travel`), and squats and jumps lower the root by exactly what the
//! bent legs lose in height, so feet don't slide or sink.

use std::f32::consts::{PI, TAU};

use glam::{Quat, Vec3};
use rand::{Rng, SeedableRng};

use super::{Motion, MotionError, FPS};
use crate::body::{Theta, JOINTS, UPRIGHT};

/// Nominal thigh and shin lengths, m (hip to knee, knee to ankle).
const THIGH: f32 = 0.42;
const SHIN: f32 = 0.42;
/// Hip-to-ankle length of the default bodies, m.
const HIP_TO_ANKLE: f32 = 0.78;
/// Effective leg length for the gait speed, m: the hip-to-sole length of a
/// 1.6–1.75 m body (about 0.8 m) less what stance knee flexion takes, tuned so
/// the stance foot of the default bodies stays put (tests/body.rs).
const LEG: f32 = 0.75;
/// Standard gravity, m/s²: no motion's root falls faster.
pub const GRAVITY: f32 = 9.81;

/// Parameters every built-in motion takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Tempo multiplier (0.5..=2): cadence, spin rate, repetition rate.
    pub speed: f32,
    /// Amplitude multiplier (0.5..=1.5) of the main joint excursions.
    pub amplitude: f32,
    /// Seeds small per-sequence variations of phase, amplitude and posture.
    pub seed: u64,
    /// Length, s.
    pub seconds: f32,
    /// Limits that fit the motion to one body (none by default; see [`fit`]).
    pub fit: Fit,
}

impl Default for Params {
    fn default() -> Self {
        Params { speed: 1.0, amplitude: 1.0, seed: 0, seconds: 10.0, fit: Fit::default() }
    }
}

/// Limits that fit a built-in motion to one body, so that its limbs do not
/// pass through each other: measured on the shaped body by [`fit`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fit {
    /// The most an arm hangs down from the T-pose, rad (1.57 is straight
    /// down): a wider body needs its arms further out.
    pub arm_down: f32,
    /// The deepest crouch (squats, jumps), as the share the motions use
    /// (about 1 at the deepest squat): thick thighs and calves meet sooner.
    pub crouch: f32,
    /// The most a knee bends in a stride (the hip flexed forward), rad.
    pub knee: f32,
    /// The most an elbow bends with the arm raised (waving), rad.
    pub elbow: f32,
}

impl Default for Fit {
    fn default() -> Self {
        Fit { arm_down: f32::INFINITY, crouch: f32::INFINITY, knee: f32::INFINITY, elbow: f32::INFINITY }
    }
}

/// Angle and crouch margins left clear of the first contact (rad, share):
/// about 2–3 cm at the elbow, room for two layers of cloth.
const ARM_MARGIN: f32 = 0.12;
const CROUCH_MARGIN: f32 = 0.06;
const BEND_MARGIN: f32 = 0.1;

/// Measures [`Fit`] on `model` shaped by `betas`: the lowest the arms hang
/// (elbows a little bent) before an upper arm, forearm or hand meets the
/// torso, the deepest crouch and the deepest stride knee bend before a
/// thigh meets its shin, and the most a raised arm's elbow bends before the
/// forearm meets the upper arm, each less a margin. Poses are tried in steps of 0.05 with the body's own
/// self-collision detection.
pub fn fit(model: &crate::body::BodyModel, betas: &[f32]) -> Result<Fit, crate::body::BodyError> {
    let shaped = model.shape(betas)?;
    let sc = crate::selfcollision::SelfCollision::new(model);
    let p = Params::default();
    let touches = |pose: &Pose, pair: &dyn Fn(&str) -> bool| -> Result<bool, crate::body::BodyError> {
        let posed = model.pose_shaped(&shaped, &pose.theta(), Vec3::ZERO)?;
        Ok(sc.intersections_by_pair(&posed.vertices).iter().any(|(name, _)| pair(name)))
    };
    // The first value, from `start` down in steps of 0.05 to `floor`, whose
    // pose keeps `pair` apart, less `margin` (`floor` if none does).
    let clear = |start: f32, floor: f32, margin: f32, pair: &dyn Fn(&str) -> bool, pose: &dyn Fn(&mut Pose, f32)| {
        let steps = ((start - floor) / 0.05).round() as usize;
        for k in 0..=steps {
            let x = start - 0.05 * k as f32;
            let mut at = Pose::new(&p, 0.0, Quat::IDENTITY);
            pose(&mut at, x);
            if !touches(&at, pair)? {
                return Ok(x - margin);
            }
        }
        Ok::<f32, crate::body::BodyError>(floor)
    };
    let arm_torso = |n: &str| n.ends_with("/ torso") && (n.contains("arm") || n.contains("hand"));
    let thigh_shin = |n: &str| n == "left thigh / left shin" || n == "right thigh / right shin";
    let elbows = |n: &str| n == "left upper arm / left forearm" || n == "right upper arm / right forearm";
    let arm_down = clear(1.4, 0.4, ARM_MARGIN, &arm_torso, &|at, down| {
        at.arm(true, down, 0.0, 0.3).arm(false, down, 0.0, 0.3);
    })?;
    let crouch = clear(1.15, 0.3, CROUCH_MARGIN, &thigh_shin, &|at, c| {
        self::crouch(at, c);
    })?;
    let knee = clear(2.4, 0.8, BEND_MARGIN, &thigh_shin, &|at, bend| {
        at.leg(true, 0.6, bend, 0.0).leg(false, 0.6, bend, 0.0);
    })?;
    let elbow = clear(2.2, 0.8, BEND_MARGIN, &elbows, &|at, bend| {
        at.set(16, rz(0.6)).set(18, rz(bend)).set(17, rz(-0.6)).set(19, rz(-bend));
    })?;
    Ok(Fit { arm_down, crouch, knee, elbow })
}

impl Params {
    fn check(&self) -> Result<(), MotionError> {
        let bad = |m: String| Err(MotionError::BadParameter(m));
        if !(0.5..=2.0).contains(&self.speed) {
            return bad(format!("speed {} is outside 0.5..=2", self.speed));
        }
        if !(0.5..=1.5).contains(&self.amplitude) {
            return bad(format!("amplitude {} is outside 0.5..=1.5", self.amplitude));
        }
        if !(self.seconds.is_finite() && self.seconds > 0.0 && self.seconds <= 600.0) {
            return bad(format!("seconds {} is outside (0, 600]", self.seconds));
        }
        Ok(())
    }
}

type Generator = fn(f32, &Params, &Style) -> (Theta, Vec3);

struct Entry {
    name: &'static str,
    about: &'static str,
    generate: Generator,
}

const LIBRARY: &[Entry] = &[
    Entry { name: "walk", about: "walking forward with arm swing (about 1 m/s)", generate: walk },
    Entry { name: "run", about: "running forward, elbows bent (about 2.5 m/s)", generate: run },
    Entry { name: "jump", about: "countermovement jumps in place", generate: jump },
    Entry { name: "turn", about: "stepping in place while turning 180 degrees and back", generate: turn },
    Entry { name: "wave", about: "standing, waving the right hand overhead", generate: wave },
    Entry { name: "squat", about: "repeated deep squats, arms forward", generate: squat },
    Entry { name: "arms_raise", about: "raising both arms overhead and lowering them", generate: arms_raise },
    Entry { name: "dance", about: "spinning on the spot with swaying hips and arms", generate: dance },
    Entry {
        name: REST,
        about: "the rest pose, held still (static samples: dataset generate --static)",
        generate: rest,
    },
];

/// The motion that holds the rest pose ([`super::rest_pose`]): a static
/// sample's. It is built in, but not among [`names`], so a dataset never
/// draws it as one of its motions.
pub const REST: &str = "rest";

/// The built-in motions a dataset draws from: all but [`REST`].
pub fn names() -> Vec<&'static str> {
    LIBRARY.iter().map(|e| e.name).filter(|&n| n != REST).collect()
}

/// Name and one-line description of each built-in motion.
pub fn descriptions() -> Vec<(&'static str, &'static str)> {
    LIBRARY.iter().map(|e| (e.name, e.about)).collect()
}

/// Generates a built-in motion at 30 fps.
pub fn generate(name: &str, params: &Params) -> Result<Motion, MotionError> {
    generate_at(name, params, FPS)
}

/// Generates a built-in motion at any frame rate (the functions are smooth
/// in time, so tests can sample them finely).
pub fn generate_at(name: &str, params: &Params, fps: f32) -> Result<Motion, MotionError> {
    params.check()?;
    if !(fps.is_finite() && fps > 0.0) {
        return Err(MotionError::BadFps(fps));
    }
    let entry = LIBRARY.iter().find(|e| e.name == name).ok_or_else(|| MotionError::Unknown { name: name.into() })?;
    let style = Style::new(params.seed);
    let frames = (params.seconds * fps).round() as usize + 1;
    let (poses, trans) = (0..frames).map(|k| (entry.generate)(k as f32 / fps, params, &style)).unzip();
    Motion::new(name, fps, poses, trans)
}

/// Seeded variation: phase offset, amplitude scale and posture offsets, plus
/// slow smooth sway of spine and neck.
struct Style {
    phase: f32,
    scale: f32,
    lean: f32,
    sway: [(f32, f32); 3],
}

impl Style {
    fn new(seed: u64) -> Self {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        Style {
            phase: rng.random_range(0.0..TAU),
            scale: rng.random_range(0.9..1.1),
            lean: rng.random_range(-0.04..0.04),
            sway: std::array::from_fn(|_| (rng.random_range(0.15..0.4), rng.random_range(0.0..TAU))),
        }
    }

    /// Small smooth spine/neck motion, rad.
    fn sway(&self, t: f32, k: usize) -> f32 {
        let (f, p) = self.sway[k];
        0.03 * (TAU * f * t + p).sin()
    }
}

fn rx(a: f32) -> Quat {
    Quat::from_rotation_x(a)
}
fn ry(a: f32) -> Quat {
    Quat::from_rotation_y(a)
}
fn rz(a: f32) -> Quat {
    Quat::from_rotation_z(a)
}

/// Builds a pose from per-joint quaternions (missing joints stay at rest).
struct Pose {
    q: [Quat; JOINTS],
    fit: Fit,
}

impl Pose {
    fn new(p: &Params, heading: f32, pelvis: Quat) -> Self {
        let mut q = [Quat::IDENTITY; JOINTS];
        q[0] = Quat::from_rotation_z(heading) * Quat::from_scaled_axis(UPRIGHT) * pelvis;
        Pose { q, fit: p.fit }
    }
    fn set(&mut self, joint: usize, q: Quat) -> &mut Self {
        self.q[joint] = q;
        self
    }
    /// Hip flexion, knee flexion and ankle dorsiflexion of one leg.
    fn leg(&mut self, left: bool, hip: f32, knee: f32, ankle: f32) -> &mut Self {
        let (h, k, a) = if left { (1, 4, 7) } else { (2, 5, 8) };
        self.set(h, rx(-hip)).set(k, rx(knee)).set(a, rx(-ankle))
    }
    /// An arm lowered by `down` from the T-pose, swung forward by `forward`,
    /// with the elbow flexed by `elbow`.
    fn arm(&mut self, left: bool, down: f32, forward: f32, elbow: f32) -> &mut Self {
        let down = down.min(self.fit.arm_down);
        let (s, e, sign) = if left { (16, 18, 1.0) } else { (17, 19, -1.0) };
        self.set(s, rx(-forward) * rz(-sign * down)).set(e, ry(-sign * elbow))
    }
    fn spine(&mut self, bend: f32, twist: f32, style: &Style, t: f32) -> &mut Self {
        self.set(3, rx(bend * 0.5 + style.lean) * ry(twist * 0.5 + style.sway(t, 0)));
        self.set(6, rx(bend * 0.3) * ry(twist * 0.3));
        self.set(9, rx(bend * 0.2) * rz(style.sway(t, 1)));
        self.set(12, rx(-bend * 0.4 + style.sway(t, 2)))
    }
    fn theta(&self) -> Theta {
        std::array::from_fn(|j| super::axis_angle(self.q[j]))
    }
}

/// Horizontal facing direction in the world for a heading.
fn facing(heading: f32) -> Vec3 {
    Quat::from_rotation_z(heading) * Vec3::NEG_Y
}

/// How much lower the hip is, and how far back of the ankle, when the hip
/// flexes by `hip` and the knee by `knee` with the shin leaning forward.
fn leg_drop(hip: f32, knee: f32) -> (f32, f32) {
    let shin = knee - hip; // shin angle from vertical, leaning forward
    let height = THIGH * hip.cos() + SHIN * shin.cos();
    let forward = THIGH * hip.sin() - SHIN * shin.sin();
    (THIGH + SHIN - height, forward)
}

/// C¹ positive part squared: smooth switch-on of a swing phase.
fn pos2(x: f32) -> f32 {
    x.max(0.0).powi(2)
}

/// 0 → 1 → 0 over one period, with zero velocity at both ends.
fn bell(phase: f32) -> f32 {
    0.5 - 0.5 * (TAU * phase).cos()
}

struct Gait {
    cadence: f32,
    /// Share of the leg length that carries the body forward: less when the
    /// stance knee bends, as in running.
    reach: f32,
    hip: f32,
    knee: f32,
    /// Phase, rad, by which the knee's peak trails the thigh's vertical,
    /// and the half-width of its flexion, rad (π/2: the swing half).
    knee_lag: f32,
    knee_span: f32,
    arm_swing: f32,
    elbow: f32,
    lean: f32,
}

fn gait(t: f32, p: &Params, s: &Style, g: Gait) -> (Theta, Vec3) {
    let f = g.cadence * p.speed;
    let hip_amp = g.hip * p.amplitude.sqrt() * s.scale;
    let phi = TAU * f * t + s.phase;
    // The pelvis keeps its orientation: rolling or twisting it would swing the
    // planted foot; the upper body twists instead (spine).
    let mut pose = Pose::new(p, 0.0, Quat::IDENTITY);
    let mut hips = [0.0; 2];
    for (k, (left, ph)) in [(true, phi), (false, phi + PI)].into_iter().enumerate() {
        let hip = hip_amp * ph.sin();
        hips[k] = hip;
        // The knee flexes through the swing, `knee_lag` after the thigh
        // passes the vertical, over a raised-cosine window `knee_span` wide
        // (half-width, rad): it extends while the thigh slows, not while it
        // swings fastest. cos²φ over the swing half had added the two up to
        // a swing foot at 4.8 × the body's speed (15 m/s in a run; a
        // runner's peaks near 2.5 ×).
        let x = (ph - g.knee_lag + PI).rem_euclid(TAU) - PI;
        let flex = if x.abs() < g.knee_span { 0.5 + 0.5 * (PI * x / g.knee_span).cos() } else { 0.0 };
        let knee = (0.08 + g.knee * p.amplitude * flex).min(p.fit.knee);
        let ankle = 0.1 * pos2(ph.cos()) - 0.15 * pos2(-(ph + 0.8).cos());
        pose.leg(left, hip, knee, ankle);
        // Each arm swings with the opposite leg.
        pose.arm(left, 1.2, -g.arm_swing * p.amplitude * ph.sin(), g.elbow + 0.1 * ph.sin());
    }
    pose.spine(g.lean, -0.1 * phi.sin(), s, t);
    // The pelvis rides on the more upright (stance) leg, so the planted ankle
    // keeps its height; a smooth maximum keeps the velocity continuous.
    let (a, b) = (hips[0].cos(), hips[1].cos());
    let (ea, eb) = ((40.0 * (a - b)).exp(), 1.0);
    let upright = (a * ea + b * eb) / (ea + eb);
    // Nothing pulls a body down faster than gravity. Riding a straight leg,
    // the pelvis is highest at midstance and curves down there at
    // H·A²·ω²: 1.8 g in a run, which threw loose cloth up against the chin.
    // The bob is flattened to keep its fall under 0.9 g; the feet then
    // leave the ground around the change of legs, a runner's flight phase.
    let omega = TAU * f;
    let fall = HIP_TO_ANKLE * hip_amp * hip_amp * omega * omega;
    let flatten = (0.9 * GRAVITY / fall).min(1.0);
    let bob = flatten * HIP_TO_ANKLE * (upright - 1.0);
    let travel = g.reach * LEG * (stance_travel(phi, hip_amp) - stance_travel(s.phase, hip_amp));
    (pose.theta(), facing(0.0) * travel + Vec3::Z * bob)
}

/// How far the pelvis has moved over the stance feet, per unit leg length,
/// when the hips swing as ±A·sin φ: the total variation of sin(A·sin φ), so
/// the root moves exactly as fast as the planted foot moves back.
fn stance_travel(phi: f32, a: f32) -> f32 {
    let shifted = phi + PI / 2.0;
    let n = (shifted / PI).floor();
    let r = shifted - n * PI;
    2.0 * n * a.sin() + a.sin() - (a * r.cos()).sin()
}

fn walk(t: f32, p: &Params, s: &Style) -> (Theta, Vec3) {
    let g = Gait {
        cadence: 0.9,
        reach: 1.0,
        hip: 0.38,
        knee: 0.7,
        knee_lag: 0.1,
        knee_span: 0.55 * PI,
        arm_swing: 0.35,
        elbow: 0.25,
        lean: 0.03,
    };
    gait(t, p, s, g)
}

fn run(t: f32, p: &Params, s: &Style) -> (Theta, Vec3) {
    let g = Gait {
        cadence: 1.45,
        reach: 1.0,
        hip: 0.45,
        knee: 0.9,
        knee_lag: 0.2,
        knee_span: 0.7 * PI,
        arm_swing: 0.5,
        elbow: 1.4,
        lean: 0.2,
    };
    gait(t, p, s, g)
}

/// A squat of depth c ∈ [0, 1]: hips, knees and ankles bend, and the root
/// drops and moves back to keep the feet flat and in place.
fn crouch(pose: &mut Pose, c: f32) -> Vec3 {
    let c = c.min(pose.fit.crouch);
    let (hip, knee) = (1.3 * c, 2.0 * c);
    let ankle = knee - hip; // keeps the foot flat
    pose.leg(true, hip, knee, ankle).leg(false, hip, knee, ankle);
    let (drop, back) = leg_drop(hip, knee);
    Vec3::new(0.0, 0.0, -drop) - facing(0.0) * back
}

fn squat(t: f32, p: &Params, s: &Style) -> (Theta, Vec3) {
    let c = 0.85 * p.amplitude.min(1.2) * s.scale * bell(t * 0.4 * p.speed + s.phase / TAU);
    let mut pose = Pose::new(p, 0.0, Quat::IDENTITY);
    let root = crouch(&mut pose, c);
    pose.arm(true, 1.2, 1.5 * c, 0.1).arm(false, 1.2, 1.5 * c, 0.1);
    pose.spine(0.5 * c, 0.0, s, t);
    (pose.theta(), root)
}

fn jump(t: f32, p: &Params, s: &Style) -> (Theta, Vec3) {
    // One jump per period, symmetric about the apex: stand, crouch, push
    // off, fly, land, recover. The root's height is built so that it is
    // physical: a ballistic flight (falling at exactly g), a push-off and a
    // landing at constant acceleration that reach and absorb the take-off
    // speed, and a crouch whose fall stays under 0.9 g. The legs bend as
    // the root's height needs while the feet are down. (A cosine bump had
    // fallen at 3 g at the apex and jerked to 2 m/s at take-off, which threw
    // a loose top's hem down onto the buttocks.)
    let period = 2.0 / p.speed;
    let u = (t / period + s.phase / TAU).fract();
    let x = ((u - 0.5) * period).abs(); // seconds from the apex
    let deepest = (0.55 * p.amplitude.min(1.2)).min(p.fit.crouch);
    let depth_of = |c: f32| leg_drop(1.3 * c, 2.0 * c).0;
    let slope_of = |c: f32| (depth_of(c + 1e-3) - depth_of((c - 1e-3).max(0.0))) / (c + 1e-3 - (c - 1e-3).max(0.0));
    // Flight: τ each side of the apex, for a rise of 0.15 m × amplitude, at
    // most 12 % of the period. The feet leave the ground with the legs still
    // bent by c_t (the root a sixth of the rise low) and the legs straighten
    // in the air as c_t·|x/τ|ⁿ, n chosen so that the bend's rate is the
    // same on both sides of take-off.
    // The rise is also at most the crouch's depth d, so that the push-off
    // over d less the sixth of the rise stays near 1.2 g (a shallow crouch
    // hops; 1.8 g from a 9 cm crouch had yanked a loose silk top's shoulders
    // up, and its undamped hem sprang up into the hip crease).
    let rise = (0.15 * p.amplitude).min(depth_of(deepest));
    let tau = (2.0 * rise / GRAVITY).sqrt().min(0.12 * period);
    let rise = 0.5 * GRAVITY * tau * tau;
    let c_t = bisect(0.0, 0.7 * deepest, |c| depth_of(c) <= rise / 6.0);
    let (z_t, takeoff) = (-depth_of(c_t), GRAVITY * tau);
    let n = (takeoff * tau / (c_t * slope_of(c_t)).max(1e-6)).max(1.1);
    // The push-off then accelerates at v²/2(d − d_t).
    // Each side of the flight: push-off (or landing) over 2(d − d_t)/v, then
    // the crouch (or recovery) over what is left of the side, keeping 7.5 %
    // of the period standing. The crouch is as deep as the motion asks, or
    // as deep as falls under 0.9 g in the time it has (−d·s², s a half
    // cosine, falls at most at 5.55·d/T²).
    let side = 0.5 * period - tau - 0.075 * period;
    let push_time = |d: f32| 2.0 * (d + z_t) / takeoff;
    let crouch_time = |d: f32| (side - push_time(d)).max(0.0);
    let depth = bisect(-z_t, depth_of(deepest), |d| 5.55 * d <= 0.9 * GRAVITY * crouch_time(d).powi(2));
    let push = push_time(depth);
    // The crouch that lowers the root by `drop`.
    let bend = |drop: f32| bisect(0.0, deepest, |c| depth_of(c) <= drop);
    let (z, c) = if x <= tau {
        (z_t + 0.5 * GRAVITY * (tau * tau - x * x), c_t * (x / tau).powf(n))
    } else if x <= tau + push {
        let y = x - tau;
        let z = z_t - takeoff * y + 0.5 * (takeoff / push.max(1e-6)) * y * y;
        (z, bend(-z))
    } else if x <= tau + push + crouch_time(depth) {
        let y = (x - tau - push) / crouch_time(depth);
        let z = -depth * (0.5 + 0.5 * (PI * y).cos()).powi(2);
        (z, bend(-z))
    } else {
        (0.0, 0.0)
    };
    let dip = |centre: f32, width: f32| {
        let x = (u - centre) / width;
        if x.abs() < 1.0 {
            0.5 + 0.5 * (PI * x).cos()
        } else {
            0.0
        }
    };
    let mut pose = Pose::new(p, 0.0, Quat::IDENTITY);
    let root = crouch(&mut pose, c);
    let swing = 1.2 * (dip(0.4, 0.12) - 0.6 * c);
    pose.arm(true, 1.2, swing + 0.6 * c, 0.2).arm(false, 1.2, swing + 0.6 * c, 0.2);
    pose.spine(0.6 * c, 0.0, s, t);
    (pose.theta(), Vec3::new(root.x, root.y, z))
}

/// The largest x in [lo, hi] where `ok` holds, for an `ok` that holds below
/// some x and fails above it (`lo` when it fails everywhere).
fn bisect(mut lo: f32, mut hi: f32, ok: impl Fn(f32) -> bool) -> f32 {
    if ok(hi) {
        return hi;
    }
    for _ in 0..32 {
        let mid = 0.5 * (lo + hi);
        if ok(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

fn turn(t: f32, p: &Params, s: &Style) -> (Theta, Vec3) {
    let f = 0.9 * p.speed;
    let phi = TAU * f * t + s.phase;
    // Heading: 180° over 4 s, pause, and back, smoothly.
    let period = 8.0 / p.speed;
    let heading = PI * bell(t / period);
    let mut pose = Pose::new(p, heading, Quat::IDENTITY);
    for (left, ph) in [(true, phi), (false, phi + PI)] {
        let lift = 0.35 * p.amplitude * s.scale * pos2(ph.sin());
        pose.leg(left, lift, 2.0 * lift, lift);
        pose.arm(left, 1.2, 0.1 * ph.sin(), 0.3);
    }
    pose.spine(0.02, 0.0, s, t);
    (pose.theta(), Vec3::ZERO)
}

fn rest(_: f32, _: &Params, _: &Style) -> (Theta, Vec3) {
    (super::rest_pose(), Vec3::ZERO)
}

fn wave(t: f32, p: &Params, s: &Style) -> (Theta, Vec3) {
    let raise = (t / 0.8).min(1.0);
    let raise = raise * raise * (3.0 - 2.0 * raise);
    let mut pose = Pose::new(p, 0.0, rz(0.02 * (TAU * 0.3 * t).sin()));
    pose.arm(true, 1.2, 0.0, 0.2);
    // Right arm up by -(down): abducted above the horizontal, forearm up, waving.
    let w = 0.35 * p.amplitude * (TAU * 2.0 * p.speed * t + s.phase).sin() * raise;
    pose.set(17, rz(1.3f32.min(p.fit.arm_down) * (1.0 - raise) - 0.6 * raise));
    pose.set(19, rz(-(1.4 * raise + w).min(p.fit.elbow)));
    pose.leg(true, 0.0, 0.05, 0.0).leg(false, 0.0, 0.05, 0.0);
    pose.spine(0.0, 0.0, s, t);
    (pose.theta(), Vec3::ZERO)
}

fn arms_raise(t: f32, p: &Params, s: &Style) -> (Theta, Vec3) {
    let c = bell(t * 0.25 * p.speed);
    let down = 1.35 - (1.35 + 1.2 * p.amplitude.min(1.2)) * c;
    let mut pose = Pose::new(p, 0.0, Quat::IDENTITY);
    pose.arm(true, down, 0.15 * c, 0.15).arm(false, down, 0.15 * c, 0.15);
    pose.leg(true, 0.0, 0.05, 0.0).leg(false, 0.0, 0.05, 0.0);
    pose.spine(-0.05 * c, 0.0, s, t);
    (pose.theta(), Vec3::ZERO)
}

fn dance(t: f32, p: &Params, s: &Style) -> (Theta, Vec3) {
    let spin = TAU * 0.35 * p.speed;
    let heading = spin * t + s.phase;
    let beat = TAU * 1.0 * p.speed * t;
    let mut pose = Pose::new(p, heading, rz(0.12 * p.amplitude * beat.sin()));
    // The bounce −k·c² with c = C·bell(2·speed·t) falls at most at
    // k·C²·0.5625·ω²; C is kept under 0.9 g's worth (k = 0.46, the crouch's
    // drop per c² near standing).
    let omega = TAU * 2.0 * p.speed;
    let most = (0.9 * GRAVITY / (0.46 * 0.5625 * omega * omega)).sqrt();
    let c = (0.18 * p.amplitude).min(most) * bell(t * 2.0 * p.speed);
    let root = crouch(&mut pose, c);
    let arms = 0.3 + 0.25 * p.amplitude * beat.sin();
    pose.arm(true, arms, 0.2, 0.5 + 0.3 * beat.cos()).arm(false, -arms * 0.5, 0.2, 0.5 - 0.3 * beat.cos());
    pose.spine(0.05, 0.2 * beat.sin(), s, t);
    // The crouch moves the root back along the current facing; keep it on the spot.
    (pose.theta(), Vec3::new(0.0, 0.0, root.z))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3Swizzles;

    /// Largest |θ| per joint a person reaches (rad), generous.
    fn limit(joint: usize) -> f32 {
        match joint {
            0 => 4.0, // root: heading and upright
            1 | 2 => 2.3,
            4 | 5 => 2.5,
            7 | 8 => 1.2,
            3 | 6 | 9 => 0.8,
            12 | 15 => 0.8,
            16..=19 => 3.0,
            _ => 1.0,
        }
    }

    #[test]
    fn every_builtin_is_finite_and_within_joint_limits() {
        for name in names() {
            for seed in 0..3 {
                let m = generate(name, &Params { seed, ..Default::default() }).unwrap();
                assert_eq!(m.frames(), 301);
                for (f, pose) in m.poses.iter().enumerate() {
                    for (j, r) in pose.iter().enumerate() {
                        assert!(r.is_finite() && r.length() <= limit(j), "{name} frame {f} joint {j}: {r}");
                    }
                    // Knees only flex (positive about X).
                    for knee in [4, 5] {
                        assert!(pose[knee].x >= -1e-4 && pose[knee].yz().length() < 1e-4, "{name} knee {}", pose[knee]);
                    }
                }
            }
        }
    }

    /// Velocities are continuous: halving the time step halves the largest
    /// frame-to-frame change of velocity (a jump in velocity would not shrink).
    #[test]
    fn every_builtin_is_smooth() {
        let max_dv = |m: &Motion| {
            let dt = 1.0 / m.fps;
            let mut worst = 0.0f32;
            for f in 1..m.frames() - 1 {
                for j in 1..JOINTS {
                    let v0 = (m.poses[f][j] - m.poses[f - 1][j]) / dt;
                    let v1 = (m.poses[f + 1][j] - m.poses[f][j]) / dt;
                    worst = worst.max((v1 - v0).length());
                }
                let (v0, v1) = ((m.trans[f] - m.trans[f - 1]) / dt, (m.trans[f + 1] - m.trans[f]) / dt);
                worst = worst.max((v1 - v0).length());
            }
            worst
        };
        for name in names() {
            let p = Params { seconds: 4.0, ..Default::default() };
            let (a, b) =
                (max_dv(&generate_at(name, &p, 60.0).unwrap()), max_dv(&generate_at(name, &p, 120.0).unwrap()));
            assert!(b < 0.7 * a, "{name}: velocity change per step {a} at 60 fps, {b} at 120 fps");
        }
    }

    /// Nothing pulls a body down faster than gravity: over the whole range of
    /// speeds and amplitudes, no root accelerates downward by more than g
    /// (second differences at 240 fps). The gait's straight-leg bob had
    /// reached 1.8 g in a run and the jump's cosine apex 3 g.
    #[test]
    fn no_builtin_root_falls_faster_than_gravity() {
        for name in names() {
            for speed in [0.5, 0.8, 1.2, 2.0] {
                for amplitude in [0.5, 1.0, 1.5] {
                    let p = Params { speed, amplitude, seconds: 4.0, seed: 3, ..Default::default() };
                    let m = generate_at(name, &p, 240.0).unwrap();
                    let dt = 1.0 / m.fps;
                    let fall = (1..m.frames() - 1)
                        .map(|f| (m.trans[f + 1].z - 2.0 * m.trans[f].z + m.trans[f - 1].z) / (dt * dt))
                        .fold(f32::INFINITY, f32::min);
                    assert!(
                        fall >= -GRAVITY * 1.01,
                        "{name} at speed {speed}, amplitude {amplitude}: falls at {fall:.1} m/s²"
                    );
                }
            }
        }
    }

    /// A jump leaves the ground: its root rises above standing height by
    /// the height a ballistic arc reaches over the time it spends above it.
    #[test]
    fn jumps_fly() {
        let m = generate_at("jump", &Params { seconds: 2.0, ..Default::default() }, 240.0).unwrap();
        let top = m.trans.iter().map(|t| t.z).fold(f32::MIN, f32::max);
        let airborne = m.trans.iter().filter(|t| t.z > 0.0).count() as f32 / m.fps;
        let ballistic = GRAVITY * airborne * airborne / 8.0;
        assert!(top > 0.1 && (top - ballistic).abs() < 0.01, "apex {top} m, ballistic for {airborne} s: {ballistic} m");
    }

    #[test]
    fn bad_names_and_parameters_are_errors() {
        let e = generate("moonwalk", &Params::default()).unwrap_err().to_string();
        assert!(e.contains("unknown motion \"moonwalk\"") && e.contains("walk, run"), "{e}");
        assert!(generate("walk", &Params { speed: 3.0, ..Default::default() }).is_err());
        assert!(generate("walk", &Params { seconds: f32::NAN, ..Default::default() }).is_err());
    }

    #[test]
    fn seeds_vary_and_repeat() {
        let a = generate("walk", &Params { seed: 1, ..Default::default() }).unwrap();
        let b = generate("walk", &Params { seed: 1, ..Default::default() }).unwrap();
        let c = generate("walk", &Params { seed: 2, ..Default::default() }).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!(names().len() >= 8);
    }
}
