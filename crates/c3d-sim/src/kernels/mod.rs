//! Host sides of the WGSL kernels: pipelines, buffers, dispatch.

pub mod integrate;
