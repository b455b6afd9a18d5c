//! `c3d dataset`: the paper's generation algorithm (supplementary §7.1,
//! HUMAN → OUTFIT → SIMULATION) over many sequences, written in CLOTH3D's
//! layout (`shared/reference/formats.md`).
//!
//! **Slots and attempts.** A dataset of N sequences has slots 0..N. Slot s,
//! attempt a draws everything from one seed, `mix(seed, s, a)`: gender
//! (female:male 2:1), β uniform in [−3, 3]¹⁰, zrot uniform in (−π, π], a
//! motion, an outfit. A rejected attempt is followed by attempt a + 1, so
//! N slots give N samples; the same seed gives the same samples, in any
//! order, on any number of machines (`--shard i/n` takes the slots with
//! s mod n = i).
//!
//! **Motions.** Without `--motions`, a built-in motion with random tempo,
//! amplitude and variation seed, `frames` long; its sequence is named
//! `<motion><slot>`. With `--motions DIR`, every `.npz` (AMASS) and `.bvh`
//! (CMU) file there, in name order, is resampled to 30 fps and split into
//! 300-frame chunks (`<file>_s<k>`); slot s takes chunk s mod (chunks), and
//! a repeat of a chunk gets `_v<r>`. A file that can't be read is skipped
//! and the manifest says why.
//!
//! **Splits.** 80/20 train/test by source sequence (a hash of its name), so
//! no sequence appears in both.
//!
//! **Rejection** (see [`Thresholds`]): an unsolvable body self-collision, an
//! unstable solver, or a quality report past the thresholds on any recorded
//! frame.
//!
//! **Crash safety.** Each sample is written to `<out>/.tmp-*` and renamed
//! into `<out>/<split>/<sample>`; then a line is appended to
//! `<out>/manifest.jsonl`. A killed run leaves only whole samples and
//! temporary folders, which `--resume` removes.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use c3d_core::body::{Gender, Theta};
use c3d_core::glam::{Mat3, Vec3};
use c3d_core::motion::{procedural, Motion, CHUNK_FRAMES, FPS};
use c3d_garment::outfit::{OutfitParams, Texture};
use c3d_io::mat::MatValue;
use c3d_sim::solver::Config;
use c3d_sim::{Fabric, Gpu};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use crate::human::MotionRequest;
use crate::simulate::{Request, SimulateError, Simulated};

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
    /// it lay over at rest, m: a garment sliding off the body (see `slid`).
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

/// Attempts per slot before it is given up.
pub const MAX_ATTEMPTS: u32 = 8;

/// What to generate.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct Plan {
    pub seed: u64,
    pub sequences: usize,
    /// Recorded frames per sample, at most.
    pub frames: usize,
    /// `--motions DIR`.
    pub motions: Option<PathBuf>,
    pub substeps: u32,
    /// The user's SMPL-layout models (default: c3d's open body).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body_models: Option<BodyModels>,
}

/// A pair of SMPL-layout body models, one per gender: the whole dataset
/// (shapes, poses, self-collision, garments) is made on them.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct BodyModels {
    pub female: PathBuf,
    pub male: PathBuf,
}

impl BodyModels {
    pub fn path(&self, g: Gender) -> &Path {
        if g == Gender::Male {
            &self.male
        } else {
            &self.female
        }
    }

    /// The two `.npz` files in `dir` whose names say female and male (as
    /// SMPL's `SMPL_FEMALE.npz` and `SMPL_MALE.npz` do), case aside.
    pub fn in_folder(dir: &Path) -> Result<BodyModels, DatasetError> {
        let mut female = Vec::new();
        let mut male = Vec::new();
        for e in std::fs::read_dir(dir).map_err(io_err(dir))?.flatten() {
            let name = e.file_name().to_string_lossy().to_lowercase();
            if !name.ends_with(".npz") {
                continue;
            }
            if name.contains("female") {
                female.push(e.path());
            } else if name.contains("male") {
                male.push(e.path());
            }
        }
        female.sort();
        male.sort();
        match (female.as_slice(), male.as_slice()) {
            ([f], [m]) => Ok(BodyModels { female: f.clone(), male: m.clone() }),
            (f, m) => Err(DatasetError::Input(format!(
                "{}: want one .npz named *female* and one named *male*, found {} and {}",
                dir.display(),
                f.len(),
                m.len()
            ))),
        }
    }

    /// The models' names for info.json: their file names.
    fn name(&self, g: Gender) -> String {
        self.path(g).file_name().map_or_else(|| self.path(g).display().to_string(), |n| n.to_string_lossy().into())
    }
}

/// How to run it.
pub struct Options<'a> {
    pub out: &'a Path,
    pub plan: Plan,
    /// `(i, n)`: this run makes the slots with s mod n = i.
    pub shard: (usize, usize),
    pub jobs: usize,
    pub resume: bool,
    pub thresholds: Thresholds,
}

/// Progress, for the CLI's bars.
pub enum Event<'a> {
    /// How many slots this run has to do, and how many are done already.
    Planned {
        todo: usize,
        done: usize,
    },
    Frame {
        slot: usize,
        done: usize,
        total: usize,
    },
    /// A sample written: its wall time, by stage, and the writing's.
    Done {
        slot: usize,
        sample: &'a str,
        seconds: f64,
        timings: crate::simulate::Timings,
        write: f64,
    },
    /// A draw rejected after `seconds` of work.
    Rejected {
        slot: usize,
        attempt: u32,
        reason: &'a str,
        seconds: f64,
    },
    Skipped {
        file: &'a Path,
        reason: &'a str,
    },
    /// What `--resume` found: slots done (or failed) and rejected draws in
    /// the manifest, temporary folders removed, and the bytes of a line cut
    /// by a kill that were dropped.
    Resumed {
        done: usize,
        rejected: usize,
        temporaries: usize,
        cut_bytes: u64,
    },
}

#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error(transparent)]
    File(#[from] c3d_io::Error),
    #[error("{0}")]
    Input(String),
    #[error(transparent)]
    Simulate(#[from] SimulateError),
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> DatasetError + '_ {
    move |e| DatasetError::File(c3d_io::Error::new(path, e))
}

/// One line of `manifest.jsonl`.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct Entry {
    pub slot: Option<usize>,
    pub attempt: Option<u32>,
    /// `done`, `rejected`, `failed` (every attempt rejected) or `skipped`
    /// (an unreadable motion file).
    pub status: String,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub sample: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub split: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub sequence: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub file: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub reason: Option<String>,
}

/// SplitMix64: a well-mixed 64-bit seed from (seed, slot, attempt).
/// (Written out: it is four lines, and the seeds must never change with a
/// dependency's version.)
pub fn mix(seed: u64, slot: usize, attempt: u32) -> u64 {
    let mut z = seed ^ (slot as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ ((attempt as u64) << 48);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// FNV-1a of a name: stable across platforms and Rust versions, unlike
/// std's hasher.
fn fnv1a(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

/// The split of a source sequence: one in five goes to test.
pub fn split_of(sequence: &str) -> &'static str {
    if fnv1a(sequence).is_multiple_of(5) {
        "test"
    } else {
        "train"
    }
}

/// A user motion chunk.
#[derive(Clone)]
struct Chunk {
    file: PathBuf,
    /// `<stem>`, the source sequence.
    sequence: String,
    index: usize,
    motion: Motion,
}

/// Reads `--motions DIR`: its chunks, and the files skipped with why.
/// Files that could not be read, and why.
type Skipped = Vec<(PathBuf, String)>;

fn read_motions(dir: &Path) -> Result<(Vec<Chunk>, Skipped), DatasetError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io_err(dir))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| e.eq_ignore_ascii_case("npz") || e.eq_ignore_ascii_case("bvh"))
        })
        .collect();
    files.sort();
    let (mut chunks, mut skipped) = (Vec::new(), Vec::new());
    for file in files {
        let source = file.to_string_lossy().into_owned();
        match crate::human::load_motion(&MotionRequest::new(&source)) {
            Ok(m) => {
                let sequence = file.file_stem().map_or("motion".into(), |s| sanitize(&s.to_string_lossy()));
                let m = Motion { name: sequence.clone(), ..m };
                for (index, motion) in m.chunks(CHUNK_FRAMES).into_iter().enumerate() {
                    chunks.push(Chunk { file: file.clone(), sequence: sequence.clone(), index, motion });
                }
            }
            Err(e) => skipped.push((file, e.to_string())),
        }
    }
    Ok((chunks, skipped))
}

/// A name safe as a folder and MAT text: ASCII letters, digits, `_`, `-`.
fn sanitize(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect()
}

/// Everything one attempt draws.
#[derive(Clone, Debug)]
pub struct Draw {
    pub slot: usize,
    pub attempt: u32,
    pub seed: u64,
    pub gender: Gender,
    pub shape: Vec<f32>,
    pub zrot: f32,
    /// Built-in: name and parameters; user: file and chunk.
    pub motion: MotionSource,
    pub outfit: OutfitParams,
    pub sequence: String,
    pub sample: String,
}

#[derive(Clone, Debug, serde::Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum MotionSource {
    Builtin { name: String, speed: f32, amplitude: f32, seed: u64, seconds: f32 },
    File { file: String, chunk: usize },
}

fn draw(plan: &Plan, chunks: &[Chunk], slot: usize, attempt: u32) -> (Draw, Option<Motion>) {
    let seed = mix(plan.seed, slot, attempt);
    let mut rng = StdRng::seed_from_u64(seed);
    let gender = if rng.random_bool(2.0 / 3.0) { Gender::Female } else { Gender::Male };
    let shape: Vec<f32> = (0..10).map(|_| rng.random_range(-3.0..=3.0)).collect();
    // Drawn in [0, 2π) and written in (−π, π], as real CLOTH3D samples are.
    let zrot = rng.random_range(0.0..std::f32::consts::TAU);
    let zrot = if zrot > std::f32::consts::PI { zrot - std::f32::consts::TAU } else { zrot };
    let (motion, loaded, sequence, sample) = if chunks.is_empty() {
        let names = procedural::names();
        let name = names[rng.random_range(0..names.len())].to_string();
        let (speed, amplitude) = (rng.random_range(0.8..=1.2), rng.random_range(0.8..=1.2));
        let mseed = rng.random::<u64>();
        let seconds = plan.frames as f32 / FPS + 0.1;
        let sequence = format!("{name}{slot:05}");
        let sample = format!("{sequence}_s0");
        (MotionSource::Builtin { name, speed, amplitude, seed: mseed, seconds }, None, sequence, sample)
    } else {
        let c = &chunks[slot % chunks.len()];
        let repeat = slot / chunks.len();
        let sample = if repeat == 0 {
            format!("{}_s{}", c.sequence, c.index)
        } else {
            format!("{}_s{}_v{repeat}", c.sequence, c.index)
        };
        let file = MotionSource::File { file: c.file.to_string_lossy().into_owned(), chunk: c.index };
        (file, Some(c.motion.clone()), c.sequence.clone(), sample)
    };
    let outfit = c3d_garment::outfit::sample(rng.random(), gender == Gender::Male, None);
    (Draw { slot, attempt, seed, gender, shape, zrot, motion, outfit, sequence, sample }, loaded)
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

/// Why a finished simulation fails the thresholds that need all frames:
/// a garment that slid down the body. Each of (up to) 500 garment vertices
/// is anchored to its nearest body vertex at rest; a frame's slide is the
/// mean fall of the vertices' heights relative to their anchors', which
/// the shape transition and the motion leave near zero.
pub fn slid(s: &Simulated, t: &Thresholds) -> Option<String> {
    for (g, cache) in s.garments.iter().zip(&s.caches) {
        let step = (g.mesh.positions.len() / 500).max(1);
        let anchors: Vec<(usize, usize, f32)> = g
            .mesh
            .positions
            .iter()
            .enumerate()
            .step_by(step)
            .map(|(v, p)| {
                let (b, q) = s
                    .body_rest
                    .iter()
                    .enumerate()
                    .min_by(|a, b| a.1.distance_squared(*p).total_cmp(&b.1.distance_squared(*p)))
                    .expect("a body");
                (v, b, p.z - q.z)
            })
            .collect();
        for (f, (frame, body)) in cache.frames().zip(s.body_cache.frames()).enumerate() {
            let fall = anchors.iter().map(|&(v, b, rest)| rest - (frame[v].z - body[b].z)).sum::<f32>()
                / anchors.len().max(1) as f32;
            if fall > t.slide {
                return Some(format!("frame {f}: the {} slid {:.0} cm down the body", g.name, fall * 100.0));
            }
        }
    }
    None
}

/// The sampled parameters of the garment named `name` (a jumpsuit or dress
/// takes its upper half's fabric and texture).
fn params_of<'a>(o: &'a OutfitParams, name: &str) -> &'a c3d_garment::outfit::GarmentParams {
    o.garments.iter().find(|g| g.kind.name() == name).unwrap_or(&o.garments[0])
}

fn rz(zrot: f32) -> Mat3 {
    Mat3::from_rotation_z(zrot)
}

/// `info.mat`'s variables.
fn info_mat(d: &Draw, s: &Simulated, names: &[String]) -> Vec<(&'static str, MatValue)> {
    let n = s.roots.len();
    let poses: Vec<f64> =
        s.poses.iter().flat_map(|t: &Theta| t.iter().flat_map(|j| j.to_array())).map(f64::from).collect();
    let trans: Vec<f64> = s.roots.iter().flat_map(|r| r.to_array()).map(f64::from).collect();
    let texture = |t: &Texture| match t {
        Texture::Color(c) => MatValue::Struct(vec![
            ("type".into(), MatValue::Char("color".into())),
            ("data".into(), MatValue::row(&c.map(f64::from))),
        ]),
        // The image is `<Garment>.png`, mapped by the OBJ's UVs.
        Texture::Pattern => MatValue::Struct(vec![("type".into(), MatValue::Char("pattern".into()))]),
    };
    let garments: Vec<(String, MatValue)> = names
        .iter()
        .map(|name| (name, params_of(&d.outfit, name)))
        .map(|(name, g)| {
            (
                name.clone(),
                MatValue::Struct(vec![
                    ("fabric".into(), MatValue::Char(g.fabric.clone())),
                    ("texture".into(), texture(&g.texture)),
                ]),
            )
        })
        .collect();
    // The kit's camera (on +X, looking along −X) placed to see the body on
    // every frame, and a sun from above, as CLOTH3D's renders had.
    let r = rz(d.zrot);
    let root = r * s.roots.first().copied().unwrap_or(Vec3::ZERO);
    let world: Vec<Vec3> =
        s.body_cache.frames().zip(&s.roots).flat_map(|(f, t)| f.iter().map(move |p| r * (*p + *t))).collect();
    let cam = c3d_core::camera::place(&world, root);
    vec![
        ("poses", MatValue::matrix(72, n, poses)),
        ("shape", MatValue::row(&d.shape.iter().map(|&b| b as f64).collect::<Vec<_>>())),
        ("gender", MatValue::int(i64::from(d.gender == Gender::Male))),
        ("trans", MatValue::matrix(3, n, trans)),
        ("zrot", MatValue::scalar(d.zrot as f64)),
        ("tightness", MatValue::row(&d.outfit.tightness.map(f64::from))),
        ("outfit", MatValue::Struct(garments)),
        ("camLoc", MatValue::row(&cam.to_array().map(f64::from))),
        (
            "lights",
            MatValue::Struct(vec![
                ("type".into(), MatValue::Char("sun".into())),
                (
                    "data".into(),
                    MatValue::Struct(vec![
                        ("pwr".into(), MatValue::scalar(3.0)),
                        ("rot".into(), MatValue::row(&[0.6, 0.0, d.zrot as f64 + 0.8])),
                    ]),
                ),
            ]),
        ),
    ]
}

/// `info.json`: info.mat's content and c3d's own fields.
#[derive(serde::Serialize)]
struct InfoJson<'a> {
    c3d_version: &'static str,
    sample: &'a str,
    sequence: &'a str,
    split: &'a str,
    dataset_seed: u64,
    slot: usize,
    attempt: u32,
    seed: u64,
    body_model: String,
    gender: u8,
    shape: &'a [f32],
    zrot: f32,
    tightness: [f32; 2],
    /// β + γ, the garments' shape.
    garment_shape: Vec<f32>,
    motion: &'a MotionSource,
    frames: usize,
    /// θ per frame (N × 72) and the root joint per frame (N × 3).
    poses: Vec<Vec<f32>>,
    trans: Vec<[f32; 3]>,
    outfit: BTreeMap<String, GarmentInfo<'a>>,
    sampled: &'a OutfitParams,
    conventions: &'static str,
    thresholds: &'a Thresholds,
    substeps: u32,
}

#[derive(serde::Serialize)]
struct GarmentInfo<'a> {
    fabric: &'a str,
    texture: &'a Texture,
    physical: &'a Fabric,
    vertices: usize,
}

const CONVENTIONS: &str = "Z up. <Garment>.pc16 frame f holds positions relative to the root joint, before zrot: \
world = Rz(zrot) (pc16[f] + trans[:, f]). <Garment>.obj is the rest-pose garment, fitted to the garments' shape \
(shape + tightness), relative to its rest body's root joint, before zrot (the frame of the .pc16 values). camLoc is \
the kit's camera (on +X, looking along -X, Z up, 640 x 480, 50 mm lens on a 36 mm sensor), placed to see the body on \
every frame. poses and shape are in the spaces of the body model info.json names (c3d's open body, SMPL layout, \
unless the dataset was made on the user's SMPL).";

/// Writes one accepted sample into `<out>/<split>/<sample>` atomically.
fn write_sample(out: &Path, d: &Draw, s: &Simulated, plan: &Plan, t: &Thresholds) -> Result<PathBuf, DatasetError> {
    let split = split_of(&d.sequence);
    let dest = out.join(split).join(&d.sample);
    std::fs::create_dir_all(out.join(split)).map_err(io_err(out))?;
    let tmp = tempfile::Builder::new().prefix(".tmp-").tempdir_in(out).map_err(io_err(out))?;
    let dir = tmp.path();
    let names: Vec<String> = s.garments.iter().map(|g| g.name.clone()).collect();
    for (g, cache) in s.garments.iter().zip(&s.caches) {
        c3d_io::write_obj(dir.join(format!("{}.obj", g.name)), &crate::outfit::at_root(&g.mesh, s.body_rest_root))?;
        cache.write(dir.join(format!("{}.pc16", g.name)))?;
    }
    for name in &names {
        if params_of(&d.outfit, name).texture == Texture::Pattern {
            let p = c3d_garment::pattern::image(d.outfit.seed, name);
            let image = c3d_io::preview::Image { width: p.width, height: p.height, rgb: p.rgb };
            c3d_io::preview::write_png(dir.join(format!("{name}.png")), &image)?;
        }
    }
    let vars = info_mat(d, s, &names);
    c3d_io::mat::write_mat(dir.join("info.mat"), &vars)?;
    let garment_shape = c3d_garment::garment_betas(&d.shape, d.outfit.tightness, s.beta1_grows);
    let outfit = s
        .garments
        .iter()
        .map(|g| (g, params_of(&d.outfit, &g.name)))
        .map(|(g, p)| {
            (
                g.name.clone(),
                GarmentInfo {
                    fabric: &p.fabric,
                    texture: &p.texture,
                    physical: &g.fabric,
                    vertices: g.mesh.positions.len(),
                },
            )
        })
        .collect();
    let info = InfoJson {
        c3d_version: env!("CARGO_PKG_VERSION"),
        sample: &d.sample,
        sequence: &d.sequence,
        split,
        dataset_seed: plan.seed,
        slot: d.slot,
        attempt: d.attempt,
        seed: d.seed,
        body_model: match &plan.body_models {
            Some(m) => m.name(d.gender),
            None => (if d.gender == Gender::Male { "c3d-open-male" } else { "c3d-open-female" }).into(),
        },
        gender: u8::from(d.gender == Gender::Male),
        shape: &d.shape,
        zrot: d.zrot,
        tightness: d.outfit.tightness,
        garment_shape,
        motion: &d.motion,
        frames: s.roots.len(),
        poses: s.poses.iter().map(|t| t.iter().flat_map(|j| j.to_array()).collect()).collect(),
        trans: s.roots.iter().map(|r| r.to_array()).collect(),
        outfit,
        sampled: &d.outfit,
        conventions: CONVENTIONS,
        thresholds: t,
        substeps: plan.substeps,
    };
    let json = serde_json::to_string_pretty(&info).map_err(|e| DatasetError::Input(e.to_string()))?;
    std::fs::write(dir.join("info.json"), json).map_err(io_err(dir))?;
    let quality =
        serde_json::to_string_pretty(&QualityJson { quality: &s.report.quality, garments: &s.report.garments })
            .map_err(|e| DatasetError::Input(e.to_string()))?;
    std::fs::write(dir.join("quality.json"), quality).map_err(io_err(dir))?;
    c3d_io::preview::write_png(dir.join("preview.png"), &crate::simulate::preview(s))?;
    if dest.exists() {
        // A whole sample from a run killed before its manifest line.
        std::fs::remove_dir_all(&dest).map_err(io_err(&dest))?;
    }
    std::fs::rename(tmp.keep(), &dest).map_err(io_err(&dest))?;
    Ok(dest)
}

/// quality.json: the per-frame report, no timings (the bytes are
/// deterministic).
#[derive(serde::Serialize)]
struct QualityJson<'a> {
    garments: &'a [crate::simulate::GarmentReport],
    quality: &'a [crate::simulate::FrameQualityRecord],
}

fn read_manifest(path: &Path) -> Result<Vec<Entry>, DatasetError> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(path).map_err(io_err(path))?;
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str(line) {
            Ok(e) => out.push(e),
            // A line cut by a kill is the last one; anything else is damage.
            Err(_) if k + 1 == text.lines().count() => break,
            Err(e) => {
                return Err(DatasetError::Input(format!("{}: line {}: {e}", path.display(), k + 1)));
            }
        }
    }
    Ok(out)
}

/// Cuts `path` back to its last whole line (a kill can leave part of one,
/// which the next entry would fuse with), fsyncs it, and returns how many
/// bytes went.
fn cut_to_last_line(path: &Path) -> Result<u64, DatasetError> {
    if !path.exists() {
        return Ok(0);
    }
    let bytes = std::fs::read(path).map_err(io_err(path))?;
    let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |k| k + 1);
    if keep == bytes.len() {
        return Ok(0);
    }
    let f = std::fs::OpenOptions::new().write(true).open(path).map_err(io_err(path))?;
    f.set_len(keep as u64).and_then(|_| f.sync_all()).map_err(io_err(path))?;
    Ok((bytes.len() - keep) as u64)
}

/// The manifest as `--resume` continues it: cut to its last whole line,
/// then read.
fn resume_manifest(path: &Path) -> Result<(Vec<Entry>, u64), DatasetError> {
    let cut = cut_to_last_line(path)?;
    Ok((read_manifest(path)?, cut))
}

struct Manifest {
    file: Mutex<std::fs::File>,
    path: PathBuf,
}

impl Manifest {
    fn append(&self, e: &Entry) -> Result<(), DatasetError> {
        let mut line = serde_json::to_string(e).map_err(|e| DatasetError::Input(e.to_string()))?;
        line.push('\n');
        let mut f = self.file.lock().unwrap_or_else(|p| p.into_inner());
        // One write per line, on a file opened for appending.
        f.write_all(line.as_bytes()).and_then(|_| f.sync_data()).map_err(io_err(&self.path))
    }
}

/// The dataset's own record (`dataset.json`), checked on `--resume`.
#[derive(serde::Serialize, serde::Deserialize, PartialEq, Debug)]
struct DatasetJson {
    c3d_version: String,
    plan: Plan,
    shard: [usize; 2],
}

/// Runs `opts`; returns the manifest entries this run added.
pub fn generate(opts: &Options, gpu: Option<&Gpu>, on: &(dyn Fn(Event) + Sync)) -> Result<Vec<Entry>, DatasetError> {
    let out = opts.out;
    let (i, n) = opts.shard;
    if n == 0 || i >= n {
        return Err(DatasetError::Input(format!("--shard {i}/{n}: want i/n with i < n")));
    }
    if opts.plan.frames == 0 {
        return Err(DatasetError::Input("--frames must be at least 1".into()));
    }
    if let Some(m) = &opts.plan.body_models {
        // Read both up front: a bad file is one error, not eight rejections per slot.
        for g in [Gender::Female, Gender::Male] {
            c3d_io::read_body_model(m.path(g))?;
        }
    }
    let record = DatasetJson { c3d_version: env!("CARGO_PKG_VERSION").into(), plan: opts.plan.clone(), shard: [i, n] };
    let record_path = out.join("dataset.json");
    let non_empty = out.exists() && std::fs::read_dir(out).map_err(io_err(out))?.next().is_some();
    if non_empty && !opts.resume {
        return Err(DatasetError::Input(format!(
            "{}: the output folder is not empty; pass --resume to continue the run in it",
            out.display()
        )));
    }
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    if non_empty {
        let text = std::fs::read_to_string(&record_path).map_err(io_err(&record_path))?;
        let old: DatasetJson =
            serde_json::from_str(&text).map_err(|e| DatasetError::Input(format!("{}: {e}", record_path.display())))?;
        if old.plan != record.plan || old.shard != record.shard {
            return Err(DatasetError::Input(format!(
                "{}: made with other settings ({:?}, shard {:?}); --resume needs the same ones",
                record_path.display(),
                old.plan,
                old.shard
            )));
        }
    } else {
        let json = serde_json::to_string_pretty(&record).map_err(|e| DatasetError::Input(e.to_string()))?;
        std::fs::write(&record_path, json).map_err(io_err(&record_path))?;
    }
    let manifest_path = out.join("manifest.jsonl");
    let (previous, cut_bytes) = resume_manifest(&manifest_path)?;
    if non_empty {
        // Temporary folders of a killed run.
        let mut temporaries = 0;
        for e in std::fs::read_dir(out).map_err(io_err(out))?.flatten() {
            if e.file_name().to_string_lossy().starts_with(".tmp-") {
                std::fs::remove_dir_all(e.path()).map_err(io_err(&e.path()))?;
                temporaries += 1;
            }
        }
        let count = |status: &str| previous.iter().filter(|e| e.status == status).count();
        on(Event::Resumed {
            done: count("done") + count("failed"),
            rejected: count("rejected"),
            temporaries,
            cut_bytes,
        });
    }
    let file =
        std::fs::OpenOptions::new().create(true).append(true).open(&manifest_path).map_err(io_err(&manifest_path))?;
    let manifest = Manifest { file: Mutex::new(file), path: manifest_path.clone() };
    let (chunks, skipped) = match &opts.plan.motions {
        Some(dir) => read_motions(dir)?,
        None => (Vec::new(), Vec::new()),
    };
    let mut added = Vec::new();
    for (file, reason) in &skipped {
        on(Event::Skipped { file, reason });
        let e = Entry {
            status: "skipped".into(),
            file: Some(file.to_string_lossy().into_owned()),
            reason: Some(reason.clone()),
            ..Default::default()
        };
        if !previous.contains(&e) {
            manifest.append(&e)?;
            added.push(e);
        }
    }
    if let (Some(dir), true) = (&opts.plan.motions, chunks.is_empty()) {
        return Err(DatasetError::Input(format!(
            "{}: no readable .npz or .bvh motion (see {})",
            dir.display(),
            manifest_path.display()
        )));
    }
    let slots: Vec<usize> = (0..opts.plan.sequences).filter(|s| s % n == i).collect();
    let finished =
        |s: usize| previous.iter().any(|e| e.slot == Some(s) && (e.status == "done" || e.status == "failed"));
    let todo: Vec<usize> = slots.iter().copied().filter(|&s| !finished(s)).collect();
    on(Event::Planned { todo: todo.len(), done: slots.len() - todo.len() });
    let added = Mutex::new(added);
    let first_error: Mutex<Option<DatasetError>> = Mutex::new(None);
    let record = |e: Entry| -> Result<(), DatasetError> {
        manifest.append(&e)?;
        added.lock().unwrap_or_else(|p| p.into_inner()).push(e);
        Ok(())
    };
    let run_slot = |slot: usize| -> Result<(), DatasetError> {
        let rejected_before =
            previous.iter().filter(|e| e.slot == Some(slot) && e.status == "rejected").filter_map(|e| e.attempt).max();
        let start = rejected_before.map_or(0, |a| a + 1);
        for attempt in start..MAX_ATTEMPTS {
            let (d, loaded) = draw(&opts.plan, &chunks, slot, attempt);
            let t0 = Instant::now();
            let result = simulate_draw(&d, loaded, &opts.plan, &opts.thresholds, out, gpu, &mut |done, total| {
                on(Event::Frame { slot, done, total })
            });
            let result = result.and_then(|s| match slid(&s, &opts.thresholds) {
                Some(r) => Err(SimulateError::Rejected(r)),
                None => Ok(s),
            });
            let reason = match result {
                Ok(s) => {
                    let t1 = Instant::now();
                    write_sample(out, &d, &s, &opts.plan, &opts.thresholds)?;
                    let write = t1.elapsed().as_secs_f64();
                    record(Entry {
                        slot: Some(slot),
                        attempt: Some(attempt),
                        status: "done".into(),
                        sample: Some(d.sample.clone()),
                        split: Some(split_of(&d.sequence).into()),
                        sequence: Some(d.sequence.clone()),
                        ..Default::default()
                    })?;
                    let seconds = t0.elapsed().as_secs_f64();
                    on(Event::Done { slot, sample: &d.sample, seconds, timings: s.timings, write });
                    return Ok(());
                }
                Err(SimulateError::Rejected(r)) => r,
                Err(SimulateError::Sim(e)) => format!("solver: {e}"),
                Err(e) => return Err(e.into()),
            };
            on(Event::Rejected { slot, attempt, reason: &reason, seconds: t0.elapsed().as_secs_f64() });
            record(Entry {
                slot: Some(slot),
                attempt: Some(attempt),
                status: "rejected".into(),
                sample: Some(d.sample.clone()),
                sequence: Some(d.sequence.clone()),
                reason: Some(reason),
                ..Default::default()
            })?;
        }
        record(Entry {
            slot: Some(slot),
            status: "failed".into(),
            reason: Some(format!("all {MAX_ATTEMPTS} attempts rejected")),
            ..Default::default()
        })?;
        Ok(())
    };
    // `jobs` workers take the slots in order; each sample's CPU stages use
    // rayon inside, and all share the one GPU.
    let next = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..opts.jobs.max(1).min(todo.len().max(1)) {
            scope.spawn(|| loop {
                if first_error.lock().unwrap_or_else(|p| p.into_inner()).is_some() {
                    return;
                }
                let k = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let Some(&slot) = todo.get(k) else { return };
                if let Err(e) = run_slot(slot) {
                    first_error.lock().unwrap_or_else(|p| p.into_inner()).get_or_insert(e);
                }
            });
        }
    });
    if let Some(e) = first_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e);
    }
    Ok(added.into_inner().unwrap_or_else(|p| p.into_inner()))
}

#[allow(clippy::too_many_arguments)]
fn simulate_draw(
    d: &Draw,
    loaded: Option<Motion>,
    plan: &Plan,
    thresholds: &Thresholds,
    out: &Path,
    gpu: Option<&Gpu>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Simulated, SimulateError> {
    let (source, params) = match &d.motion {
        MotionSource::Builtin { name, speed, amplitude, seed, seconds } => {
            (name.clone(), procedural::Params { speed: *speed, amplitude: *amplitude, seed: *seed, seconds: *seconds })
        }
        MotionSource::File { file, .. } => (file.clone(), procedural::Params::default()),
    };
    let mut motion = MotionRequest::new(&source);
    motion.params = params;
    motion.loaded = loaded;
    let req = Request {
        fabric: Fabric::preset("cotton").map_err(|e| SimulateError::Input(e.to_string()))?,
        garments: Vec::new(),
        generated: Vec::new(),
        outfit: Some(d.outfit.clone()),
        motion,
        gender: d.gender,
        shape: &d.shape,
        body_model: plan.body_models.as_ref().map(|m| m.path(d.gender)),
        collider: None,
        frames: Some(plan.frames),
        record_transitions: false,
        skirt_spacing: 0.01,
        config: Config { substeps: plan.substeps, ..Default::default() },
        self_collision: true,
        stop_if: Some(&|q, counts| frame_problem(q, counts, thresholds)),
        out,
    };
    crate::simulate::run(&req, gpu, progress)
}

/// One thing `verify` found wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub path: PathBuf,
    pub what: String,
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.what)
    }
}

/// What `verify` looked at.
#[derive(Debug, Default)]
pub struct Verified {
    pub samples: usize,
    pub frames: usize,
    pub garments: usize,
    pub problems: Vec<Problem>,
}

/// The sample folders of a dataset: (split, name, path), sorted.
fn samples_of(dir: &Path) -> Result<Vec<(String, String, PathBuf)>, DatasetError> {
    let mut out = Vec::new();
    for split in ["train", "test"] {
        let d = dir.join(split);
        if !d.exists() {
            continue;
        }
        for e in std::fs::read_dir(&d).map_err(io_err(&d))?.flatten() {
            if e.path().is_dir() {
                out.push((split.to_string(), e.file_name().to_string_lossy().into_owned(), e.path()));
            }
        }
    }
    out.sort();
    Ok(out)
}

fn mat_dims(v: Option<&MatValue>) -> Option<(Vec<usize>, Vec<f64>)> {
    v.and_then(MatValue::numbers).map(|(dims, data)| (dims.to_vec(), data))
}

/// How far `b` is turned about Z from `a` (the same points, moved), by
/// the least-squares rotation of their centred xy, and how far apart their
/// centres are (m).
fn turn_between(a: &[Vec3], b: &[Vec3]) -> (f32, f32) {
    let n = a.len().max(1) as f32;
    let (ca, cb) = (a.iter().sum::<Vec3>() / n, b.iter().sum::<Vec3>() / n);
    let (mut cross, mut dot) = (0.0f32, 0.0f32);
    for (p, q) in a.iter().zip(b) {
        let (p, q) = (*p - ca, *q - cb);
        cross += p.x * q.y - p.y * q.x;
        dot += p.x * q.x + p.y * q.y;
    }
    (cross.atan2(dot), ca.distance(cb))
}

/// Checks one sample folder; returns its sequence name and frame count.
fn verify_sample(dir: &Path, v: &mut Verified) -> Option<(String, usize)> {
    let mut problem = |path: &Path, what: String| v.problems.push(Problem { path: path.to_path_buf(), what });
    let mat_path = dir.join("info.mat");
    let vars = match c3d_io::mat::read_mat(&mat_path) {
        Ok(vars) => vars,
        Err(e) => {
            problem(&e.path, format!("does not parse: {}", e.kind));
            return None;
        }
    };
    let get = |name: &str| vars.iter().find(|(n, _)| n == name).map(|(_, v)| v);
    let frames = match mat_dims(get("poses")) {
        Some((dims, _)) if dims.len() == 2 && dims[0] == 72 => dims[1],
        other => {
            problem(&mat_path, format!("poses is {:?}, not 72 × N", other.map(|o| o.0)));
            return None;
        }
    };
    for (name, want) in [("shape", 10usize), ("tightness", 2), ("gender", 1), ("zrot", 1), ("camLoc", 3)] {
        if !mat_dims(get(name)).is_some_and(|(_, data)| data.len() == want && data.iter().all(|x| x.is_finite())) {
            problem(&mat_path, format!("{name} is missing or not {want} finite values"));
        }
    }
    match mat_dims(get("trans")) {
        Some((dims, data)) if dims == [3, frames] && data.iter().all(|x| x.is_finite()) => {}
        other => problem(&mat_path, format!("trans is {:?}, not 3 × {frames} finite values", other.map(|o| o.0))),
    }
    if !matches!(get("lights"), Some(MatValue::Struct(_))) {
        problem(&mat_path, "lights is missing or not a struct".into());
    }
    // CLOTH3D's conventions (formats.md, "Conventions seen in real samples").
    match get("gender") {
        Some(MatValue::Int64 { data, .. }) if data.len() == 1 && (0..=1).contains(&data[0]) => {}
        _ => problem(&mat_path, "gender is not an integer 0 or 1 (CLOTH3D's is int64: 0 female, 1 male)".into()),
    }
    let scalar = |name: &str| mat_dims(get(name)).and_then(|(_, d)| d.first().copied());
    let zrot = scalar("zrot").unwrap_or(0.0);
    if !(zrot > -std::f64::consts::PI && zrot <= std::f64::consts::PI) {
        problem(&mat_path, format!("zrot {zrot} is outside (-π, π], CLOTH3D's range"));
    }
    let rz = rz(zrot as f32);
    let roots: Vec<Vec3> = match mat_dims(get("trans")) {
        Some((_, t)) if t.len() == 3 * frames => {
            t.chunks_exact(3).map(|c| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32)).collect()
        }
        _ => vec![Vec3::ZERO; frames],
    };
    let cam = match mat_dims(get("camLoc")) {
        Some((_, c)) if c.len() == 3 => Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32),
        _ => Vec3::ZERO,
    };
    // The rest OBJ is in the PC16's frame: its first frame is the rest
    // garment turned only by the root's heading between the rest pose and
    // the first pose.
    let heading = mat_dims(get("poses"))
        .filter(|(_, p)| p.len() >= 3)
        .map(|(_, p)| {
            let root = Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32);
            let turn = c3d_core::glam::Quat::from_scaled_axis(root)
                * c3d_core::glam::Quat::from_scaled_axis(c3d_core::motion::rest_pose()[0]).inverse();
            let front = turn * Vec3::NEG_Y;
            front.x.atan2(-front.y)
        })
        .unwrap_or(0.0);
    let Some(MatValue::Struct(outfit)) = get("outfit") else {
        problem(&mat_path, "outfit is missing or not a struct".into());
        return None;
    };
    for (garment, g) in outfit {
        if !matches!(g.field("fabric"), Some(MatValue::Char(f)) if ["cotton", "silk", "denim", "leather"].contains(&f.as_str()))
        {
            problem(&mat_path, format!("outfit.{garment}.fabric is not cotton, silk, denim or leather"));
        }
        let texture = g.field("texture");
        match texture.and_then(|t| t.field("type")) {
            Some(MatValue::Char(t)) if t == "color" => {}
            Some(MatValue::Char(t)) if t == "pattern" => {
                if texture.and_then(|t| t.field("data")).is_some() {
                    problem(&mat_path, format!("outfit.{garment}.texture is a pattern with a data field"));
                }
                let png = dir.join(format!("{garment}.png"));
                if let Err(e) = c3d_io::preview::read_png(&png) {
                    problem(&png, format!("the pattern image does not read: {}", e.kind));
                }
            }
            _ => problem(&mat_path, format!("outfit.{garment}.texture.type is not color or pattern")),
        }
        v.garments += 1;
        let (obj_path, pc_path) = (dir.join(format!("{garment}.obj")), dir.join(format!("{garment}.pc16")));
        let mesh = match c3d_io::read_obj(&obj_path) {
            Ok(m) => m,
            Err(e) => {
                problem(&e.path, e.kind.to_string());
                continue;
            }
        };
        let cache = match c3d_io::PointCache::read(&pc_path) {
            Ok(c) => c,
            Err(e) => {
                problem(&e.path, e.kind.to_string());
                continue;
            }
        };
        if cache.points() != mesh.positions.len() {
            problem(
                &pc_path,
                format!("{} points, but {} has {} vertices", cache.points(), obj_path.display(), mesh.positions.len()),
            );
        }
        if cache.samples() != frames {
            problem(&pc_path, format!("{} frames, but info.mat's poses has {frames} columns", cache.samples()));
        }
        if let Some((k, p)) = cache.positions().iter().enumerate().find(|(_, p)| !p.is_finite()) {
            problem(
                &pc_path,
                format!(
                    "a non-finite value {p} at frame {}, vertex {}",
                    k / cache.points().max(1),
                    k % cache.points().max(1)
                ),
            );
        }
        if mesh.uv_faces.is_empty()
            || mesh.uvs.iter().any(|t| !(0.0..=1.0).contains(&t.x) || !(0.0..=1.0).contains(&t.y))
        {
            problem(&obj_path, "no per-corner UVs in [0, 1] (f v/vt), as CLOTH3D's OBJs have".into());
        }
        if let (true, Ok(first)) = (cache.points() == mesh.positions.len(), cache.frame(0)) {
            let (turn, apart) = turn_between(&mesh.positions, first);
            let off = (turn - heading + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI;
            if off.abs() > 25f32.to_radians() || apart > 0.3 {
                problem(
                    &obj_path,
                    format!(
                        "not in the PC16's frame (relative to the root, before zrot): frame 0 is turned {:.0}° \
                         and {apart:.2} m away from it, where the root's heading is {:.0}°",
                        turn.to_degrees(),
                        heading.to_degrees()
                    ),
                );
            }
        }
        if let Some((f, out)) = cache.frames().zip(&roots).enumerate().find_map(|(f, (p, root))| {
            let seen = |q: Vec3| {
                c3d_core::camera::project(cam, rz * q).is_some_and(|(px, _)| {
                    (0.0..c3d_core::camera::WIDTH as f32).contains(&px.x)
                        && (0.0..c3d_core::camera::HEIGHT as f32).contains(&px.y)
                })
            };
            let out = p.iter().filter(|q| !seen(**q + *root)).count() + usize::from(!seen(*root));
            (out > 0).then_some((f, out))
        }) {
            problem(
                &mat_path,
                format!(
                    "camLoc {cam}: the kit's camera (looking along -X) sees {out} of {garment}'s points and the root \
                     outside its 640 × 480 frame at frame {f}"
                ),
            );
        }
        let far = cache.positions().iter().map(|p| p.abs().max_element()).fold(0.0f32, f32::max);
        if far > 2.0 {
            problem(&pc_path, format!("a value of {far:.2} m, outside [-2, 2] where f16 keeps 1 mm precision"));
        }
    }
    let sequence = std::fs::read_to_string(dir.join("info.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|j| j.get("sequence").and_then(|s| s.as_str()).map(str::to_string))
        .unwrap_or_else(|| {
            let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            name.rsplit_once("_s").map_or(name.clone(), |(a, _)| a.to_string())
        });
    Some((sequence, frames))
}

/// Checks every sample of the dataset at `dir` (see `c3d dataset verify`).
pub fn verify(dir: &Path) -> Result<Verified, DatasetError> {
    if !dir.is_dir() {
        return Err(DatasetError::Input(format!("{}: not a folder", dir.display())));
    }
    let mut v = Verified::default();
    let samples = samples_of(dir)?;
    if samples.is_empty() {
        v.problems.push(Problem { path: dir.to_path_buf(), what: "no samples under train/ or test/".into() });
    }
    let mut by_split: BTreeMap<String, std::collections::BTreeSet<String>> = BTreeMap::new();
    for (split, _, path) in &samples {
        if let Some((sequence, frames)) = verify_sample(path, &mut v) {
            v.samples += 1;
            v.frames += frames;
            by_split.entry(split.clone()).or_default().insert(sequence);
        }
    }
    if let (Some(train), Some(test)) = (by_split.get("train"), by_split.get("test")) {
        for s in train.intersection(test) {
            v.problems
                .push(Problem { path: dir.to_path_buf(), what: format!("sequence {s} is in both train and test") });
        }
    }
    for e in std::fs::read_dir(dir).map_err(io_err(dir))?.flatten() {
        if e.file_name().to_string_lossy().starts_with(".tmp-") {
            v.problems
                .push(Problem { path: e.path(), what: "an unfinished sample (run with --resume to clean up)".into() });
        }
    }
    let manifest = dir.join("manifest.jsonl");
    if manifest.exists() {
        let entries = read_manifest(&manifest)?;
        let done: Vec<(String, String)> = entries
            .iter()
            .filter(|e| e.status == "done")
            .filter_map(|e| Some((e.split.clone()?, e.sample.clone()?)))
            .collect();
        for (split, sample) in &done {
            if !samples.iter().any(|(sp, n, _)| sp == split && n == sample) {
                v.problems
                    .push(Problem { path: manifest.clone(), what: format!("{split}/{sample} is done but missing") });
            }
        }
        for (split, name, path) in &samples {
            let count = done.iter().filter(|(sp, n)| sp == split && n == name).count();
            if count != 1 {
                v.problems.push(Problem {
                    path: path.clone(),
                    what: format!("listed as done {count} times in the manifest"),
                });
            }
        }
    }
    Ok(v)
}

/// Joins shard runs (`--shard i/n` for every i) into one dataset at `out`:
/// their samples, their manifests (sorted by slot) and one dataset.json.
pub fn merge(parts: &[PathBuf], out: &Path) -> Result<usize, DatasetError> {
    if out.exists() && std::fs::read_dir(out).map_err(io_err(out))?.next().is_some() {
        return Err(DatasetError::Input(format!("{}: the output folder is not empty", out.display())));
    }
    let mut plan: Option<Plan> = None;
    let mut shards = Vec::new();
    for p in parts {
        let path = p.join("dataset.json");
        let text = std::fs::read_to_string(&path).map_err(io_err(&path))?;
        let rec: DatasetJson =
            serde_json::from_str(&text).map_err(|e| DatasetError::Input(format!("{}: {e}", path.display())))?;
        match &plan {
            Some(pl) if *pl != rec.plan => {
                return Err(DatasetError::Input(format!(
                    "{}: made with other settings than {}",
                    path.display(),
                    parts[0].display()
                )))
            }
            _ => plan = Some(rec.plan.clone()),
        }
        shards.push(rec.shard);
    }
    let Some(plan) = plan else {
        return Err(DatasetError::Input("nothing to merge".into()));
    };
    let n = shards[0][1];
    let mut have: Vec<usize> = shards.iter().filter(|s| s[1] == n).map(|s| s[0]).collect();
    have.sort_unstable();
    if have != (0..n).collect::<Vec<_>>() || shards.len() != n {
        return Err(DatasetError::Input(format!(
            "shards {shards:?} are not 0/{n} … {}/{n}, each once",
            n.saturating_sub(1)
        )));
    }
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    let mut entries = Vec::new();
    let mut count = 0;
    for p in parts {
        for (split, name, path) in samples_of(p)? {
            let dest = out.join(&split).join(&name);
            if dest.exists() {
                return Err(DatasetError::Input(format!("{}: {split}/{name} is in two parts", path.display())));
            }
            std::fs::create_dir_all(&dest).map_err(io_err(&dest))?;
            for f in std::fs::read_dir(&path).map_err(io_err(&path))?.flatten() {
                let to = dest.join(f.file_name());
                // A hard link where the parts share a file system; a copy
                // otherwise.
                if std::fs::hard_link(f.path(), &to).is_err() {
                    std::fs::copy(f.path(), &to).map_err(io_err(&to))?;
                }
            }
            count += 1;
        }
        for e in read_manifest(&p.join("manifest.jsonl"))? {
            if !entries.contains(&e) {
                entries.push(e);
            }
        }
    }
    sort_entries(&mut entries);
    let mut text = String::new();
    for e in &entries {
        text.push_str(&serde_json::to_string(e).map_err(|e| DatasetError::Input(e.to_string()))?);
        text.push('\n');
    }
    std::fs::write(out.join("manifest.jsonl"), text).map_err(io_err(out))?;
    let rec = DatasetJson { c3d_version: env!("CARGO_PKG_VERSION").into(), plan, shard: [0, 1] };
    let json = serde_json::to_string_pretty(&rec).map_err(|e| DatasetError::Input(e.to_string()))?;
    std::fs::write(out.join("dataset.json"), json).map_err(io_err(out))?;
    Ok(count)
}

/// Manifest order independent of which job finished first: skipped files,
/// then by slot and attempt.
pub fn sort_entries(entries: &mut [Entry]) {
    entries.sort_by(|a, b| {
        (a.slot, a.attempt.map_or(u32::MAX, |x| x), &a.file).cmp(&(b.slot, b.attempt.map_or(u32::MAX, |x| x), &b.file))
    });
}

/// Reads a dataset's manifest.
pub fn manifest(dir: &Path) -> Result<Vec<Entry>, DatasetError> {
    read_manifest(&dir.join("manifest.jsonl"))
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

    /// A manifest cut by a kill at every byte of its last line, resumed
    /// (cut to its last whole line, the lost entry appended again, as the
    /// rerun does) and resumed a second time, ends byte-identical to the
    /// uninterrupted one. Before the cut, the appended entry fused with the
    /// fragment and the second resume called the file damaged.
    #[test]
    fn a_manifest_cut_at_any_byte_of_its_last_line_resumes_twice_to_the_same_bytes() {
        let entries = [
            Entry {
                slot: Some(0),
                attempt: Some(0),
                status: "rejected".into(),
                reason: Some("x".into()),
                ..Default::default()
            },
            Entry {
                slot: Some(0),
                attempt: Some(1),
                status: "done".into(),
                sample: Some("walk00000_s0".into()),
                ..Default::default()
            },
        ];
        let lines: Vec<String> = entries.iter().map(|e| serde_json::to_string(e).unwrap() + "\n").collect();
        let whole = lines.concat();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("manifest.jsonl");
        let start = lines[0].len();
        for cut in start..=whole.len() {
            std::fs::write(&path, &whole.as_bytes()[..cut]).unwrap();
            for _ in 0..2 {
                let before = std::fs::metadata(&path).unwrap().len();
                let (got, dropped) = resume_manifest(&path).unwrap();
                let kept = std::fs::metadata(&path).unwrap().len();
                assert_eq!(kept + dropped, before, "cut at {cut}");
                // Only whole lines survive: the first one, or both.
                assert_eq!(kept as usize, lines[..got.len()].concat().len(), "cut at {cut}");
                assert_eq!(got[..], entries[..got.len()], "cut at {cut}");
                let file = std::fs::OpenOptions::new().append(true).open(&path).unwrap();
                let m = Manifest { file: Mutex::new(file), path: path.clone() };
                for e in &entries[got.len()..] {
                    m.append(e).unwrap();
                }
            }
            assert_eq!(std::fs::read_to_string(&path).unwrap(), whole, "cut at {cut}");
        }
    }
}
