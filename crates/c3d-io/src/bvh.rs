//! CMU BVH motion capture, retargeted onto SMPL's 24 joints.
//!
//! The parser is written here: the one BVH crate (`bvh_anim` 0.4, 2019) pins
//! `lexical` 2 and `smallvec` 0.6, which are unmaintained and have soundness
//! advisories, and BVH's grammar is small.
//!
//! **Retargeting.** Each SMPL joint takes the global rotation of a CMU joint
//! by name (below); unmapped joints in between (LHipJoint, Neck1, …) are
//! absorbed, because SMPL's local rotation is computed from globals:
//! `R_local(j) = G(parent(j))⁻¹ · G(j)`. CMU's rest pose (all channels 0) is
//! a T-pose in a Y-up frame facing +Z, as SMPL's, so globals carry over; the
//! root then gets [`c3d_core::body::UPRIGHT`] for the Z-up world. Each joint's
//! channels are applied in the order the file lists them.
//!
//! **Units.** CMU's BVH files (the cgspeed conversion) store lengths in the
//! ASF unit of 1/0.45 inch: [`CMU_SCALE`] = 0.0254 / 0.45 = 0.05644 m per
//! unit. Other BVH sources use other units (Mixamo: cm, scale 0.01).

use std::path::Path;

use c3d_core::body::{Theta, JOINTS, SMPL_PARENTS, UPRIGHT};
use c3d_core::glam::{Quat, Vec3};
use c3d_core::motion::{axis_angle, Motion};

use crate::error::{AtPath, ErrorKind, Result};

/// Metres per CMU BVH unit.
pub const CMU_SCALE: f32 = 0.0254 / 0.45;

/// CMU joint name for each SMPL joint, in SMPL order.
const CMU_NAMES: [&[&str]; JOINTS] = [
    &["Hips"],
    &["LeftUpLeg"],
    &["RightUpLeg"],
    &["LowerBack"],
    &["LeftLeg"],
    &["RightLeg"],
    &["Spine"],
    &["LeftFoot"],
    &["RightFoot"],
    &["Spine1"],
    &["LeftToeBase"],
    &["RightToeBase"],
    &["Neck"],
    &["LeftShoulder"],
    &["RightShoulder"],
    &["Head"],
    &["LeftArm"],
    &["RightArm"],
    &["LeftForeArm"],
    &["RightForeArm"],
    &["LeftHand"],
    &["RightHand"],
    &["LeftFingerBase", "LeftHandIndex1"],
    &["RightFingerBase", "RightHandIndex1"],
];

#[derive(Clone, Copy, Debug, PartialEq)]
enum Channel {
    Pos(usize),
    Rot(usize),
}

#[derive(Debug)]
struct Joint {
    name: String,
    parent: Option<usize>,
    channels: Vec<Channel>,
    /// Index of this joint's first channel in a frame's values.
    first: usize,
}

/// A parsed BVH file.
#[derive(Debug)]
pub struct Bvh {
    joints: Vec<Joint>,
    frame_time: f32,
    /// Per frame, all channel values in file order.
    frames: Vec<Vec<f32>>,
}

fn err(line: usize, msg: impl Into<String>) -> ErrorKind {
    ErrorKind::Obj { line, msg: msg.into() }
}

/// Whitespace-separated words with their line numbers.
struct Words<'a> {
    words: Vec<(usize, &'a str)>,
    at: usize,
}

impl<'a> Words<'a> {
    fn new(text: &'a str) -> Self {
        let words = text.lines().enumerate().flat_map(|(n, l)| l.split_whitespace().map(move |w| (n + 1, w))).collect();
        Words { words, at: 0 }
    }
    fn next(&mut self, what: &str) -> Result<(usize, &'a str), ErrorKind> {
        let w = self.words.get(self.at).copied();
        self.at += 1;
        let last = self.words.last().map_or(1, |w| w.0);
        w.ok_or_else(|| err(last, format!("unexpected end of file, expected {what}")))
    }
    fn expect(&mut self, want: &str) -> Result<(), ErrorKind> {
        let (line, w) = self.next(want)?;
        if w == want {
            Ok(())
        } else {
            Err(err(line, format!("expected {want:?}, found {w:?}")))
        }
    }
    fn number<T: std::str::FromStr>(&mut self, what: &str) -> Result<T, ErrorKind> {
        let (line, w) = self.next(what)?;
        w.parse().map_err(|_| err(line, format!("bad {what} {w:?}")))
    }
}

impl Bvh {
    pub fn parse(text: &str) -> Result<Bvh, ErrorKind> {
        let mut w = Words::new(text);
        w.expect("HIERARCHY")?;
        let mut joints: Vec<Joint> = Vec::new();
        let mut stack: Vec<Option<usize>> = Vec::new();
        let mut channel_count = 0;
        loop {
            let (line, word) = w.next("a joint or MOTION")?;
            match word {
                "ROOT" | "JOINT" | "End" => {
                    let (_, name) = w.next("a joint name")?;
                    if word == "ROOT" && !joints.is_empty() {
                        return Err(err(line, "only one ROOT is supported"));
                    }
                    if word != "ROOT" && stack.is_empty() {
                        return Err(err(line, format!("{word} outside ROOT")));
                    }
                    if word == "End" {
                        stack.push(None); // an End Site has no channels
                    } else {
                        let parent = stack.last().copied().flatten();
                        joints.push(Joint { name: name.to_string(), parent, channels: vec![], first: channel_count });
                        stack.push(Some(joints.len() - 1));
                    }
                    w.expect("{")?;
                }
                "OFFSET" => {
                    for _ in 0..3 {
                        w.number::<f32>("OFFSET value")?;
                    }
                }
                "CHANNELS" => {
                    let n: usize = w.number("channel count")?;
                    let Some(&Some(j)) = stack.last() else {
                        return Err(err(line, "CHANNELS outside a joint"));
                    };
                    if n > 6 {
                        return Err(err(line, format!("{n} channels for one joint (at most 6)")));
                    }
                    for _ in 0..n {
                        let (line, c) = w.next("a channel")?;
                        let lower = c.to_ascii_lowercase();
                        let axis = match lower.as_bytes().first() {
                            Some(b'x') => 0,
                            Some(b'y') => 1,
                            Some(b'z') => 2,
                            _ => return Err(err(line, format!("unknown channel {c:?}"))),
                        };
                        joints[j].channels.push(match &lower[1..] {
                            "position" => Channel::Pos(axis),
                            "rotation" => Channel::Rot(axis),
                            _ => return Err(err(line, format!("unknown channel {c:?}"))),
                        });
                    }
                    channel_count += n;
                }
                "}" => {
                    if stack.pop().is_none() {
                        return Err(err(line, "unbalanced }"));
                    }
                }
                "MOTION" => break,
                other => return Err(err(line, format!("unexpected {other:?} in HIERARCHY"))),
            }
        }
        if joints.is_empty() || !stack.is_empty() {
            return Err(ErrorKind::Format("the hierarchy is empty or its braces don't balance".into()));
        }
        w.expect("Frames:")?;
        let frames: usize = w.number("frame count")?;
        w.expect("Frame")?;
        w.expect("Time:")?;
        let frame_time: f32 = w.number("frame time")?;
        if !(frame_time.is_finite() && frame_time > 0.0) {
            return Err(ErrorKind::Format(format!("frame time {frame_time} must be positive")));
        }
        if frames == 0 {
            return Err(ErrorKind::Format("the file has no frames".into()));
        }
        let remaining = w.words.len().saturating_sub(w.at);
        if remaining != frames.saturating_mul(channel_count) {
            return Err(err(
                w.words.last().map_or(0, |x| x.0),
                format!("{remaining} motion values for {frames} frames x {channel_count} channels"),
            ));
        }
        let mut data = Vec::with_capacity(frames);
        for _ in 0..frames {
            let mut row = Vec::with_capacity(channel_count);
            for _ in 0..channel_count {
                let v: f32 = w.number("motion value")?;
                if !v.is_finite() {
                    return Err(err(w.words[w.at - 1].0, "non-finite motion value"));
                }
                row.push(v);
            }
            data.push(row);
        }
        Ok(Bvh { joints, frame_time, frames: data })
    }

    pub fn joint_names(&self) -> Vec<&str> {
        self.joints.iter().map(|j| j.name.as_str()).collect()
    }

    /// Retargets onto SMPL's joints (module docs), with `scale` metres per unit.
    pub fn to_motion(&self, name: &str, scale: f32) -> Result<Motion, ErrorKind> {
        let find = |names: &[&str]| self.joints.iter().position(|j| names.contains(&j.name.as_str()));
        let map: [Option<usize>; JOINTS] = std::array::from_fn(|j| find(CMU_NAMES[j]));
        if map[0] != Some(0) {
            return Err(ErrorKind::Format("the root joint must be CMU's \"Hips\"".into()));
        }
        let missing: Vec<&str> =
            [1, 2, 4, 5, 16, 17, 18, 19].iter().filter(|&&j| map[j].is_none()).map(|&j| CMU_NAMES[j][0]).collect();
        if !missing.is_empty() {
            return Err(ErrorKind::Format(format!("not a CMU skeleton: no joint named {}", missing.join(", "))));
        }
        let up = Quat::from_scaled_axis(UPRIGHT);
        let mut poses = Vec::with_capacity(self.frames.len());
        let mut trans = Vec::with_capacity(self.frames.len());
        for row in &self.frames {
            let mut global = vec![Quat::IDENTITY; self.joints.len()];
            let mut root = Vec3::ZERO;
            for (b, joint) in self.joints.iter().enumerate() {
                let mut local = Quat::IDENTITY;
                for (k, ch) in joint.channels.iter().enumerate() {
                    let v = row[joint.first + k];
                    match *ch {
                        Channel::Rot(axis) => local *= Quat::from_axis_angle(Vec3::AXES[axis], v.to_radians()),
                        Channel::Pos(axis) if b == 0 => root[axis] = v,
                        Channel::Pos(_) => {}
                    }
                }
                global[b] = joint.parent.map_or(local, |p| global[p] * local);
            }
            // A missing SMPL joint takes its SMPL parent's rotation.
            let mut g = [Quat::IDENTITY; JOINTS];
            for j in 0..JOINTS {
                g[j] = match (map[j], SMPL_PARENTS[j]) {
                    (Some(b), _) => global[b],
                    (None, Some(p)) => g[p],
                    (None, None) => Quat::IDENTITY,
                };
            }
            let theta: Theta = std::array::from_fn(|j| match SMPL_PARENTS[j] {
                None => axis_angle(up * g[0]),
                Some(p) => axis_angle(g[p].inverse() * g[j]),
            });
            poses.push(theta);
            trans.push(up * root * scale);
        }
        Motion::new(name, 1.0 / self.frame_time, poses, trans).map_err(|e| ErrorKind::Format(e.to_string()))
    }
}

/// Reads a CMU BVH file as a motion named after the file.
pub fn read_bvh(path: impl AsRef<Path>, scale: f32) -> Result<Motion> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).at(path)?;
    let text = std::str::from_utf8(&bytes).map_err(|_| ErrorKind::Format("not UTF-8 text".into())).at(path)?;
    let name = path.file_stem().map_or("bvh".into(), |s| s.to_string_lossy().into_owned());
    Bvh::parse(text).and_then(|b| b.to_motion(&name, scale)).at(path)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A CMU-named skeleton with two frames: frame 0 at rest, frame 1 with
    /// the left knee bent 90° (channels in Z Y X order) and the hips moved.
    pub const TINY_CMU: &str = "HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT LHipJoint { OFFSET 1 0 0 CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT LeftUpLeg { OFFSET 1 -1 0 CHANNELS 3 Zrotation Yrotation Xrotation
      JOINT LeftLeg { OFFSET 0 -7 0 CHANNELS 3 Zrotation Yrotation Xrotation
        End Site { OFFSET 0 -7 0 } } } }
  JOINT RightUpLeg { OFFSET -2 -1 0 CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT RightLeg { OFFSET 0 -7 0 CHANNELS 3 Zrotation Yrotation Xrotation
      End Site { OFFSET 0 -7 0 } } }
  JOINT LowerBack { OFFSET 0 1 0 CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT LeftArm { OFFSET 2 5 0 CHANNELS 3 Zrotation Yrotation Xrotation
      JOINT LeftForeArm { OFFSET 5 0 0 CHANNELS 3 Zrotation Yrotation Xrotation
        End Site { OFFSET 5 0 0 } } }
    JOINT RightArm { OFFSET -2 5 0 CHANNELS 3 Zrotation Yrotation Xrotation
      JOINT RightForeArm { OFFSET -5 0 0 CHANNELS 3 Zrotation Yrotation Xrotation
        End Site { OFFSET -5 0 0 } } } }
}
MOTION
Frames: 2
Frame Time: 0.008333
0 17 0 0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0
1 17 2 0 0 0  0 0 10  0 0 0  0 0 90  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0
";

    #[test]
    fn cmu_skeleton_retargets() {
        let m = Bvh::parse(TINY_CMU).unwrap().to_motion("tiny", CMU_SCALE).unwrap();
        assert_eq!(m.frames(), 2);
        assert!((m.fps - 120.0).abs() < 0.01);
        // Rest: upright root, zero elsewhere.
        assert!(m.poses[0][0].abs_diff_eq(UPRIGHT, 1e-6));
        assert!(m.poses[0][1..].iter().all(|r| r.length() < 1e-6));
        // Frame 1: LHipJoint's 10° about X is absorbed into the left hip; the knee bends 90° about X.
        assert!(m.poses[1][1].abs_diff_eq(Vec3::new(10f32.to_radians(), 0.0, 0.0), 1e-5), "{}", m.poses[1][1]);
        assert!(m.poses[1][4].abs_diff_eq(Vec3::new(90f32.to_radians(), 0.0, 0.0), 1e-5), "{}", m.poses[1][4]);
        // Y-up (1, 17, 2) units becomes Z-up (1, -2, 17) x scale.
        assert!(m.trans[1].abs_diff_eq(Vec3::new(1.0, -2.0, 17.0) * CMU_SCALE, 1e-5), "{}", m.trans[1]);
    }

    #[test]
    fn channel_order_is_honoured() {
        // Z then X: R = Rz(90) * Rx(90), not Rx * Rz.
        let text = TINY_CMU.replace(
            "0 0 90  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0\n",
            "90 0 90  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0  0 0 0\n",
        );
        let m = Bvh::parse(&text).unwrap().to_motion("t", 1.0).unwrap();
        let want = Quat::from_rotation_z(90f32.to_radians()) * Quat::from_rotation_x(90f32.to_radians());
        let got = Quat::from_scaled_axis(m.poses[1][4]);
        assert!(got.dot(want).abs() > 1.0 - 1e-6, "{got} vs {want}");
    }

    #[test]
    fn malformed_files_name_the_line() {
        let e = Bvh::parse("HIERARCHY\nROOT Hips\n{\n  CHANNELS 2 Xposition Wobble\n").unwrap_err().to_string();
        assert_eq!(e, "line 4: unknown channel \"Wobble\"");
        let e = Bvh::parse(&TINY_CMU.replace("Frames: 2", "Frames: 3")).unwrap_err().to_string();
        assert!(e.contains("motion values for 3 frames"), "{e}");
        let e = Bvh::parse(&TINY_CMU.replace("0.008333", "-1")).unwrap_err().to_string();
        assert!(e.contains("frame time"), "{e}");
        let e = Bvh::parse(&TINY_CMU.replace("LeftLeg", "LeftShin")).unwrap().to_motion("x", 1.0).unwrap_err();
        assert!(e.to_string().contains("no joint named LeftLeg"), "{e}");
        assert!(Bvh::parse("").is_err());
    }
}
