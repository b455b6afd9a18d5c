//! c3d's cloth simulation stage: the GPU device, WGSL compute kernels and a
//! CPU twin of each kernel.
//!
//! Kernels live in the top-level `shaders/` folder, one file per stage, and
//! are embedded with `include_str!` (see [`shaders`]). Each kernel `X` has a
//! Rust host side in `kernels/X.rs` and a CPU twin in `cpu/X.rs` that takes
//! its bindings in the WGSL `@binding` order, so the two read side by side.
//!
//! Built so far: the device and the predict (integrate) kernel. The cloth
//! solver itself (springs, bending, collisions) is not built yet.

pub mod cpu;
pub mod device;
pub mod kernels;
pub mod shaders;

pub use device::{AdapterSummary, DeviceError, Gpu};
pub use kernels::integrate::{IntegrateParams, Integrator, Particles};
