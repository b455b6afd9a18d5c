//! Types shared by every c3d stage.
//!
//! **Conventions** (hold for every model and file c3d touches): Z is up,
//! gravity points along −Z, lengths are metres, time is seconds. These are
//! Blender's and CLOTH3D's conventions.
//!
//! `c3d-core` knows nothing about files or the GPU; stage crates build on it
//! and never on each other.

pub mod body;
pub mod camera;
pub mod geometry;
pub mod measure;
pub mod mesh;
pub mod motion;
pub mod selfcollision;

pub use body::{BodyError, BodyModel, Gender, Posed, Shaped, Theta, JOINTS, JOINT_NAMES};
pub use glam;
pub use mesh::{MeshError, TriMesh};
pub use motion::{Motion, MotionError};
