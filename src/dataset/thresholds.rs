//! Quality thresholds: what rejects a draw.

/// Quality thresholds: a sample is rejected at the first recorded frame
/// that passes one, for any garment. Penetration is the independent measure
/// (winding number of the whole posed body, `c3d_sim::measure`); strain is
/// per garment, over its stretch edges.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Thresholds {
    /// Share of a garment's vertices inside the body.
    pub inside_body: f32,
    /// The deepest a vertex may be inside the body, m.
    pub deepest_inside: f32,
    /// Share of outer-garment vertices behind the garment inside them.
    pub inside_inner: f32,
    /// Mean, 99th-percentile and largest edge strain of a garment (length
    /// over rest length, minus 1).
    pub mean_strain: f32,
    pub p99_strain: f32,
    pub max_strain: f32,
    /// Edges spanning a limb (one end inside the body, longer than 3× rest).
    pub spanning_edges: usize,
    /// How much faster than the body's fastest vertex a cloth vertex may
    /// move, m/s: a velocity spike.
    pub speed_over_body: f32,
    /// How far a garment may fall, on average, relative to the body vertices
    /// it lay over at rest, m: a garment sliding off the body. Checked on
    /// every simulated frame, the shape and pose transitions included
    /// (`c3d::simulate::Slide`).
    pub slide: f32,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            inside_body: 0.005,
            deepest_inside: 0.02,
            inside_inner: 0.02,
            mean_strain: 0.2,
            p99_strain: 1.0,
            max_strain: 10.0,
            spanning_edges: 0,
            speed_over_body: 10.0,
            slide: 0.12,
        }
    }
}

/// Why a recorded frame fails the thresholds, if it does; `garments` are
/// the garments' names and vertex counts, inner to outer.
pub fn frame_problem(
    q: &crate::simulate::FrameQualityRecord,
    garments: &[(&str, usize)],
    t: &Thresholds,
) -> Option<String> {
    let outer: usize = garments.iter().skip(1).map(|g| g.1).sum();
    let f = q.frame;
    let q = &q.q;
    for (k, g) in q.garments.iter().enumerate() {
        let (name, n) = garments.get(k).copied().unwrap_or(("garment", 0));
        let n = n.max(1);
        let which = format!("frame {f}: the {name}");
        if g.inside_body as f32 > t.inside_body * n as f32 {
            return Some(format!("{which}: {} of {n} vertices inside the body", g.inside_body));
        }
        if g.deepest_inside > t.deepest_inside {
            return Some(format!("{which}: a vertex {:.1} mm inside the body", g.deepest_inside * 1000.0));
        }
        if g.spanning_edges > t.spanning_edges {
            return Some(format!("{which}: {} edges span a limb", g.spanning_edges));
        }
        // NaN strain fails too.
        for (what, got, most) in [
            ("mean", g.mean_strain, t.mean_strain),
            ("p99", g.p99_strain, t.p99_strain),
            ("max", g.max_strain, t.max_strain),
        ] {
            if got.is_nan() || got > most {
                return Some(format!("{which}: {what} strain {:.1}%", got * 100.0));
            }
        }
        if g.max_speed > q.body_max_speed + t.speed_over_body {
            return Some(format!(
                "{which}: a vertex moves at {:.1} m/s, the body at most {:.1} m/s",
                g.max_speed, q.body_max_speed
            ));
        }
    }
    if outer > 0 && q.inside_inner as f32 > t.inside_inner * outer as f32 {
        return Some(format!("frame {f}: {} of {outer} outer vertices through the inner garment", q.inside_inner));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulate::FrameQualityRecord;
    use c3d_sim::{FrameQuality, GarmentQuality};

    fn record(garments: Vec<GarmentQuality>) -> FrameQualityRecord {
        FrameQualityRecord { frame: 7, q: FrameQuality { body_max_speed: 3.0, garments, ..Default::default() } }
    }

    #[test]
    fn each_threshold_rejects_the_garment_that_passes_it() {
        let t = Thresholds::default();
        let names = [("Trousers", 1000), ("Tshirt", 1000)];
        let clean = GarmentQuality {
            mean_strain: 0.02,
            p99_strain: 0.1,
            max_strain: 0.5,
            max_speed: 4.0,
            ..Default::default()
        };
        assert_eq!(frame_problem(&record(vec![clean.clone(), clean.clone()]), &names, &t), None);
        let cases = [
            (GarmentQuality { inside_body: 6, ..clean.clone() }, "6 of 1000 vertices inside the body"),
            (GarmentQuality { deepest_inside: 0.03, ..clean.clone() }, "30.0 mm inside"),
            (GarmentQuality { spanning_edges: 1, ..clean.clone() }, "1 edges span a limb"),
            (GarmentQuality { p99_strain: 1.5, ..clean.clone() }, "p99 strain 150.0%"),
            (GarmentQuality { max_strain: f32::NAN, ..clean.clone() }, "max strain NaN%"),
            (GarmentQuality { max_speed: 14.0, ..clean.clone() }, "moves at 14.0 m/s"),
        ];
        for (bad, why) in cases {
            let got = frame_problem(&record(vec![clean.clone(), bad]), &names, &t).expect(why);
            assert!(got.starts_with("frame 7: the Tshirt: ") && got.contains(why), "{got}");
        }
    }
}
