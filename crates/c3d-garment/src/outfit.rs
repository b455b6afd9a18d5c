//! Outfit sampling (paper §3.2, supplementary §7.1): which garments, their
//! Eq. 1 shaping and cut lengths, tightness, fabrics, elastics and texture,
//! drawn from a seed. The draw is plain data ([`OutfitParams`]), saved as
//! `outfit.json`, so the same outfit can be rebuilt from it.
//!
//! Types are balanced as in CLOTH3D: a third of outfits are one full-body
//! garment (jumpsuit or dress), the rest an upper (t-shirt or top) and a
//! lower (trousers or skirt) garment, each choice even. Gender: male
//! outfits draw no skirts and no dresses (CLOTH3D's male templates had
//! none); female outfits draw from every type.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use crate::shape::{CutPart, Neckline, Shaping, NECK_DEPTH};
use crate::template::Kind;

/// Fabrics by garment position (the rule).
pub const UPPER_FABRICS: [&str; 2] = ["cotton", "silk"];
pub const OTHER_FABRICS: [&str; 4] = ["cotton", "silk", "denim", "leather"];

/// Ranges of Eq. 1 (m of width per m of axis) and of x_offset's share of
/// the axis. T-shirts and trousers: α1 < 0 < α2 (narrowing, then flaring
/// past x_offset); skirts: α1 > α2 = 0 (flaring all the way).
pub const ALPHA1_NARROW: (f32, f32) = (-0.15, -0.02);
pub const ALPHA2_FLARE: (f32, f32) = (0.05, 0.4);
pub const ALPHA1_SKIRT: (f32, f32) = (0.05, 0.6);

/// The chance of an open front on the t-shirt of a two-piece outfit (a
/// jumpsuit's or dress's upper half is sewn along its hem, so it stays
/// closed; a top has no sleeves to hold it on).
pub const OPEN_FRONT: f64 = 0.25;

/// Tightness γ range for both components (paper).
pub const TIGHTNESS: (f32, f32) = (-1.5, 0.5);

/// The full-body garments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Whole {
    Jumpsuit,
    Dress,
}

/// A texture: a colour (RGB in 0..1) or a pattern.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "type", content = "data", rename_all = "lowercase")]
pub enum Texture {
    Color([f32; 3]),
    Pattern,
}

/// One garment's draw.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GarmentParams {
    pub kind: Kind,
    /// Eq. 1 per shaped part: sleeves/torso/legs/skirt.
    pub shaping: Vec<(CutPart, Shaping)>,
    /// Cut lengths, m along each part's axis.
    pub cuts: Vec<(CutPart, f32)>,
    pub fabric: String,
    /// Elastic at the sleeve ends (upper) or leg ends (trousers).
    pub elastic_ends: bool,
    pub texture: Texture,
    /// Upper garments: the neckline's shape and depth (m; see `NECK_DEPTH`).
    #[serde(default)]
    pub neckline: Neckline,
    #[serde(default)]
    pub neck_depth: f32,
    /// Upper garments of two-piece outfits: an open front (open shirt).
    #[serde(default)]
    pub open_front: bool,
}

/// A whole outfit's draw.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OutfitParams {
    pub seed: u64,
    /// The upper then the lower garment (a full-body one is both, sewn).
    pub garments: Vec<GarmentParams>,
    /// Set for a jumpsuit or a dress: the two garments are sewn at the waist.
    pub whole: Option<Whole>,
    /// Elastic at the waist (full-body garments only).
    pub elastic_waist: bool,
    /// γ: offsets on β1 and β2 (see `garment_betas`).
    pub tightness: [f32; 2],
}

fn uniform(rng: &mut StdRng, (lo, hi): (f32, f32)) -> f32 {
    rng.random_range(lo..=hi)
}

fn garment(rng: &mut StdRng, kind: Kind, upper_fabric: bool, may_open: bool) -> GarmentParams {
    let narrow = |rng: &mut StdRng, length: f32| Shaping {
        alpha1: uniform(rng, ALPHA1_NARROW),
        alpha2: uniform(rng, ALPHA2_FLARE),
        x_offset: uniform(rng, (0.0, length)),
    };
    // Axis lengths on the templates (m): sleeve 0.55, torso 0.45 from the
    // shoulders, legs 0.85, skirt 0.85.
    let (shaping, cuts) = match kind {
        Kind::Tshirt => (
            vec![(CutPart::Sleeves, narrow(rng, 0.55)), (CutPart::Torso, narrow(rng, 0.45))],
            vec![(CutPart::Sleeves, uniform(rng, (0.12, 0.55))), (CutPart::Torso, uniform(rng, (0.3, 0.45)))],
        ),
        Kind::Top => (vec![(CutPart::Torso, narrow(rng, 0.45))], vec![(CutPart::Torso, uniform(rng, (0.3, 0.45)))]),
        Kind::Trousers => (vec![(CutPart::Legs, narrow(rng, 0.85))], vec![(CutPart::Legs, uniform(rng, (0.25, 0.85)))]),
        Kind::Skirt => (
            vec![(CutPart::Skirt, Shaping { alpha1: uniform(rng, ALPHA1_SKIRT), alpha2: 0.0, x_offset: 0.0 })],
            vec![(CutPart::Skirt, uniform(rng, (0.25, 0.85)))],
        ),
    };
    let fabrics: &[&str] = if upper_fabric { &UPPER_FABRICS } else { &OTHER_FABRICS };
    let fabric = fabrics[rng.random_range(0..fabrics.len())].to_string();
    let texture = if rng.random_bool(0.5) {
        Texture::Color([rng.random(), rng.random(), rng.random()])
    } else {
        Texture::Pattern
    };
    let elastic_ends = rng.random_bool(0.5);
    let (mut neckline, mut neck_depth, mut open_front) = (Neckline::Crew, 0.0, false);
    if matches!(kind, Kind::Tshirt | Kind::Top) {
        let (shape, range) = NECK_DEPTH[rng.random_range(0..NECK_DEPTH.len())];
        // Open fronts on t-shirts only: a sleeveless top opened at the
        // front has only its straps to hang on, and slides off.
        open_front = may_open && kind == Kind::Tshirt && rng.random_bool(OPEN_FRONT);
        // An open shirt keeps its crew neck: opened, a wide neck leaves
        // nothing on the shoulders and the shirt slides off.
        if !open_front {
            neckline = shape;
            neck_depth = uniform(rng, range);
        }
    }
    GarmentParams { kind, shaping, cuts, fabric, elastic_ends, texture, neckline, neck_depth, open_front }
}

/// Draws an outfit for `seed`; `male` excludes skirts and dresses;
/// `tightness` fixes γ instead of drawing it.
pub fn sample(seed: u64, male: bool, tightness: Option<[f32; 2]>) -> OutfitParams {
    let mut rng = StdRng::seed_from_u64(seed);
    let whole_outfit = rng.random_bool(1.0 / 3.0);
    let upper = if rng.random_bool(0.5) { Kind::Tshirt } else { Kind::Top };
    let lower = if male || rng.random_bool(0.5) { Kind::Trousers } else { Kind::Skirt };
    let whole = whole_outfit.then(|| if lower == Kind::Skirt { Whole::Dress } else { Whole::Jumpsuit });
    // A full-body garment is one piece of cloth: the lower half takes the
    // upper half's fabric, which must then suit both (cotton or silk).
    let mut garments =
        vec![garment(&mut rng, upper, true, whole.is_none()), garment(&mut rng, lower, whole.is_some(), false)];
    if whole.is_some() {
        let (f, t) = (garments[0].fabric.clone(), garments[0].texture.clone());
        garments[1].fabric = f;
        garments[1].texture = t;
    }
    let elastic_waist = whole.is_some() && rng.random_bool(0.5);
    let drawn = [uniform(&mut rng, TIGHTNESS), uniform(&mut rng, TIGHTNESS)];
    OutfitParams { seed, garments, whole, elastic_waist, tightness: tightness.unwrap_or(drawn) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampling_is_deterministic_and_obeys_the_rules() {
        let (mut whole, mut open, mut necklines) = (0, 0, [0; 4]);
        for seed in 0..1000u64 {
            for male in [false, true] {
                let a = sample(seed, male, None);
                assert_eq!(a, sample(seed, male, None), "seed {seed}");
                let upper = &a.garments[0];
                assert!(matches!(upper.kind, Kind::Tshirt | Kind::Top));
                assert!(UPPER_FABRICS.contains(&upper.fabric.as_str()), "upper in {}", upper.fabric);
                assert!(OTHER_FABRICS.contains(&a.garments[1].fabric.as_str()));
                if male {
                    assert_eq!(a.garments[1].kind, Kind::Trousers, "no skirts for male bodies");
                    assert_ne!(a.whole, Some(Whole::Dress));
                }
                assert!(!a.elastic_waist || a.whole.is_some(), "waist elastics only on full-body garments");
                assert!(a.tightness.iter().all(|g| (TIGHTNESS.0..=TIGHTNESS.1).contains(g)));
                for g in &a.garments {
                    for (part, s) in &g.shaping {
                        if *part == CutPart::Skirt {
                            assert!(s.alpha1 > s.alpha2 && s.alpha2 == 0.0);
                        } else {
                            assert!(s.alpha1 < 0.0 && s.alpha2 > 0.0);
                        }
                    }
                    if let Texture::Color(c) = g.texture {
                        assert!(c.iter().all(|v| (0.0..=1.0).contains(v)));
                    }
                }
                assert!(!upper.open_front || a.whole.is_none(), "a full-body garment's front stays closed");
                assert!(!upper.open_front || upper.neckline == Neckline::Crew, "open shirts keep a crew neck");
                assert!(!upper.open_front || upper.kind == Kind::Tshirt, "only t-shirts open");
                let (_, (lo, hi)) = NECK_DEPTH.iter().find(|n| n.0 == upper.neckline).unwrap();
                assert!((*lo..=*hi).contains(&upper.neck_depth), "{:?} at {}", upper.neckline, upper.neck_depth);
                open += usize::from(upper.open_front);
                necklines[upper.neckline as usize] += 1;
                whole += usize::from(a.whole.is_some());
            }
        }
        assert!(necklines.iter().skip(1).all(|&n| n > 350), "necklines drawn {necklines:?} in 2000");
        // A quarter of the two-piece outfits' t-shirts, give or take.
        assert!((110..230).contains(&open), "{open} open fronts in 2000");
        // A third of 2000 draws, give or take.
        assert!((580..750).contains(&whole), "{whole} full-body outfits in 2000");
    }
}
