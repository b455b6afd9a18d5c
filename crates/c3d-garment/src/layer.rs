//! Layers at rest: an outer garment starts outside the one it covers.
//!
//! Each garment is made on the body on its own (template ease, Eq. 1,
//! resizing), so where two overlap (a t-shirt's hem over the trousers'
//! waistband) the outer one can lie under the inner one by up to a
//! centimetre. The solver's layering contact keeps a garment on the side
//! it starts on, so such a start stays crossed through the transitions and
//! the sample is rejected at its first frame.

use c3d_core::glam::Vec3;
use c3d_core::measure::Inside;
use c3d_core::TriMesh;

use crate::template::MIN_CLEARANCE;

/// Outer vertices farther than this from the inner garment are left alone.
const REACH: f32 = 0.02;

/// Moves each vertex of `outer` that lies under `inner` (behind its nearest
/// triangle, or in front by less than [`MIN_CLEARANCE`], and over that
/// triangle rather than beside its edge) out along the triangle's normal to
/// the clearance. `inner`'s faces are wound outward, as every garment's
/// are. Three rounds, since a moved vertex may find another nearest
/// triangle. Returns how many vertices moved in the first round.
pub fn clear_of(outer: &mut TriMesh, inner: &TriMesh) -> usize {
    let near = Inside::new(&inner.positions, &inner.faces);
    let mut first = 0;
    for round in 0..3 {
        let mut moved = 0;
        for o in &mut outer.positions {
            if let Some(push) = push_out_of(*o, &near) {
                *o += push;
                moved += 1;
            }
        }
        if round == 0 {
            first = moved;
        }
        if moved == 0 {
            break;
        }
    }
    first
}

/// The move that takes `o` to the clearance in front of the inner
/// garment's nearest triangle, where it is under it.
fn push_out_of(o: Vec3, inner: &Inside) -> Option<Vec3> {
    let (q, dist, t) = inner.closest(o)?;
    if dist > REACH {
        return None;
    }
    let f = inner.triangle(t);
    let n = (f[1] - f[0]).cross(f[2] - f[0]).normalize_or_zero();
    let ahead = (o - q).dot(n);
    // Over the triangle: the offset is mostly along its normal (a point
    // beside the garment's edge, past a waistband, is not under it).
    let over = ahead * ahead >= 0.25 * dist * dist;
    (ahead < MIN_CLEARANCE && over && n != Vec3::ZERO).then(|| n * (MIN_CLEARANCE - ahead))
}
