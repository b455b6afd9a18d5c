//! c3d: CLOTH3D-style data of clothed 3D humans.
//!
//! This facade joins the stage crates into one dependency for embedding
//! users. Shared types and the body stage (meshes, glam, the body model,
//! motions, self-collision) sit at the root, from `c3d-core`; each other
//! stage is a module:
//!
//! - [`io`]: PC2/PC16 point caches, OBJ, MAT, previews;
//! - [`sim`]: the GPU device and cloth solver with its CPU twin;
//! - [`garment`]: templates, shaping, cuts, resizing, outfit sampling;
//! - [`model`]: the learned garment model's data side and ONNX runtime;
//!
//! and the pipeline joins them: [`human`] (body and motion),
//! [`outfit`] (garments on a body), [`simulate`] (one simulation),
//! [`dataset`] (many, in CLOTH3D's layout), [`generate`] (a garment from
//! the trained SVAE decoder, no simulation), [`evaluate`] (Tab. 3 on a
//! dataset's held-out split), [`render`] (a sample's videos and maps from
//! its camera, on wgpu).

pub use c3d_core::*;

pub use c3d_garment as garment;
pub use c3d_io as io;
pub use c3d_model as model;
pub use c3d_sim as sim;

pub mod dataset;
pub mod demo;
pub mod evaluate;
pub mod export;
pub mod generate;
pub mod human;
pub mod outfit;
pub mod render;
pub mod simulate;
pub mod standin;
