//! c3d's cloth simulation stage: the GPU device, WGSL compute kernels and a
//! CPU twin of each kernel.
//!
//! Kernels live in the top-level `shaders/` folder, one file per stage, and
//! are embedded with `include_str!` (see [`shaders`]). Each kernel `X` has a
//! Rust host side in `kernels/X.rs` and a CPU twin in `cpu/X.rs` that takes
//! its bindings in the WGSL `@binding` order, so the two read side by side.
//!
//! The solver (`solver.rs`): predict, the springs by implicit Euler solved
//! with preconditioned conjugate gradients (springs and bending hinges),
//! the strain limit, contact, finalize.

pub mod cloth;
pub mod cpu;
pub mod device;
pub mod fabric;
pub mod kernels;
pub mod proximity;
pub mod shaders;
pub mod solver;

/// The independent penetration measure lives in `c3d-core`, where the
/// garment stage uses it too; re-exported under its old path.
pub use c3d_core::measure;

pub use cloth::{Cloth, ClothSpec};
pub use device::{AdapterSummary, DeviceError, Gpu};
pub use fabric::Fabric;
pub use kernels::integrate::{IntegrateParams, Integrator, Particles};
pub use solver::{Backend, Config, FrameQuality, GarmentQuality, SimError, Solver, Stages};
