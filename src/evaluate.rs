//! `c3d model eval` (issue 13): the paper's Tab. 3 for a trained SVAE on a
//! dataset's held-out split, and Tab. 4 for a trained DVAE
//! ([`evaluate_dynamic`]: its frames, with no mask of its own).
//!
//! The dataset is registered onto the body graph as `export-data` does
//! (a `--static` dataset's draped frames, else each garment's rest OBJ: the
//! rows `tools/gcvae/train.py` trains on by default), each test row is
//! encoded (z = the encoder's mean), decoded, and measured:
//! - surface: mean distance (mm) between decoded and true positions over
//!   the true mask's vertices;
//! - normals: mean angle (rad) between decoded and true face normals over
//!   the faces inside the true mask;
//! - mask IoU, the decoded mask thresholded at 0.5;
//! - KL divergence of q(z | x) from N(0, I), averaged over z's dimensions;
//! - SVAE also: garment, the mean distance (mm) from the true garment's own
//!   vertices (its OBJ, or PC16 frame) to the decoded surface (the decoded
//!   mask's faces), which counts what the registration misses too: on the
//!   body's topology a skirt's panel between the legs is not there.
//!
//! Skirts and dresses are coded, decoded and measured on the skirt
//! topology, as they are registered and trained.

use std::collections::BTreeMap;
use std::path::Path;

use c3d_core::glam::Vec3;
use c3d_model::{Model, Tensor};

use crate::dataset::GARMENT_TYPES;
use crate::generate::{GenerateError, LATENT};

/// One row's measures: surface (mm), normals (rad), mask IoU, KL.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measures {
    pub surface_mm: f64,
    pub normals_rad: f64,
    pub mask_iou: f64,
    pub kl: f64,
}

/// Tab. 3: per garment type (and "all"), rows and mean measures.
#[derive(Clone, Debug, Default)]
pub struct Evaluation {
    /// "frames" (a static dataset's draped frames), "static" (rest OBJs) or
    /// "dynamic" (DVAE's frames).
    pub rows: &'static str,
    /// "test", or "train" when the dataset has no test rows.
    pub split: &'static str,
    pub by_garment: BTreeMap<String, (usize, Measures)>,
    pub all: (usize, Measures),
    /// DVAE only: per garment type (and "all") the surface error (mm) of
    /// the body alone (zero offsets), the baseline a dynamic model must beat.
    pub body_alone_mm: BTreeMap<String, f64>,
    /// SVAE only: per garment type (and "all") the mean distance (mm) of
    /// the true garment's vertices to the decoded surface.
    pub garment_mm: BTreeMap<String, f64>,
}

/// The mean distance (mm) of `garment`'s vertices to the surface of
/// `body` + `offsets` over the `faces` whose corners `mask` keeps (> 0.5);
/// NaN when it keeps none.
fn garment_error(garment: &[Vec3], body: &[Vec3], offsets: &[Vec3], mask: &[f32], faces: &[[u32; 3]]) -> f64 {
    let kept: Vec<[u32; 3]> = faces.iter().filter(|f| f.iter().all(|&v| mask[v as usize] > 0.5)).copied().collect();
    if kept.is_empty() || garment.is_empty() {
        return f64::NAN;
    }
    let surface: Vec<Vec3> = body.iter().zip(offsets).map(|(b, o)| *b + *o).collect();
    let near = c3d_core::measure::Inside::new(&surface, &kept);
    garment.iter().map(|&p| f64::from(near.distance(p))).sum::<f64>() * 1e3 / garment.len() as f64
}

fn mean(rows: &[Measures]) -> Measures {
    let n = rows.len().max(1) as f64;
    let sum = |f: fn(&Measures) -> f64| rows.iter().map(f).sum::<f64>() / n;
    Measures {
        surface_mm: sum(|m| m.surface_mm),
        normals_rad: sum(|m| m.normals_rad),
        mask_iou: sum(|m| m.mask_iou),
        kl: sum(|m| m.kl),
    }
}

fn face_normal(p: &[Vec3], f: &[u32; 3]) -> Vec3 {
    let [a, b, c] = f.map(|v| p[v as usize]);
    (b - a).cross(c - a).normalize_or_zero()
}

/// The measures of one row: `truth` and `pred` offsets on `body`.
pub fn measure(
    faces: &[[u32; 3]],
    body: &[Vec3],
    truth: (&[Vec3], &[bool]),
    pred: (&[Vec3], &[f32]),
    mu: &[f32],
    logvar: &[f32],
) -> Measures {
    let (t_off, t_mask) = truth;
    let (p_off, p_mask) = pred;
    let inside: Vec<usize> = (0..body.len()).filter(|&i| t_mask[i]).collect();
    let surface =
        inside.iter().map(|&i| f64::from(p_off[i].distance(t_off[i]))).sum::<f64>() * 1e3 / inside.len().max(1) as f64;
    let at = |o: &[Vec3]| body.iter().zip(o).map(|(b, o)| *b + *o).collect::<Vec<Vec3>>();
    let (pt, tt) = (at(p_off), at(t_off));
    let kept: Vec<&[u32; 3]> = faces.iter().filter(|f| f.iter().all(|&v| t_mask[v as usize])).collect();
    let angle = kept
        .iter()
        .map(|f| f64::from(face_normal(&pt, f).dot(face_normal(&tt, f)).clamp(-1.0, 1.0).acos()))
        .sum::<f64>()
        / kept.len().max(1) as f64;
    let (mut both, mut either) = (0usize, 0usize);
    for (&t, &p) in t_mask.iter().zip(p_mask) {
        let p = p > 0.5;
        both += usize::from(t && p);
        either += usize::from(t || p);
    }
    let kl = mu.iter().zip(logvar).map(|(&m, &l)| -0.5 * f64::from(1.0 + l - m * m - l.exp())).sum::<f64>()
        / mu.len().max(1) as f64;
    Measures { surface_mm: surface, normals_rad: angle, mask_iou: both as f64 / either.max(1) as f64, kl }
}

fn output(out: &[(String, Tensor)], name: &str, path: &Path) -> Result<Vec<f32>, GenerateError> {
    out.iter()
        .find(|(k, _)| k == name)
        .map(|(_, t)| t.data.clone())
        .ok_or_else(|| GenerateError::Input(format!("{}: the model has no output named {name}", path.display())))
}

/// β, gender code and γ of static row `s`: SVAE's condition.
fn static_cvar(reg: &crate::dataset::Registered, s: usize) -> Vec<f32> {
    let mut c: Vec<f32> = reg.shape[s * 10..s * 10 + 10].to_vec();
    c.push(reg.gender[s] as f32);
    c.extend_from_slice(&reg.tightness[s * 2..s * 2 + 2]);
    c
}

/// (μ, log σ²) of one row's offsets and body (n × 3 each) through the
/// encoder `enc` (opened from `path`), on the skirt topology if `skirt`.
fn encode(
    enc: &mut Model,
    path: &Path,
    (off, body): (&[f32], &[f32]),
    cvar: &Tensor,
    skirt: bool,
) -> Result<(Vec<f32>, Vec<f32>), GenerateError> {
    let n = off.len() / 3;
    let coded = crate::generate::run_on(
        enc,
        &[
            ("offsets", &Tensor::new(vec![1, n, 3], off.to_vec())),
            ("body", &Tensor::new(vec![1, n, 3], body.to_vec())),
            ("cvar", cvar),
        ],
        skirt,
    )?;
    let (mu, logvar) = (output(&coded, "mu", path)?, output(&coded, "logvar", path)?);
    if mu.len() != LATENT {
        return Err(GenerateError::Input(format!("{}: mu has {} values, not {LATENT}", path.display(), mu.len())));
    }
    Ok((mu, logvar))
}

/// Per evaluated row: its garment type and measures.
type Scored = Vec<(usize, Measures)>;

fn tabulate(per: &[(usize, Measures)]) -> (BTreeMap<String, (usize, Measures)>, (usize, Measures)) {
    let mut by_garment = BTreeMap::new();
    for (g, name) in GARMENT_TYPES.iter().enumerate() {
        let rows: Vec<Measures> = per.iter().filter(|p| p.0 == g).map(|p| p.1).collect();
        if !rows.is_empty() {
            by_garment.insert(name.to_string(), (rows.len(), mean(&rows)));
        }
    }
    let all: Vec<Measures> = per.iter().map(|p| p.1).collect();
    (by_garment, (all.len(), mean(&all)))
}

/// Evaluates a DVAE (`decoder`, `encoder`) on the test split's frames of
/// `dataset`, every `every`-th, as Tab. 4: each frame's static garment is
/// coded by SVAE's encoder `svae_encoder` (z_s, its mean), the frame by
/// DVAE's encoder (z_d, its mean), then decoded on the frame's posed body
/// and measured over the frame's own mask (`mask_iou` is NaN: DVAE has no
/// mask branch; KL is z_d's).
pub fn evaluate_dynamic(
    decoder: &Path,
    encoder: &Path,
    svae_encoder: &Path,
    library: Option<&Path>,
    dataset: &Path,
    every: usize,
) -> Result<Evaluation, GenerateError> {
    let mut dec = Model::open(decoder, library)?;
    let mut enc = Model::open(encoder, library)?;
    let mut senc = Model::open(svae_encoder, library)?;
    let reg =
        crate::dataset::register_dataset(dataset, every.max(1)).map_err(|e| GenerateError::Input(e.to_string()))?;
    let n = reg.graph.len();
    let clip = crate::dataset::CLIP.len() * 72;
    let test: Vec<usize> = (0..reg.frames.count).filter(|&r| reg.split[reg.frame_static[r] as usize] == 1).collect();
    let (chosen, split_name) =
        if test.is_empty() { ((0..reg.frames.count).collect(), "train") } else { (test, "test") };
    if chosen.is_empty() {
        return Err(GenerateError::Input(format!("{}: no frames to evaluate DVAE on", dataset.display())));
    }
    let v3 = |d: &[f32]| d.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect::<Vec<_>>();
    let mut codes: BTreeMap<usize, Vec<f32>> = BTreeMap::new();
    let (mut per, mut alone): (Scored, Scored) = (Vec::new(), Vec::new());
    for r in chosen {
        let s = reg.frame_static[r] as usize;
        if let std::collections::btree_map::Entry::Vacant(e) = codes.entry(s) {
            let rows = (&reg.rows.offsets[s * n * 3..(s + 1) * n * 3], &reg.rows.body[s * n * 3..(s + 1) * n * 3]);
            let cvar = Tensor::new(vec![1, crate::generate::CVAR], static_cvar(&reg, s));
            e.insert(encode(&mut senc, svae_encoder, rows, &cvar, reg.topology[s] == 1)?.0);
        }
        let skirt = reg.topology[s] == 1;
        let faces = if skirt { &reg.skirt.faces } else { &reg.graph.faces };
        let mut cvar = static_cvar(&reg, s);
        cvar.extend_from_slice(&reg.frame_clip_pose[r * clip..(r + 1) * clip]);
        cvar.extend_from_slice(&codes[&s]);
        let cvar = Tensor::new(vec![1, crate::generate::DVAE_CVAR], cvar);
        let off = &reg.frames.offsets[r * n * 3..(r + 1) * n * 3];
        let b = &reg.frames.body[r * n * 3..(r + 1) * n * 3];
        let (mu, logvar) = encode(&mut enc, encoder, (off, b), &cvar, skirt)?;
        let decoded = crate::generate::run_on(
            &mut dec,
            &[("z", &Tensor::new(vec![1, LATENT], mu.clone())), ("cvar", &cvar)],
            skirt,
        )?;
        let p_off = output(&decoded, "offsets", decoder)?;
        if p_off.len() != n * 3 {
            return Err(GenerateError::Input(format!(
                "{}: decodes {} values, but the dataset's body graph wants {}",
                decoder.display(),
                p_off.len(),
                n * 3
            )));
        }
        let t_mask: Vec<bool> = reg.frames.mask[r * n..(r + 1) * n].iter().map(|&m| m != 0).collect();
        let own: Vec<f32> = t_mask.iter().map(|&m| f32::from(u8::from(m))).collect();
        let m = measure(faces, &v3(b), (&v3(off), &t_mask), (&v3(&p_off), &own), &mu, &logvar);
        per.push((reg.garment[s] as usize, Measures { mask_iou: f64::NAN, ..m }));
        let inside = t_mask.iter().filter(|&&m| m).count().max(1) as f64;
        let zero = v3(off).iter().zip(&t_mask).filter(|p| *p.1).map(|p| f64::from(p.0.length())).sum::<f64>();
        alone.push((reg.garment[s] as usize, Measures { surface_mm: zero * 1e3 / inside, ..Measures::default() }));
    }
    let (by_garment, all) = tabulate(&per);
    let (alone_by, alone_all) = tabulate(&alone);
    let mut body_alone_mm: BTreeMap<String, f64> = alone_by.into_iter().map(|(k, v)| (k, v.1.surface_mm)).collect();
    body_alone_mm.insert("all".into(), alone_all.1.surface_mm);
    Ok(Evaluation { rows: "dynamic", split: split_name, by_garment, all, body_alone_mm, garment_mm: BTreeMap::new() })
}

/// Evaluates the decoder `decoder` and encoder `encoder` on `dataset`.
pub fn evaluate(
    decoder: &Path,
    encoder: &Path,
    library: Option<&Path>,
    dataset: &Path,
) -> Result<Evaluation, GenerateError> {
    let mut dec = Model::open(decoder, library)?;
    let mut enc = Model::open(encoder, library)?;
    let still = crate::dataset::plan_of(dataset).map_err(|e| GenerateError::Input(e.to_string()))?.still;
    let reg = crate::dataset::register_dataset(dataset, usize::from(still))
        .map_err(|e| GenerateError::Input(e.to_string()))?;
    let (rows, row_of): (&crate::dataset::Rows, Vec<usize>) = if still {
        (&reg.frames, reg.frame_static.iter().map(|&r| r as usize).collect())
    } else {
        (&reg.rows, (0..reg.rows.count).collect())
    };
    let (offsets, mask, body) = (&rows.offsets, &rows.mask, &rows.body);
    let (split, garment) = (&reg.split, &reg.garment);
    let n = reg.graph.len();
    let test: Vec<usize> = (0..row_of.len()).filter(|&r| split[row_of[r]] == 1).collect();
    let (chosen, split_name) = if test.is_empty() { ((0..row_of.len()).collect(), "train") } else { (test, "test") };
    let v3 = |d: &[f32]| d.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect::<Vec<_>>();
    let mut per: Vec<(usize, Measures)> = Vec::new();
    let mut on_garment: Scored = Vec::new();
    for r in chosen {
        let s = row_of[r];
        let cvar = Tensor::new(vec![1, crate::generate::CVAR], static_cvar(&reg, s));
        let off = &offsets[r * n * 3..(r + 1) * n * 3];
        let b = &body[r * n * 3..(r + 1) * n * 3];
        let skirt = reg.topology[s] == 1;
        let faces = if skirt { &reg.skirt.faces } else { &reg.graph.faces };
        let (mu, logvar) = encode(&mut enc, encoder, (off, b), &cvar, skirt)?;
        let decoded = crate::generate::run_on(
            &mut dec,
            &[("z", &Tensor::new(vec![1, LATENT], mu.clone())), ("cvar", &cvar)],
            skirt,
        )?;
        let (p_off, p_mask) = (output(&decoded, "offsets", decoder)?, output(&decoded, "mask", decoder)?);
        if p_off.len() != n * 3 || p_mask.len() != n {
            return Err(GenerateError::Input(format!(
                "{}: decodes {} vertices, but the dataset's body graph has {n}",
                decoder.display(),
                p_mask.len()
            )));
        }
        let t_mask: Vec<bool> = mask[r * n..(r + 1) * n].iter().map(|&m| m != 0).collect();
        let m = measure(faces, &v3(b), (&v3(off), &t_mask), (&v3(&p_off), &p_mask), &mu, &logvar);
        per.push((garment[s] as usize, m));
        // The true garment: the row's PC16 frame, or its rest OBJ.
        let (path, name) = (&reg.paths[reg.sample[s] as usize], GARMENT_TYPES[garment[s] as usize]);
        let obj = c3d_io::read_obj(path.join(format!("{name}.obj")))?;
        let mut truth = obj.positions;
        if still {
            let cache = c3d_io::PointCache::read(path.join(format!("{name}.pc16")))?;
            truth = cache.frames().nth(reg.frame_index[r] as usize).map(<[Vec3]>::to_vec).unwrap_or_default();
        }
        let e = garment_error(&truth, &v3(b), &v3(&p_off), &p_mask, faces);
        if e.is_finite() {
            on_garment.push((garment[s] as usize, Measures { surface_mm: e, ..Measures::default() }));
        }
    }
    let (by_garment, all) = tabulate(&per);
    let (garment_by, garment_all) = tabulate(&on_garment);
    let mut garment_mm: BTreeMap<String, f64> = garment_by.into_iter().map(|(k, v)| (k, v.1.surface_mm)).collect();
    garment_mm.insert("all".into(), garment_all.1.surface_mm);
    Ok(Evaluation {
        rows: if still { "frames" } else { "static" },
        split: split_name,
        by_garment,
        all,
        body_alone_mm: BTreeMap::new(),
        garment_mm,
    })
}
