//! Sewing two boundary loops together (a jumpsuit's or dress's waist).
//!
//! Each pair becomes a zero-length sewing spring. Pairing every vertex of
//! one loop with its nearest on the other sends several vertices of the
//! denser loop to one point: the edges between them collapse and the next
//! ones must span a whole edge of the other loop, 50–80 % long on every
//! frame. Here the pairs follow arc length and are one to one: each vertex
//! of the loop with fewer vertices is sewn to a distinct vertex of the
//! other, in order around both, so no loop is pulled onto one point.

use c3d_core::glam::Vec3;

/// Pairs (index into `a`, index into `b`) sewing closed loops `a` and `b`
/// (vertex positions in loop order, either direction, any start): every
/// vertex of the shorter loop once, each to a distinct vertex of the
/// longer, both taken in order around the loops from a matched start.
pub fn sew_loops(a: &[Vec3], b: &[Vec3]) -> Vec<(usize, usize)> {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    if a.len() > b.len() {
        return sew_loops(b, a).into_iter().map(|(j, i)| (i, j)).collect();
    }
    let nearest = |p: Vec3| (0..b.len()).min_by(|&x, &y| b[x].distance_squared(p).total_cmp(&b[y].distance_squared(p)));
    let start = nearest(a[0]).expect("b has vertices");
    // Walk b the way a goes: the side whose next vertex lies nearer a's next.
    let (fwd, back) = (b[(start + 1) % b.len()], b[(start + b.len() - 1) % b.len()]);
    let a1 = a[1 % a.len()];
    let step = if fwd.distance_squared(a1) <= back.distance_squared(a1) { 1 } else { b.len() - 1 };
    let order: Vec<usize> = (0..b.len()).map(|k| (start + k * step) % b.len()).collect();
    // Arc length from the start, as a share of the loop's length.
    let fractions = |pts: &[Vec3]| {
        let mut t = vec![0.0f32; pts.len()];
        for k in 1..pts.len() {
            t[k] = t[k - 1] + pts[k].distance(pts[k - 1]);
        }
        let total = t[pts.len() - 1] + pts[pts.len() - 1].distance(pts[0]);
        t.iter().map(|x| x / total.max(1e-12)).collect::<Vec<f32>>()
    };
    let ta = fractions(a);
    let tb = fractions(&order.iter().map(|&k| b[k]).collect::<Vec<_>>());
    let mut pairs = Vec::with_capacity(a.len());
    let mut j = 0usize;
    for (i, &t) in ta.iter().enumerate() {
        // The nearest fraction at or after the last one taken, leaving room
        // for the vertices of a still to come.
        let last = b.len() - (a.len() - i);
        while j < last && (tb[j + 1] - t).abs() <= (tb[j] - t).abs() {
            j += 1;
        }
        pairs.push((i, order[j]));
        j += 1;
    }
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(n: usize, r: f32, phase: f32, z: f32, reverse: bool) -> Vec<Vec3> {
        let mut v: Vec<Vec3> = (0..n)
            .map(|k| {
                let a = phase + std::f32::consts::TAU * k as f32 / n as f32;
                Vec3::new(r * a.cos(), r * a.sin(), z)
            })
            .collect();
        if reverse {
            v.reverse();
        }
        v
    }

    /// Two waist-like loops of 40 and 57 vertices, opposite directions and
    /// shifted starts: one to one, in order, and every pair close.
    #[test]
    fn loops_sew_one_to_one_in_order() {
        let (a, b) = (circle(40, 0.15, 0.3, 0.0, false), circle(57, 0.16, 1.1, 0.005, true));
        for (x, y, swapped) in [(&a, &b, false), (&b, &a, true)] {
            let pairs = sew_loops(x, y);
            assert_eq!(pairs.len(), 40, "every vertex of the shorter loop");
            let longer: Vec<usize> = pairs.iter().map(|p| if swapped { p.0 } else { p.1 }).collect();
            let mut distinct = longer.clone();
            distinct.sort_unstable();
            distinct.dedup();
            assert_eq!(distinct.len(), 40, "each sewn to a distinct vertex");
            // Seam lengths: at most about one edge of the longer loop.
            let worst = pairs.iter().map(|&(i, j)| x[i].distance(y[j])).fold(0.0, f32::max);
            assert!(worst < 0.02, "a pair {worst} m apart");
        }
    }
}
