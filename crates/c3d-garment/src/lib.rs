//! c3d's garment stage (paper §3.2): templates, Eq. 1 shaping, cuts,
//! resizing with tightness, sewing, outfit sampling.
//!
//! Not built yet: this crate is a placeholder in the workspace layout.
