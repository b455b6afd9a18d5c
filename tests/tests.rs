//! c3d's integration tests: one binary, one module per area.

mod body;
mod cloth;
mod codec;
mod garment;
mod gpu;
mod model;
mod render;
