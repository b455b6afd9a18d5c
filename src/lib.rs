//! c3d: CLOTH3D-style data of clothed 3D humans.
//!
//! This facade joins the stage crates into one dependency for embedding
//! users. Shared types (meshes, glam) sit at the root; each stage is a module:
//!
//! - [`io`]: PC2/PC16 point caches and OBJ meshes;
//! - [`sim`]: the GPU device and cloth kernels with their CPU twins;
//! - [`garment`]: the garment stage (templates and cuts so far);
//!
//! The body stage will live in `c3d-core`, beside the shared types.

pub use c3d_core::*;

pub use c3d_garment as garment;
pub use c3d_io as io;
pub use c3d_sim as sim;

pub mod demo;
pub mod human;
pub mod outfit;
pub mod simulate;
pub mod standin;
