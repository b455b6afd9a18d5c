//! `c3d render`: a sample folder rendered from its camLoc. RGB and
//! segmentation become `<sample>.mkv` and `<sample>_segm.mkv` (or PNG
//! sequences with `video: false`); depth, normals and velocity are PNG
//! sequences, numbered from 0001 as the kit's frame extractor numbers
//! video frames. Every output appears whole or not at all: videos are
//! encoded into a temporary file and folders filled in a temporary folder,
//! each renamed into place once complete.

use std::io::Write;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use c3d_core::body::BodyModel;
use c3d_core::camera::{HEIGHT, WIDTH};
use c3d_core::glam::{Mat3, Vec3};
use c3d_core::motion::FPS;
use c3d_io::mat::MatValue;
use c3d_io::preview::Pixels;
use c3d_sim::Gpu;

use super::{depth_mm, depth_view, velocity_rgba16, Frame, Light, Look, Mode, RenderError, Renderer, Surface};
use crate::dataset::DatasetError;
use crate::export::{body_frames, garment_frames, read_info, texture_colour};

/// The body's colour in the RGB pass.
pub const SKIN: [f32; 3] = [0.80, 0.64, 0.54];

/// What to render.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    pub modes: Vec<Mode>,
    /// Frames to render (all when `None`); frame a is written as 0001.
    pub frames: Option<Range<usize>>,
    /// Encode RGB and segmentation as videos with `ffmpeg`; PNG sequences otherwise.
    pub video: bool,
    /// The sample's name for `<sample>.mkv` (default: its folder's name).
    pub name: Option<String>,
}

/// What [`render_sample`] wrote.
#[derive(Clone, Debug, serde::Serialize)]
pub struct RenderSummary {
    pub frames: usize,
    pub files: Vec<PathBuf>,
    /// Label per surface: 0 background, 1 body, then the garments.
    pub labels: Vec<(String, u8)>,
    /// Seconds spent rendering and reading back, all modes.
    pub render_seconds: f64,
}

fn bad(path: &Path, what: String) -> DatasetError {
    DatasetError::File(c3d_io::Error::new(path, c3d_io::ErrorKind::Format(what)))
}

fn render_err(path: &Path) -> impl Fn(RenderError) -> DatasetError + '_ {
    move |e| bad(path, e.to_string())
}

/// info.mat's light as [`Light`]: a sun's direction from its Euler angles
/// (Blender's XYZ order; a sun shines along its local −Z), or a point
/// light's direction from the body's first root; a sun from above when
/// the sample has none.
pub fn light_of(lights: Option<&MatValue>, root: Vec3) -> Light {
    let num = |v: Option<&MatValue>| v.and_then(MatValue::numbers).map(|(_, d)| d);
    let data = lights.and_then(|l| l.field("data"));
    let power = num(data.and_then(|d| d.field("pwr"))).and_then(|p| p.first().copied()).unwrap_or(3.0) as f32;
    let kind = match lights.and_then(|l| l.field("type")) {
        Some(MatValue::Char(t)) => t.clone(),
        _ => String::new(),
    };
    let toward = match (kind.as_str(), num(data.and_then(|d| d.field("rot"))), num(data.and_then(|d| d.field("loc")))) {
        ("sun", Some(r), _) if r.len() == 3 => {
            let [x, y, z] = [r[0], r[1], r[2]].map(|a| a as f32);
            Mat3::from_rotation_z(z) * Mat3::from_rotation_y(y) * Mat3::from_rotation_x(x) * Vec3::Z
        }
        ("point", _, Some(l)) if l.len() == 3 => Vec3::new(l[0] as f32, l[1] as f32, l[2] as f32) - root,
        _ => Vec3::Z,
    };
    Light { toward: toward.normalize_or(Vec3::Z), power }
}

/// Per-vertex velocity at frame `f`, m/s, from the neighbouring frames
/// (central differences; one-sided at the ends; 0 for a single frame).
pub fn velocity(frames: &[Vec<Vec3>], f: usize) -> Vec<Vec3> {
    let last = frames.len().saturating_sub(1);
    let (a, b) = (f.saturating_sub(1), (f + 1).min(last));
    if a == b {
        return vec![Vec3::ZERO; frames[f].len()];
    }
    let scale = FPS / (b - a) as f32;
    frames[a].iter().zip(&frames[b]).map(|(p, q)| (*q - *p) * scale).collect()
}

/// Where one mode's frames go.
enum Sink {
    Video { child: Child, temp: tempfile::NamedTempFile, dest: PathBuf },
    Pngs { dir: tempfile::TempDir, dest: PathBuf },
}

fn ffmpeg_missing(e: std::io::Error) -> String {
    if e.kind() == std::io::ErrorKind::NotFound {
        "ffmpeg was not found on PATH: install it (apt-get install ffmpeg) or render PNG sequences with --no-video"
            .into()
    } else {
        format!("could not start ffmpeg: {e}")
    }
}

impl Sink {
    fn video(dest: PathBuf, mode: Mode) -> Result<Sink, DatasetError> {
        let temp = c3d_io::atomic::temp_beside(&dest)?;
        // RGB as H.264 (what CLOTH3D's videos are); labels losslessly as
        // FFV1 grey, so every label survives the extractor's PNGs.
        // Fixed thread counts: x264's output depends on its threads, so
        // the same sample gives the same bytes on any machine.
        let (pix, codec): (&str, &[&str]) = match mode {
            Mode::Rgb => (
                "rgb24",
                &["-c:v", "libx264", "-preset", "medium", "-crf", "17", "-pix_fmt", "yuv420p", "-threads", "2"],
            ),
            _ => ("gray", &["-c:v", "ffv1", "-pix_fmt", "gray", "-threads", "1"]),
        };
        let size = format!("{WIDTH}x{HEIGHT}");
        let fps = FPS.to_string();
        let child = Command::new("ffmpeg")
            .args(["-hide_banner", "-loglevel", "error", "-nostdin", "-y", "-f", "rawvideo", "-pix_fmt", pix])
            .args(["-s", &size, "-r", &fps, "-i", "-"])
            .args(codec)
            // Bit-exact muxing: no random segment UID or date in the file.
            .args(["-fflags", "+bitexact", "-flags:v", "+bitexact", "-f", "matroska"])
            .arg(temp.path())
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| bad(&dest, ffmpeg_missing(e)))?;
        Ok(Sink::Video { child, temp, dest })
    }

    fn pngs(out: &Path, dest: PathBuf) -> Result<Sink, DatasetError> {
        let dir = tempfile::Builder::new()
            .prefix(".tmp-")
            .tempdir_in(out)
            .map_err(|e| DatasetError::File(c3d_io::Error::new(out, e)))?;
        Ok(Sink::Pngs { dir, dest })
    }

    fn push(&mut self, k: usize, name: &str, pixels: Pixels) -> Result<(), DatasetError> {
        match self {
            Sink::Video { child, dest, .. } => {
                let bytes: &[u8] = match pixels {
                    Pixels::Gray8(b) | Pixels::Rgb8(b) => b,
                    _ => return Err(bad(dest, "only 8-bit frames are encoded as video".into())),
                };
                let stdin = child.stdin.as_mut().ok_or_else(|| bad(dest, "ffmpeg's input closed".into()))?;
                stdin.write_all(bytes).map_err(|e| bad(dest, format!("ffmpeg stopped reading frames: {e}")))
            }
            Sink::Pngs { dir, .. } => {
                let sub = dir.path().join(name);
                if k == 0 {
                    std::fs::create_dir_all(&sub).map_err(|e| DatasetError::File(c3d_io::Error::new(&sub, e)))?;
                }
                c3d_io::preview::write_png_pixels(sub.join(format!("{:04}.png", k + 1)), WIDTH, HEIGHT, pixels)?;
                Ok(())
            }
        }
    }

    /// Finishes the output and moves it into place; returns what it wrote.
    fn finish(self) -> Result<Vec<PathBuf>, DatasetError> {
        match self {
            Sink::Video { mut child, temp, dest } => {
                drop(child.stdin.take());
                let out = child.wait_with_output().map_err(|e| bad(&dest, format!("ffmpeg: {e}")))?;
                if !out.status.success() {
                    let why = String::from_utf8_lossy(&out.stderr);
                    let line = why.lines().last().unwrap_or("no message");
                    return Err(bad(&dest, format!("ffmpeg failed ({}): {line}", out.status)));
                }
                c3d_io::atomic::persist(temp, &dest)?;
                Ok(vec![dest])
            }
            Sink::Pngs { dir, dest } => {
                let io = |e: std::io::Error| DatasetError::File(c3d_io::Error::new(&dest, e));
                let mut written = Vec::new();
                for entry in std::fs::read_dir(dir.path()).map_err(io)? {
                    let entry = entry.map_err(io)?;
                    let target = dest.join(entry.file_name());
                    if target.exists() {
                        std::fs::remove_dir_all(&target).map_err(io)?;
                    }
                    std::fs::create_dir_all(&dest).map_err(io)?;
                    std::fs::rename(entry.path(), &target).map_err(io)?;
                    written.push(target);
                }
                written.sort();
                Ok(written)
            }
        }
    }
}

/// Renders the sample folder `sample` into `out` (often the sample folder
/// itself, where CLOTH3D's kit looks for the videos). `model` is the body
/// model the sample was made with (default: c3d's open body of its gender).
pub fn render_sample(
    gpu: &Gpu,
    sample: &Path,
    out: &Path,
    opts: &RenderOptions,
    model: Option<&BodyModel>,
) -> Result<RenderSummary, DatasetError> {
    let info = read_info(sample)?;
    let cam = info.cam_loc.ok_or_else(|| bad(&info.path, "no camLoc (3 finite values) to render from".into()))?;
    let model = model.unwrap_or_else(|| c3d_io::default_model(info.gender));
    let total = info.poses.len();
    let range = opts.frames.clone().unwrap_or(0..total);
    if range.start >= range.end || range.end > total {
        return Err(bad(&info.path, format!("frames {range:?} are not within the sample's 0..{total}")));
    }
    let body = body_frames(&info, model)?;
    let garments = garment_frames(sample, &info)?;
    let root = Mat3::from_rotation_z(info.zrot) * info.trans[0];
    let light = light_of(info.lights.as_ref(), root);
    let mut surfaces = vec![Surface {
        faces: model.faces.clone(),
        uvs: Vec::new(),
        uv_faces: Vec::new(),
        label: 1,
        look: Look::Colour(SKIN),
    }];
    let mut labels = vec![("Body".to_string(), 1u8)];
    for (k, g) in garments.iter().enumerate() {
        let label = u8::try_from(k + 2).map_err(|_| bad(&info.path, "more than 253 garments".into()))?;
        let pattern =
            matches!(g.info.field("texture").and_then(|t| t.field("type")), Some(MatValue::Char(t)) if t == "pattern");
        let look = if pattern {
            let image = c3d_io::preview::read_png(sample.join(format!("{}.png", g.name)))?;
            Look::Pattern { width: image.width, height: image.height, rgb: image.rgb }
        } else {
            Look::Colour(texture_colour(&g.info).unwrap_or(crate::outfit::PALETTE[k % crate::outfit::PALETTE.len()]))
        };
        let (uvs, uv_faces) = if g.mesh.uv_faces.len() == g.mesh.faces.len() {
            (g.mesh.uvs.clone(), g.mesh.uv_faces.clone())
        } else {
            (Vec::new(), Vec::new())
        };
        surfaces.push(Surface { faces: g.mesh.faces.clone(), uvs, uv_faces, label, look });
        labels.push((g.name.clone(), label));
    }
    let renderer = Renderer::new(gpu, surfaces, cam, light).map_err(render_err(&info.path))?;
    std::fs::create_dir_all(out).map_err(|e| DatasetError::File(c3d_io::Error::new(out, e)))?;
    let name = opts.name.clone().unwrap_or_else(|| {
        sample.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "sample".into())
    });
    let mut sinks: Vec<(Mode, Sink)> = Vec::new();
    let mut pngs: Option<Sink> = None;
    for &mode in &opts.modes {
        if opts.video && mode == Mode::Rgb {
            sinks.push((mode, Sink::video(out.join(format!("{name}.mkv")), mode)?));
        } else if opts.video && mode == Mode::Segm {
            sinks.push((mode, Sink::video(out.join(format!("{name}_segm.mkv")), mode)?));
        } else if pngs.is_none() {
            pngs = Some(Sink::pngs(out, out.to_path_buf())?);
        }
    }
    let mut render_seconds = 0.0;
    let animated: Vec<&Vec<Vec<Vec3>>> = std::iter::once(&body).chain(garments.iter().map(|g| &g.world)).collect();
    for (k, f) in range.clone().enumerate() {
        let positions: Vec<&[Vec3]> = animated.iter().map(|a| a[f].as_slice()).collect();
        let speeds: Vec<Vec<Vec3>> = animated.iter().map(|a| velocity(a, f)).collect();
        let speeds: Vec<&[Vec3]> = speeds.iter().map(Vec::as_slice).collect();
        let t = std::time::Instant::now();
        renderer.upload(&positions, &speeds).map_err(render_err(&info.path))?;
        render_seconds += t.elapsed().as_secs_f64();
        for &mode in &opts.modes {
            let t = std::time::Instant::now();
            let frame = renderer.render(mode).map_err(render_err(&info.path))?;
            render_seconds += t.elapsed().as_secs_f64();
            let video = sinks.iter_mut().find(|(m, _)| *m == mode).map(|(_, s)| s);
            let sink = match video {
                Some(s) => s,
                None => pngs.as_mut().expect("a PNG sink exists for every mode without a video"),
            };
            match frame {
                Frame::Rgb(rgb) => sink.push(k, "rgb", Pixels::Rgb8(&rgb))?,
                Frame::Segm(l) => sink.push(k, "segm", Pixels::Gray8(&l))?,
                Frame::Normals(n) => sink.push(k, "normals", Pixels::Rgb8(&n))?,
                Frame::Depth(d) => {
                    sink.push(k, "depth", Pixels::Gray16(&depth_mm(&d)))?;
                    sink.push(k, "depth_view", Pixels::Gray8(&depth_view(&d)))?;
                }
                Frame::Velocity(v) => sink.push(k, "velocity", Pixels::Rgba16(&velocity_rgba16(&v)))?,
            }
        }
    }
    let mut files = Vec::new();
    for (_, sink) in sinks.into_iter().chain(pngs.map(|p| (Mode::Depth, p))) {
        files.extend(sink.finish()?);
    }
    let summary = RenderSummary { frames: range.len(), files, labels, render_seconds };
    let json = serde_json::json!({
        "sample": name,
        "frames": [range.start, range.end],
        "modes": opts.modes,
        "camLoc": cam.to_array(),
        "size": [WIDTH, HEIGHT],
        "labels": summary.labels,
        "files": summary.files.iter().map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned())).collect::<Vec<_>>(),
        "conventions": CONVENTIONS,
    });
    let path = out.join("render.json");
    c3d_io::atomic::write(&path, |w| {
        serde_json::to_writer_pretty(&mut *w, &json).map_err(|e| c3d_io::ErrorKind::Format(e.to_string()))?;
        w.write_all(b"\n").map_err(c3d_io::ErrorKind::from)
    })?;
    Ok(summary)
}

pub const CONVENTIONS: &str = "640 x 480 from camLoc looking along -X, Z up (the kit's camera). Frames are \
numbered from 0001 (the first rendered frame). segm: one label per pixel (0 background, 1 body, then the garments \
as in labels). depth: 16-bit PNG, millimetres along the view axis, 0 where nothing is hit; depth_view: the same \
normalised per frame (nearest 255, farthest 1). normals: the camera-facing unit normal in the view frame (x right, \
y up, z toward the camera) mapped from [-1, 1] to 0..255. velocity: 16-bit RGBA PNG, the 3D velocity in the same \
view frame, each component mapped from [-8, 8] m/s to 0..65535 (32768 is still), alpha 65535 where a surface is hit; \
per vertex from the neighbouring frames, interpolated over each triangle. The 16-bit PNGs read with \
cv2.imread(path, cv2.IMREAD_UNCHANGED) (channels as BGRA) or imageio; PIL narrows them to 8 bits.";
