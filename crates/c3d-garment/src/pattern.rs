//! A `pattern` texture's image, `<Garment>.png` beside the OBJ, mapped by
//! its UVs (see [`crate::uv`]). CLOTH3D's readers open that image to colour
//! vertices; c3d draws one procedurally from the outfit's seed: stripes
//! (across or along the garment), checks or dots, in two colours. It
//! repeats a whole number of times around u, so the print meets itself at
//! the back seam.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// The image's side in pixels.
pub const SIZE: u32 = 256;

/// An RGB image, row-major from the top row (image v = 1 − UV v).
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

fn colour(rng: &mut StdRng) -> [u8; 3] {
    [0; 3].map(|_| rng.random_range(20..=235u8))
}

/// The pattern of the garment named `garment` in the outfit of `seed`.
pub fn image(seed: u64, garment: &str) -> Image {
    // The seed and the name, not the outfit's draw order: patterns do not
    // move the outfit's other draws.
    let name = garment.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3));
    let mut rng = StdRng::seed_from_u64(seed ^ name);
    let (a, b) = (colour(&mut rng), colour(&mut rng));
    let style = rng.random_range(0..4u32);
    let repeats = rng.random_range(6..=16u32) as f32;
    let n = SIZE as usize;
    let mut rgb = Vec::with_capacity(3 * n * n);
    for row in 0..n {
        for col in 0..n {
            // Cell coordinates: `repeats` cells around u, square-ish in v.
            let (x, y) = (col as f32 / n as f32 * repeats, row as f32 / n as f32 * repeats);
            let (fx, fy) = (x.fract(), y.fract());
            let on = match style {
                0 => fy < 0.5,
                1 => fx < 0.5,
                2 => (fx < 0.5) != (fy < 0.5),
                _ => (fx - 0.5).powi(2) + (fy - 0.5).powi(2) < 0.09,
            };
            rgb.extend_from_slice(if on { &a } else { &b });
        }
    }
    Image { width: SIZE, height: SIZE, rgb }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pattern_is_seeded_and_two_coloured() {
        let p = image(7, "Tshirt");
        assert_eq!(p, image(7, "Tshirt"));
        assert_ne!(p, image(7, "Trousers"));
        assert_eq!(p.rgb.len(), 3 * (SIZE * SIZE) as usize);
        let colours: std::collections::BTreeSet<&[u8]> = p.rgb.chunks(3).collect();
        assert_eq!(colours.len(), 2);
    }
}
