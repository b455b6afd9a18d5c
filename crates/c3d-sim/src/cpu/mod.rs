//! CPU twins of the WGSL kernels, written to be read beside the shaders.
//! Each takes its bindings in the shader's `@binding` order.

pub mod implicit;
pub mod integrate;
pub mod solver;
