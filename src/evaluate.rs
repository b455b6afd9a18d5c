//! `c3d model eval` (issue 13): the paper's Tab. 3 for a trained SVAE on a
//! dataset's held-out split.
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
//! - KL divergence of q(z | x) from N(0, I), averaged over z's dimensions.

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
    /// "frames" (a static dataset's draped frames) or "static" (rest OBJs).
    pub rows: &'static str,
    /// "test", or "train" when the dataset has no test rows.
    pub split: &'static str,
    pub by_garment: BTreeMap<String, (usize, Measures)>,
    pub all: (usize, Measures),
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
    let (shape, gender, tightness, split, garment) =
        (&reg.shape, &reg.gender, &reg.tightness, &reg.split, &reg.garment);
    let faces = &reg.graph.faces;
    let n = reg.graph.len();
    let test: Vec<usize> = (0..row_of.len()).filter(|&r| split[row_of[r]] == 1).collect();
    let (chosen, split_name) = if test.is_empty() { ((0..row_of.len()).collect(), "train") } else { (test, "test") };
    let v3 = |d: &[f32]| d.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect::<Vec<_>>();
    let mut per: Vec<(usize, Measures)> = Vec::new();
    for r in chosen {
        let s = row_of[r];
        let mut cvar: Vec<f32> = shape[s * 10..s * 10 + 10].to_vec();
        cvar.push(gender[s] as f32);
        cvar.extend_from_slice(&tightness[s * 2..s * 2 + 2]);
        let cvar = Tensor::new(vec![1, 13], cvar);
        let off = &offsets[r * n * 3..(r + 1) * n * 3];
        let b = &body[r * n * 3..(r + 1) * n * 3];
        let coded = enc.run(&[
            ("offsets", &Tensor::new(vec![1, n, 3], off.to_vec())),
            ("body", &Tensor::new(vec![1, n, 3], b.to_vec())),
            ("cvar", &cvar),
        ])?;
        let get = |out: &[(String, Tensor)], name: &str, path: &Path| {
            out.iter().find(|(k, _)| k == name).map(|(_, t)| t.data.clone()).ok_or_else(|| {
                GenerateError::Input(format!("{}: the model has no output named {name}", path.display()))
            })
        };
        let (mu, logvar) = (get(&coded, "mu", encoder)?, get(&coded, "logvar", encoder)?);
        if mu.len() != LATENT {
            return Err(GenerateError::Input(format!(
                "{}: mu has {} values, not {LATENT}",
                encoder.display(),
                mu.len()
            )));
        }
        let decoded = dec.run(&[("z", &Tensor::new(vec![1, LATENT], mu.clone())), ("cvar", &cvar)])?;
        let (p_off, p_mask) = (get(&decoded, "offsets", decoder)?, get(&decoded, "mask", decoder)?);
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
    }
    let mut by_garment = BTreeMap::new();
    for (g, name) in GARMENT_TYPES.iter().enumerate() {
        let rows: Vec<Measures> = per.iter().filter(|p| p.0 == g).map(|p| p.1).collect();
        if !rows.is_empty() {
            by_garment.insert(name.to_string(), (rows.len(), mean(&rows)));
        }
    }
    let all: Vec<Measures> = per.iter().map(|p| p.1).collect();
    Ok(Evaluation {
        rows: if still { "frames" } else { "static" },
        split: split_name,
        by_garment,
        all: (all.len(), mean(&all)),
    })
}
