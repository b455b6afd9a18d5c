//! Slots and attempts: the seeded draw of one sequence, the split, and
//! motions read from `--motions`.

use super::*;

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
pub(super) fn fnv1a(s: &str) -> u64 {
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
pub(super) struct Chunk {
    file: PathBuf,
    /// `<stem>`, the source sequence.
    sequence: String,
    index: usize,
    motion: Motion,
}

/// Reads `--motions DIR`: its chunks, and the files skipped with why.
/// Files that could not be read, and why.
type Skipped = Vec<(PathBuf, String)>;

pub(super) fn read_motions(dir: &Path) -> Result<(Vec<Chunk>, Skipped), DatasetError> {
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
pub(super) fn sanitize(s: &str) -> String {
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

pub(super) fn draw(plan: &Plan, chunks: &[Chunk], slot: usize, attempt: u32) -> (Draw, Option<Motion>) {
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
        // A static sample draws the same body and outfit as the dynamic
        // slot of its seed (the same draws are taken), then holds still.
        let name = if plan.still { procedural::REST.to_string() } else { name };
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
