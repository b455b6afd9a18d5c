//! c3d's file formats, in pure Rust: PC2/PC16 point caches and OBJ meshes.
//!
//! **c3d-io knows nothing about the GPU.** Every error names its file; every
//! whole-file write is atomic (a temporary file, then a rename).

pub mod amass;
pub mod atomic;
pub mod bvh;
pub mod error;
pub mod glb;
pub mod mat;
pub mod npz;
pub mod obj;
pub mod pickle;
pub mod pointcache;
pub mod preview;
pub mod smpl;
pub mod stats;

pub use amass::{read_amass, Amass};
pub use bvh::{read_bvh, CMU_SCALE};
pub use error::{Error, ErrorKind, Result};
pub use obj::{read_obj, write_obj};
pub use pointcache::{
    convert, f16_error_bound, Conversion, Header, PointCache, PointCacheReader, PointCacheWriter, Precision,
};
pub use smpl::{default_model, read_body_model};
pub use stats::{Distance, FrameDistance, Range};
