//! c3d's garment stage (paper §3.2): templates, Eq. 1 shaping, cuts,
//! resizing with tightness, sewing, outfit sampling.
//!
//! Built so far: plane cuts with clean boundary loops (`cut`). Templates,
//! shaping, resizing, sewing and outfit sampling are not built yet.

pub mod cut;
pub mod outfit;
pub mod resize;
pub mod shape;
pub mod template;

pub use resize::{garment_betas, resize};
pub use shape::{cut_to, shape, CutPart, Shaping};
pub use template::{axis, template, Axis, Kind, LoopName, Region, Template, TemplateError};
