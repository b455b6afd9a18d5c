//! c3d's garment stage (paper §3.2): templates, Eq. 1 shaping, cuts,
//! resizing with tightness, sewing, outfit sampling.
//!
//! Templates are built on the open body's mean shape ([`template`]); the
//! generation steps each take a template and their sampled parameters:
//! [`shape`] (Eq. 1), [`cut_to`], [`cut_neckline`], [`open_front`],
//! [`resize`], then [`layer::clear_of`] for an outer garment over an inner
//! one. Outfit sampling ([`outfit::sample`]) draws those parameters;
//! sewing into a jumpsuit or dress happens where the garments meet the
//! solver (`c3d::outfit::build`), as sewing springs.

pub mod cut;
pub mod layer;
pub mod outfit;
pub mod pattern;
pub mod remesh;
pub mod resize;
pub mod sew;
pub mod shape;
pub mod template;
pub mod uv;

pub use remesh::collapse_short_edges;
pub use resize::{garment_betas, resize};
pub use shape::{cut_neckline, cut_to, open_front, shape, CutPart, Neckline, Shaping, NECK_DEPTH, OPENING_HALF_WIDTH};
pub use template::{axis, template, Axis, Kind, LoopName, Region, Template, TemplateError};
