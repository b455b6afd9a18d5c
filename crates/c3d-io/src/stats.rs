//! Summaries of point caches: value ranges and per-frame distances.

use c3d_core::glam::Vec3;

use crate::error::ErrorKind;
use crate::pointcache::PointCache;

/// The range of a cache's values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// Per-axis minimum (+inf when there are no values).
    pub min: Vec3,
    /// Per-axis maximum (−inf when there are no values).
    pub max: Vec3,
    /// The largest |coordinate| over all axes (0 when there are no values).
    pub max_abs: f32,
}

impl Range {
    pub fn of(values: &[Vec3]) -> Range {
        let (min, max) =
            values.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| (lo.min(p), hi.max(p)));
        let max_abs = values.iter().fold(0.0f32, |m, p| m.max(p.abs().max_element()));
        Range { min, max, max_abs }
    }
}

/// Vertex distances between two caches in one frame, in the caches' units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameDistance {
    pub max: f32,
    pub mean: f32,
}

/// Vertex distances per frame and over the whole file.
#[derive(Clone, Debug, PartialEq)]
pub struct Distance {
    pub frames: Vec<FrameDistance>,
    pub max: f32,
    pub mean: f32,
}

impl Distance {
    /// Compares two caches vertex by vertex. They must have the same points
    /// and samples.
    pub fn between(a: &PointCache, b: &PointCache) -> Result<Distance, ErrorKind> {
        if a.points() != b.points() || a.samples() != b.samples() {
            return Err(ErrorKind::CountMismatch {
                what: format!(
                    "{} points x {} samples vs {} points x {} samples",
                    a.points(),
                    a.samples(),
                    b.points(),
                    b.samples()
                ),
            });
        }
        let frames: Vec<FrameDistance> = a
            .frames()
            .zip(b.frames())
            .map(|(fa, fb)| {
                let (max, sum) = fa
                    .iter()
                    .zip(fb)
                    .map(|(p, q)| f64::from(p.distance(*q)))
                    .fold((0.0f64, 0.0f64), |(m, s), d| (m.max(d), s + d));
                FrameDistance { max: max as f32, mean: (sum / fa.len().max(1) as f64) as f32 }
            })
            .collect();
        let max = frames.iter().fold(0.0f32, |m, f| m.max(f.max));
        // Every frame has the same number of vertices, so the file mean is
        // the mean of the frame means.
        let mean = (frames.iter().map(|f| f64::from(f.mean)).sum::<f64>() / frames.len().max(1) as f64) as f32;
        Ok(Distance { frames, max, mean })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_and_distance() {
        let a = PointCache::from_frames(2, vec![Vec3::ZERO, Vec3::X, Vec3::ZERO, Vec3::new(0.0, -3.0, 0.0)]).unwrap();
        let r = Range::of(a.positions());
        assert_eq!((r.min, r.max, r.max_abs), (Vec3::new(0.0, -3.0, 0.0), Vec3::X, 3.0));
        let mut shifted = a.positions().to_vec();
        shifted[3].z += 0.5;
        let b = PointCache::from_frames(2, shifted).unwrap();
        let d = Distance::between(&a, &b).unwrap();
        assert_eq!(d.frames, vec![FrameDistance { max: 0.0, mean: 0.0 }, FrameDistance { max: 0.5, mean: 0.25 }]);
        assert_eq!((d.max, d.mean), (0.5, 0.125));
        let c = PointCache::from_frames(1, vec![Vec3::ZERO; 2]).unwrap();
        assert!(Distance::between(&a, &c).is_err());
    }
}
