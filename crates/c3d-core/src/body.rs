//! The parametric body in SMPL's layout, posed by linear blend skinning
//! exactly as SMPL defines it (paper §3.1).
//!
//! **Frames.** A model lives in SMPL's canonical frame: Y up, +Z forward,
//! +X the body's left, metres. θ has SMPL's meaning, so poses from AMASS,
//! CLOTH3D's `info.mat` or an SMPL file pose c3d's bodies the same way. The
//! *world* is Z up (Blender, CLOTH3D): as in AMASS and CLOTH3D, the root
//! orientation θ₀ carries the turn from the body's Y up to the world's Z up
//! ([`UPRIGHT`]), so θ = 0 is the model lying along the world's Y axis.

use glam::{Affine3A, Mat3, Mat3A, Quat, Vec3, Vec3A};
use rayon::prelude::*;

/// Joints in SMPL's order.
pub const JOINTS: usize = 24;

/// SMPL's joint names, in SMPL's order.
pub const JOINT_NAMES: [&str; JOINTS] = [
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hand",
    "right_hand",
];

/// SMPL's kinematic tree: the parent of each joint (the root has none).
pub const SMPL_PARENTS: [Option<usize>; JOINTS] = {
    let p = [0, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21];
    let mut out = [None; JOINTS];
    let mut j = 1;
    while j < JOINTS {
        out[j] = Some(p[j]);
        j += 1;
    }
    out
};

/// The root orientation (axis-angle) that stands a body upright in the
/// Z-up world, facing −Y: +90° about X.
pub const UPRIGHT: Vec3 = Vec3::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0);

/// Pose-corrective features: 9 per non-root joint.
pub const POSE_FEATURES: usize = (JOINTS - 1) * 9;

/// One frame's pose: an axis-angle rotation per joint, in the parent's frame.
pub type Theta = [Vec3; JOINTS];

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Gender {
    Female,
    Male,
}

impl Gender {
    /// CLOTH3D's code: 0 female, 1 male.
    pub fn code(self) -> u8 {
        self as u8
    }

    pub fn name(self) -> &'static str {
        match self {
            Gender::Female => "female",
            Gender::Male => "male",
        }
    }
}

impl std::str::FromStr for Gender {
    type Err = BodyError;
    fn from_str(s: &str) -> Result<Self, BodyError> {
        match s.trim().to_ascii_lowercase().as_str() {
            "female" | "f" | "0" => Ok(Gender::Female),
            "male" | "m" | "1" => Ok(Gender::Male),
            _ => Err(BodyError::UnknownGender(s.to_string())),
        }
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum BodyError {
    #[error("unknown gender {0:?} (female or male)")]
    UnknownGender(String),
    #[error("{got} shape coefficients, but the model has {max}")]
    TooManyBetas { got: usize, max: usize },
    #[error("non-finite shape coefficient beta{index} = {value}")]
    NonFiniteBeta { index: usize, value: f32 },
    #[error("non-finite pose value at joint {joint} ({name})", name = JOINT_NAMES[*joint])]
    NonFinitePose { joint: usize },
    #[error("invalid body model: {0}")]
    Invalid(String),
    #[error("{shapes} shapes for {frames} frames")]
    ShapesPerFrame { shapes: usize, frames: usize },
}

/// Sparse rows: for each row, (column, weight) pairs.
pub type SparseRows = Vec<Vec<(u32, f32)>>;

/// A body model in SMPL's layout.
#[derive(Clone, Debug)]
pub struct BodyModel {
    /// Rest vertices of the mean shape (V).
    pub template: Vec<Vec3>,
    /// Shape directions, vertex-major: vertex v, coefficient k at `v * num_betas + k`.
    pub shapedirs: Vec<Vec3>,
    pub num_betas: usize,
    /// Pose-corrective directions, vertex-major with [`POSE_FEATURES`] per vertex.
    pub posedirs: Option<Vec<Vec3>>,
    /// Joint regressor: 24 sparse rows over the vertices.
    pub regressor: SparseRows,
    /// Skinning weights: per vertex, sparse (joint, weight) pairs summing to 1.
    pub weights: SparseRows,
    pub parents: [Option<usize>; JOINTS],
    pub faces: Vec<[u32; 3]>,
    /// Body-part label (a joint index) per vertex.
    pub parts: Vec<u8>,
}

/// A shaped body in its rest pose.
#[derive(Clone, Debug)]
pub struct Shaped {
    pub vertices: Vec<Vec3>,
    pub joints: [Vec3; JOINTS],
}

/// A posed body.
#[derive(Clone, Debug)]
pub struct Posed {
    pub vertices: Vec<Vec3>,
    pub joints: [Vec3; JOINTS],
}

impl BodyModel {
    pub fn vertex_count(&self) -> usize {
        self.template.len()
    }

    /// Checks sizes, indices and the tree order every pose relies on.
    pub fn validate(&self) -> Result<(), BodyError> {
        let v = self.template.len();
        let bad = |m: String| Err(BodyError::Invalid(m));
        if v == 0 {
            return bad("no vertices".into());
        }
        if self.shapedirs.len() != v * self.num_betas {
            return bad(format!(
                "shapedirs hold {} entries for {v} vertices x {} betas",
                self.shapedirs.len(),
                self.num_betas
            ));
        }
        if let Some(p) = &self.posedirs {
            if p.len() != v * POSE_FEATURES {
                return bad(format!("posedirs hold {} entries, expected {v} x {POSE_FEATURES}", p.len()));
            }
        }
        if self.regressor.len() != JOINTS || self.weights.len() != v || self.parts.len() != v {
            return bad("regressor, weights or parts have the wrong number of rows".into());
        }
        for (j, p) in self.parents.iter().enumerate() {
            if j == 0 && p.is_some() || j > 0 && p.is_none_or(|p| p >= j) {
                return bad(format!("joint {j} has parent {p:?}; parents must precede their children"));
            }
        }
        let in_range =
            |rows: &SparseRows, n: usize| rows.iter().flatten().all(|&(i, w)| (i as usize) < n && w.is_finite());
        if !in_range(&self.regressor, v) || !in_range(&self.weights, JOINTS) {
            return bad("a regressor or weight index is out of range or not finite".into());
        }
        if self.faces.iter().flatten().any(|&i| i as usize >= v) {
            return bad("a face index is out of range".into());
        }
        let finite = |p: &[Vec3]| p.iter().all(|x| x.is_finite());
        if !finite(&self.template) || !finite(&self.shapedirs) || !self.posedirs.as_deref().is_none_or(finite) {
            return bad("non-finite vertex data".into());
        }
        Ok(())
    }

    /// The rest-pose body of shape β (missing coefficients are 0).
    /// Whether a positive β_k (0-based `k`) enlarges the body: its shape
    /// direction points away from the mean body's centroid on the whole.
    /// SMPL's first component grows one gender and shrinks the other; the
    /// open body's grows both. Tightness needs to know which.
    pub fn beta_grows(&self, k: usize) -> bool {
        if k >= self.num_betas || self.template.is_empty() {
            return true;
        }
        let centre = self.template.iter().sum::<Vec3>() / self.template.len() as f32;
        let spread: f32 = self
            .template
            .iter()
            .enumerate()
            .map(|(v, &t)| self.shapedirs[v * self.num_betas + k].dot(t - centre))
            .sum();
        spread >= 0.0
    }

    /// Whether β1 and β2 each enlarge the body: the signs tightness γ
    /// needs (see `c3d_garment::garment_betas`). SMPL's β2 thins the body
    /// as it grows; the open body's fattens it.
    pub fn size_betas_grow(&self) -> [bool; 2] {
        [self.beta_grows(0), self.beta_grows(1)]
    }

    pub fn shape(&self, betas: &[f32]) -> Result<Shaped, BodyError> {
        if betas.len() > self.num_betas {
            return Err(BodyError::TooManyBetas { got: betas.len(), max: self.num_betas });
        }
        if let Some((index, &value)) = betas.iter().enumerate().find(|(_, b)| !b.is_finite()) {
            return Err(BodyError::NonFiniteBeta { index: index + 1, value });
        }
        let b = self.num_betas;
        let vertices: Vec<Vec3> = self
            .template
            .par_iter()
            .enumerate()
            .map(|(v, &t)| t + betas.iter().zip(&self.shapedirs[v * b..]).map(|(&k, &d)| d * k).sum::<Vec3>())
            .collect();
        let joints = self.regress(&vertices);
        Ok(Shaped { vertices, joints })
    }

    /// Joint positions from vertices through the regressor.
    pub fn regress(&self, vertices: &[Vec3]) -> [Vec3; JOINTS] {
        std::array::from_fn(|j| self.regressor[j].iter().map(|&(i, w)| vertices[i as usize] * w).sum())
    }

    /// Poses a shaped body: rotations θ per joint, then a global translation.
    pub fn pose_shaped(&self, shaped: &Shaped, theta: &Theta, trans: Vec3) -> Result<Posed, BodyError> {
        if let Some(joint) = theta.iter().position(|r| !r.is_finite()) {
            return Err(BodyError::NonFinitePose { joint });
        }
        if !trans.is_finite() {
            return Err(BodyError::NonFinitePose { joint: 0 });
        }
        let rots: [Mat3; JOINTS] = std::array::from_fn(|j| Mat3::from_quat(Quat::from_scaled_axis(theta[j])));
        let j = &shaped.joints;
        let mut global = [Affine3A::IDENTITY; JOINTS];
        for k in 0..JOINTS {
            let (offset, parent) = match self.parents[k] {
                Some(p) => (j[k] - j[p], global[p]),
                None => (j[k], Affine3A::IDENTITY),
            };
            global[k] = parent * Affine3A::from_mat3_translation(rots[k], offset);
        }
        // Skinning transforms: global transform of each joint, relative to its rest position.
        let skin: [Affine3A; JOINTS] = std::array::from_fn(|k| global[k] * Affine3A::from_translation(-j[k]));
        let features = self.posedirs.as_ref().map(|_| pose_features(&rots));
        let t = Vec3A::from(trans);
        let vertices = shaped
            .vertices
            .par_iter()
            .enumerate()
            .map(|(v, &rest)| {
                let mut p = Vec3A::from(rest);
                if let (Some(dirs), Some(f)) = (&self.posedirs, &features) {
                    let d = &dirs[v * POSE_FEATURES..(v + 1) * POSE_FEATURES];
                    p += Vec3A::from(d.iter().zip(f).map(|(&d, &x)| d * x).sum::<Vec3>());
                }
                let mut m = Mat3A::ZERO;
                let mut o = Vec3A::ZERO;
                for &(k, w) in &self.weights[v] {
                    let a = &skin[k as usize];
                    m += a.matrix3 * w;
                    o += a.translation * w;
                }
                Vec3::from(m * p + o + t)
            })
            .collect();
        let joints = std::array::from_fn(|k| Vec3::from(global[k].translation + t));
        Ok(Posed { vertices, joints })
    }

    /// Shapes and poses in one call.
    pub fn pose(&self, betas: &[f32], theta: &Theta, trans: Vec3) -> Result<Posed, BodyError> {
        self.pose_shaped(&self.shape(betas)?, theta, trans)
    }

    /// Poses many frames of one shape, in parallel.
    pub fn pose_frames(&self, betas: &[f32], thetas: &[Theta], trans: &[Vec3]) -> Result<Vec<Posed>, BodyError> {
        let shaped = self.shape(betas)?;
        thetas.par_iter().zip(trans).map(|(theta, &t)| self.pose_shaped(&shaped, theta, t)).collect()
    }
}

/// A motion posed on one body, standing on the ground.
#[derive(Clone, Debug)]
pub struct PosedMotion {
    pub frames: Vec<Posed>,
    /// SMPL's `trans` per frame: what, added after skinning, put each frame
    /// where it is (as CLOTH3D's `info.mat` stores it).
    pub smpl_trans: Vec<Vec3>,
}

impl BodyModel {
    /// Poses every frame of a motion on shape β, in parallel. The root joint
    /// follows `motion.trans`, shifted vertically so that the lowest vertex
    /// over the whole motion touches z = 0 (see `crate::motion`).
    pub fn pose_motion(&self, betas: &[f32], motion: &crate::motion::Motion) -> Result<PosedMotion, BodyError> {
        let shaped = self.shape(betas)?;
        self.pose_motion_with(motion, |_| &shaped)
    }

    /// As [`BodyModel::pose_motion`], with shape `betas[f]` on frame `f`
    /// (a [`crate::motion::Schedule`]'s shape transition); the root joint
    /// of each frame's shape follows `motion.trans`.
    pub fn pose_schedule(&self, betas: &[Vec<f32>], motion: &crate::motion::Motion) -> Result<PosedMotion, BodyError> {
        if betas.len() != motion.poses.len() {
            return Err(BodyError::ShapesPerFrame { shapes: betas.len(), frames: motion.poses.len() });
        }
        // Shape each distinct β once (a schedule repeats its last one).
        let mut shapes: Vec<Shaped> = Vec::new();
        let mut which = Vec::with_capacity(betas.len());
        for (f, b) in betas.iter().enumerate() {
            if f == 0 || *b != betas[f - 1] {
                shapes.push(self.shape(b)?);
            }
            which.push(shapes.len() - 1);
        }
        self.pose_motion_with(motion, |f| &shapes[which[f]])
    }

    fn pose_motion_with<'s>(
        &self,
        motion: &crate::motion::Motion,
        shaped: impl Fn(usize) -> &'s Shaped + Sync,
    ) -> Result<PosedMotion, BodyError> {
        let mut frames: Vec<Posed> = motion
            .poses
            .par_iter()
            .zip(&motion.trans)
            .enumerate()
            .map(|(f, (theta, &t))| self.pose_shaped(shaped(f), theta, t - shaped(f).joints[0]))
            .collect::<Result<_, _>>()?;
        let lowest = frames.iter().flat_map(|f| f.vertices.iter().map(|v| v.z)).fold(f32::INFINITY, f32::min);
        let lift = Vec3::new(0.0, 0.0, -lowest);
        frames.par_iter_mut().for_each(|f| {
            f.vertices.iter_mut().for_each(|v| *v += lift);
            f.joints.iter_mut().for_each(|j| *j += lift);
        });
        let smpl_trans = motion.trans.iter().enumerate().map(|(f, &t)| t - shaped(f).joints[0] + lift).collect();
        Ok(PosedMotion { frames, smpl_trans })
    }
}

/// SMPL's pose-corrective features: (R_j − I) flattened row-major, joints 1..23.
fn pose_features(rots: &[Mat3; JOINTS]) -> [f32; POSE_FEATURES] {
    let mut f = [0.0; POSE_FEATURES];
    for (j, r) in rots.iter().enumerate().skip(1) {
        for row in 0..3 {
            for col in 0..3 {
                let identity = if row == col { 1.0 } else { 0.0 };
                f[(j - 1) * 9 + row * 3 + col] = r.col(col)[row] - identity;
            }
        }
    }
    f
}

/// Area-weighted vertex normals of a triangle mesh.
pub fn vertex_normals(vertices: &[Vec3], faces: &[[u32; 3]]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; vertices.len()];
    for f in faces {
        let [a, b, c] = f.map(|i| vertices[i as usize]);
        let face = (b - a).cross(c - a);
        for &i in f {
            n[i as usize] += face;
        }
    }
    n.iter().map(|v| v.normalize_or_zero()).collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A two-joint toy: a 1 m bar along +Y from the pelvis, skinned half to
    /// the pelvis, half to spine1; every other joint sits at the origin.
    pub fn toy() -> BodyModel {
        let template = vec![Vec3::ZERO, Vec3::Y, Vec3::new(0.0, 2.0, 0.0)];
        let mut regressor: SparseRows = vec![vec![(0, 1.0)]; JOINTS];
        regressor[3] = vec![(1, 1.0)];
        BodyModel {
            shapedirs: vec![Vec3::ZERO, Vec3::Y, Vec3::new(0.0, 2.0, 0.0)],
            num_betas: 1,
            template,
            posedirs: None,
            regressor,
            weights: vec![vec![(0, 1.0)], vec![(0, 0.5), (3, 0.5)], vec![(3, 1.0)]],
            parents: SMPL_PARENTS,
            faces: vec![[0, 1, 2]],
            parts: vec![0, 3, 3],
        }
    }

    #[test]
    fn zero_pose_is_the_shaped_template() {
        let m = toy();
        m.validate().unwrap();
        let p = m.pose(&[0.5], &[Vec3::ZERO; JOINTS], Vec3::ZERO).unwrap();
        assert_eq!(p.vertices, vec![Vec3::ZERO, Vec3::new(0.0, 1.5, 0.0), Vec3::new(0.0, 3.0, 0.0)]);
        assert_eq!(p.joints[3], Vec3::new(0.0, 1.5, 0.0));
    }

    #[test]
    fn spine_rotation_bends_the_bar_and_global_rotation_rotates_all() {
        let m = toy();
        let mut theta = [Vec3::ZERO; JOINTS];
        theta[3] = Vec3::new(0.0, 0.0, std::f32::consts::FRAC_PI_2);
        let p = m.pose(&[], &theta, Vec3::ZERO).unwrap();
        // The tip rotates 90° about Z around spine1 at (0,1,0): to (-1,1,0).
        assert!(p.vertices[2].abs_diff_eq(Vec3::new(-1.0, 1.0, 0.0), 1e-6), "{}", p.vertices[2]);
        let mut theta = [Vec3::ZERO; JOINTS];
        theta[0] = UPRIGHT;
        let p = m.pose(&[], &theta, Vec3::new(1.0, 0.0, 0.0)).unwrap();
        assert!(p.vertices[2].abs_diff_eq(Vec3::new(1.0, 0.0, 2.0), 1e-6), "Y up becomes Z up: {}", p.vertices[2]);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let m = toy();
        assert_eq!(m.shape(&[0.0, 1.0]).unwrap_err(), BodyError::TooManyBetas { got: 2, max: 1 });
        assert!(matches!(m.shape(&[f32::NAN]), Err(BodyError::NonFiniteBeta { index: 1, .. })));
        let mut theta = [Vec3::ZERO; JOINTS];
        theta[5].x = f32::INFINITY;
        assert_eq!(m.pose(&[], &theta, Vec3::ZERO).unwrap_err(), BodyError::NonFinitePose { joint: 5 });
        let mut bad = toy();
        bad.parents[4] = Some(7);
        assert!(bad.validate().is_err());
    }
}
