//! Small PNG previews of meshes: an orthographic, flat-shaded software
//! rasteriser with a depth buffer. Written here rather than pulled in
//! because a preview needs a few dozen lines, and the renderers on
//! crates.io bring a GPU or a windowing stack with them; PNG encoding is
//! the `png` crate's.

use std::path::Path;

use c3d_core::glam::{Vec2, Vec3};

use crate::atomic;
use crate::error::{ErrorKind, Result};

/// One mesh to draw, in one colour (linear RGB in 0..1).
pub struct Layer<'a> {
    pub positions: &'a [Vec3],
    pub faces: &'a [[u32; 3]],
    pub colour: [f32; 3],
}

/// Where the camera looks from, in the Z-up world (bodies face −Y).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    Front,
    Side,
    Back,
}

impl View {
    /// Screen right, screen up and toward the camera.
    fn basis(self) -> (Vec3, Vec3, Vec3) {
        match self {
            View::Front => (Vec3::X, Vec3::Z, Vec3::NEG_Y),
            View::Back => (Vec3::NEG_X, Vec3::Z, Vec3::Y),
            View::Side => (Vec3::NEG_Y, Vec3::Z, Vec3::NEG_X),
        }
    }
}

/// An RGB8 image.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

/// Renders `layers` from each of `views`, side by side, each view `size`
/// pixels square, all at one scale fitted to the layers' bounds.
pub fn render(layers: &[Layer], views: &[View], size: u32) -> Image {
    let (width, height) = (size * views.len().max(1) as u32, size);
    let mut rgb = vec![255u8; (width * height * 3) as usize];
    let points = || layers.iter().flat_map(|l| l.positions.iter()).filter(|p| p.is_finite());
    let lo = points().fold(Vec3::splat(f32::INFINITY), |a, p| a.min(*p));
    let hi = points().fold(Vec3::splat(f32::NEG_INFINITY), |a, p| a.max(*p));
    if !(lo.is_finite() && hi.is_finite()) {
        return Image { width, height, rgb };
    }
    let centre = 0.5 * (lo + hi);
    let scale = 0.9 * size as f32 / (hi - lo).max_element().max(1e-6);
    let mut depth = vec![f32::NEG_INFINITY; (width * height) as usize];
    for (k, view) in views.iter().enumerate() {
        let (right, up, toward) = view.basis();
        let x0 = (k as u32 * size) as f32 + 0.5 * size as f32;
        let y0 = 0.5 * size as f32;
        let project = |p: Vec3| {
            let d = p - centre;
            (Vec2::new(x0 + d.dot(right) * scale, y0 - d.dot(up) * scale), d.dot(toward))
        };
        for layer in layers {
            for f in layer.faces {
                let Some(q) = f.iter().map(|&v| layer.positions.get(v as usize).copied()).collect::<Option<Vec<_>>>()
                else {
                    continue;
                };
                let n = (q[1] - q[0]).cross(q[2] - q[0]).normalize_or_zero();
                // Two-sided: light from the camera, plus ambient.
                let shade = 0.35 + 0.65 * n.dot(toward).abs();
                let colour = layer.colour.map(|c| (255.0 * (c.clamp(0.0, 1.0) * shade).powf(1.0 / 2.2)) as u8);
                let [(a, za), (b, zb), (c, zc)] = [project(q[0]), project(q[1]), project(q[2])];
                let area = (b - a).perp_dot(c - a);
                if area.abs() < 1e-9 {
                    continue;
                }
                let xmin = a.x.min(b.x).min(c.x).floor().max(k as f32 * size as f32) as i64;
                let xmax = a.x.max(b.x).max(c.x).ceil().min(((k as u32 + 1) * size) as f32 - 1.0) as i64;
                let ymin = a.y.min(b.y).min(c.y).floor().max(0.0) as i64;
                let ymax = a.y.max(b.y).max(c.y).ceil().min(height as f32 - 1.0) as i64;
                for y in ymin..=ymax {
                    for x in xmin..=xmax {
                        let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                        let (w0, w1) = ((c - b).perp_dot(p - b) / area, (a - c).perp_dot(p - c) / area);
                        let w2 = 1.0 - w0 - w1;
                        if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                            continue;
                        }
                        let z = w0 * za + w1 * zb + w2 * zc;
                        let i = (y as u32 * width + x as u32) as usize;
                        if z > depth[i] {
                            depth[i] = z;
                            rgb[3 * i..3 * i + 3].copy_from_slice(&colour);
                        }
                    }
                }
            }
        }
    }
    Image { width, height, rgb }
}

/// Writes `image` as a PNG, atomically.
pub fn write_png(path: impl AsRef<Path>, image: &Image) -> Result<()> {
    write_png_pixels(path, image.width, image.height, Pixels::Rgb8(&image.rgb))
}

/// Pixel layouts [`write_png_pixels`] writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pixels<'a> {
    Gray8(&'a [u8]),
    Rgb8(&'a [u8]),
    Gray16(&'a [u16]),
    Rgba16(&'a [u16]),
}

/// Writes a `width` × `height` PNG of `pixels` (row by row from the top),
/// atomically; 16-bit samples are stored big-endian, as PNG says.
pub fn write_png_pixels(path: impl AsRef<Path>, width: u32, height: u32, pixels: Pixels) -> Result<()> {
    let path = path.as_ref();
    let (colour, depth, channels, data): (_, _, usize, std::borrow::Cow<[u8]>) = match pixels {
        Pixels::Gray8(d) => (png::ColorType::Grayscale, png::BitDepth::Eight, 1, d.into()),
        Pixels::Rgb8(d) => (png::ColorType::Rgb, png::BitDepth::Eight, 3, d.into()),
        Pixels::Gray16(d) => (png::ColorType::Grayscale, png::BitDepth::Sixteen, 1, be(d).into()),
        Pixels::Rgba16(d) => (png::ColorType::Rgba, png::BitDepth::Sixteen, 4, be(d).into()),
    };
    let bytes = if depth == png::BitDepth::Sixteen { 2 } else { 1 };
    if data.len() != width as usize * height as usize * channels * bytes {
        let what = format!("{} bytes for a {width} × {height} image of {channels} channels", data.len());
        return Err(crate::Error::new(path, ErrorKind::Format(what)));
    }
    atomic::write(path, |w| {
        let mut enc = png::Encoder::new(w, width, height);
        enc.set_color(colour);
        enc.set_depth(depth);
        enc.set_compression(png::Compression::Fast);
        let mut out = enc.write_header().map_err(|e| ErrorKind::Format(format!("PNG: {e}")))?;
        out.write_image_data(&data).map_err(|e| ErrorKind::Format(format!("PNG: {e}")))?;
        out.finish().map_err(|e| ErrorKind::Format(format!("PNG: {e}")))
    })
}

fn be(d: &[u16]) -> Vec<u8> {
    d.iter().flat_map(|v| v.to_be_bytes()).collect()
}

/// A PNG's size, channels, bit depth and samples (16-bit ones widened from
/// big-endian; 8-bit ones as they are), for reading back what
/// [`write_png_pixels`] wrote.
pub fn read_png_pixels(path: impl AsRef<Path>) -> Result<(u32, u32, usize, Vec<u16>)> {
    let path = path.as_ref();
    let (info, buf) = decode(path)?;
    let channels = info.color_type.samples();
    let samples = match info.bit_depth {
        png::BitDepth::Eight => buf.iter().map(|&b| u16::from(b)).collect(),
        png::BitDepth::Sixteen => buf.chunks_exact(2).map(|c| u16::from_be_bytes([c[0], c[1]])).collect(),
        other => return Err(png_error(path, format!("bit depth {other:?}"))),
    };
    Ok((info.width, info.height, channels, samples))
}

fn png_error(path: &Path, e: String) -> crate::Error {
    crate::Error::new(path, ErrorKind::Format(format!("PNG: {e}")))
}

/// The first frame of the PNG at `path`, as its decoder gives it.
fn decode(path: &Path) -> Result<(png::OutputInfo, Vec<u8>)> {
    let file = std::fs::File::open(path).map_err(|e| crate::Error::new(path, e))?;
    let mut reader =
        png::Decoder::new(std::io::BufReader::new(file)).read_info().map_err(|e| png_error(path, e.to_string()))?;
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).map_err(|e| png_error(path, e.to_string()))?;
    buf.truncate(info.buffer_size());
    Ok((info, buf))
}

/// Reads an 8-bit RGB or RGBA PNG (as `write_png` and pattern images are).
pub fn read_png(path: impl AsRef<Path>) -> Result<Image> {
    let path = path.as_ref();
    let (info, buf) = decode(path)?;
    let bad = |e: String| png_error(path, e);
    let channels = match (info.color_type, info.bit_depth) {
        (png::ColorType::Rgb, png::BitDepth::Eight) => 3,
        (png::ColorType::Rgba, png::BitDepth::Eight) => 4,
        other => return Err(bad(format!("{other:?}, not 8-bit RGB or RGBA"))),
    };
    let rgb = buf.chunks_exact(channels).flat_map(|c| [c[0], c[1], c[2]]).collect();
    Ok(Image { width: info.width, height: info.height, rgb })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square in front of a larger one: the front view shows the near
    /// square's colour at the centre and the far one's beyond it.
    #[test]
    fn the_nearer_surface_wins() {
        let quad = |half: f32, y: f32| {
            vec![
                Vec3::new(-half, y, -half),
                Vec3::new(half, y, -half),
                Vec3::new(half, y, half),
                Vec3::new(-half, y, half),
            ]
        };
        let faces = [[0, 1, 2], [0, 2, 3]];
        let (near, far) = (quad(0.2, -0.1), quad(1.0, 0.1));
        let img = render(
            &[
                Layer { positions: &far, faces: &faces, colour: [0.0, 0.0, 1.0] },
                Layer { positions: &near, faces: &faces, colour: [1.0, 0.0, 0.0] },
            ],
            &[View::Front],
            100,
        );
        let px = |x: u32, y: u32| {
            let i = 3 * (y * img.width + x) as usize;
            [img.rgb[i], img.rgb[i + 1], img.rgb[i + 2]]
        };
        assert_eq!(px(50, 50), [255, 0, 0]);
        assert_eq!(px(20, 50), [0, 0, 255]);
        assert_eq!(px(1, 1), [255, 255, 255], "outside the fitted bounds");
    }

    #[test]
    fn a_written_png_reads_back_and_a_cut_one_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.png");
        let img = Image { width: 3, height: 2, rgb: (0..18).map(|k| k * 10).collect() };
        write_png(&path, &img).unwrap();
        assert_eq!(read_png(&path).unwrap(), img);
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
        let e = read_png(&path).unwrap_err();
        assert!(e.to_string().contains("p.png") && e.to_string().contains("PNG"), "{e}");
    }
}
