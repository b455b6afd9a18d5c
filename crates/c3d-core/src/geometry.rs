//! Small geometric queries shared by the stages.

use glam::Vec3;

/// The point of triangle `t` closest to `p` (Ericson, Real-Time Collision
/// Detection, 5.1.5).
pub fn closest_on_triangle(p: Vec3, [a, b, c]: [Vec3; 3]) -> Vec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_points_on_each_region() {
        let t = [Vec3::ZERO, Vec3::X, Vec3::Y];
        assert!(closest_on_triangle(Vec3::new(0.2, 0.2, 1.0), t).abs_diff_eq(Vec3::new(0.2, 0.2, 0.0), 1e-6));
        assert_eq!(closest_on_triangle(Vec3::new(-1.0, -1.0, 0.0), t), Vec3::ZERO);
        assert_eq!(closest_on_triangle(Vec3::new(0.5, -1.0, 0.0), t), Vec3::new(0.5, 0.0, 0.0));
        assert!(closest_on_triangle(Vec3::new(1.0, 1.0, 0.0), t).abs_diff_eq(Vec3::new(0.5, 0.5, 0.0), 1e-6));
    }
}
