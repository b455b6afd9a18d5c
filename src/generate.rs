//! `c3d model generate` (issue 13): a garment from the learned model, with
//! no simulation. Four steps, as the paper's supplementary §9.6 runs them:
//! 1. take the garment code z, or sample it from N(0, I) with a seed;
//! 2. run the SVAE decoder ((z, cvar) → per graph vertex offsets and mask
//!    probability; cvar = β, gender, γ) through ONNX Runtime;
//! 3. keep the graph's faces whose three corners the mask keeps (> 0.5),
//!    on the rest body of β (rest pose, relative to the root joint: the
//!    frame `export-data`'s rows and the OBJ of a sample use), each vertex
//!    kept [`GAP`] off the body along its normal ([`lift_off_body`]);
//!    after step 4, any vertex still inside the body (by its winding
//!    number) is put [`GAP`] in front of it ([`resolve_inside`]);
//! 4. smooth the boundary by Eq. 6 (`c3d_model::smooth`).
//!
//! A skirt or dress is decoded on the skirt topology (`Request::skirt`:
//! the inner legs joined, paper §4.2): the networks take it as their
//! `topology` input, and its faces are the ones kept, so the panel
//! between the legs is one surface.
//!
//! It writes `<name>.obj`, `generated.json` (the z and cvar used) and
//! `preview.png` (the garment on its rest body). With
//! a motion it also writes `<name>.pc16` and `info.mat` in a dataset
//! sample's layout, so `c3d export gltf` and CLOTH3D's readers take it.
//! Each frame comes from one of two places:
//! - with a DVAE decoder (`Request::dynamic`), the paper's dynamic model:
//!   per frame it decodes offsets from the body posed by that frame,
//!   conditioned on β, gender, γ, θ over the 12-frame clip that ends there
//!   ([`crate::dataset::CLIP`]) and the garment code z (z_s), with the
//!   wrinkle code z_d = 0, its prior's mean; the SVAE's mask keeps the
//!   same faces, each vertex is kept [`GAP`] off the posed body, Eq. 6
//!   smooths each frame's boundary, and [`resolve_inside`] clears the body;
//! - without one, each garment vertex is skinned with the weights of the
//!   body vertex it was decoded on (its rest position, offset included,
//!   carried back to the body's zero pose through that vertex's own
//!   rest-pose transform, then posed), so it follows the body as SMPL+D
//!   offsets do, with no wrinkles of its own; [`resolve_inside`] clears
//!   the body where a joint's bend folds the garment into it.

use std::path::{Path, PathBuf};

use c3d_core::body::{BodyModel, Gender, Shaped, Theta};
use c3d_core::glam::{Mat3, Vec3};
use c3d_core::TriMesh;
use c3d_model::register::BodyGraph;
use c3d_model::{Model, ModelError, Tensor};
use rand::SeedableRng;

use crate::human::{self, MotionRequest};

/// How far off the body every generated vertex stays, along its body
/// vertex's normal, m: the cloth solver's contact margin (c3d-sim's
/// `Config::margin`), so a generated garment sits where a simulated one
/// would. The collision term of Eq. 4 is a training loss, not a
/// guarantee: a tight garment's decoded offsets are a few millimetres,
/// and where they err they dip under the skin (DVAE's walking trousers
/// showed the shins through in patches until this).
pub const GAP: f32 = 0.002;

/// Moves each of `placed` (a graph vertex's body point plus its decoded
/// offset) out along its body normal until it lies [`GAP`] off the body
/// point; those already farther are unmoved.
pub fn lift_off_body(placed: &mut [Vec3], body: &[Vec3], normals: &[Vec3]) {
    for ((p, b), n) in placed.iter_mut().zip(body).zip(normals) {
        let height = (*p - *b).dot(*n);
        if height < GAP {
            *p += *n * (GAP - height);
        }
    }
}

/// Puts every one of `points` that lies inside the body (`body` with
/// `faces`, by the whole body's winding number) back outside, [`GAP`] in
/// front of its nearest body triangle, and returns how many it moved.
/// Lifting along a body vertex's normal cannot clear an armpit or a
/// crotch, where one part's normal points into the next, and Eq. 6 moves
/// rim vertices along a limb (a walking jumpsuit's hems went 20 mm into the
/// shins). A point the first placement leaves inside (in a crease) is
/// placed again, up to three times.
pub fn resolve_inside(points: &mut [Vec3], body: &[Vec3], faces: &[[u32; 3]]) -> usize {
    let inside = c3d_core::measure::Inside::new(body, faces);
    let mut moved = 0;
    for p in points.iter_mut() {
        let mut was = false;
        for _ in 0..3 {
            if inside.winding(*p).abs() <= 0.5 {
                break;
            }
            let Some((q, _, t)) = inside.closest(*p) else { break };
            let [a, b, c] = inside.triangle(t);
            *p = q + (b - a).cross(c - a).normalize_or_zero() * GAP;
            was = true;
        }
        moved += usize::from(was);
    }
    moved
}

/// The garment's vertices (`used`, graph indices) from decoded `offsets`
/// (x, y, z per graph vertex) on `body` (all the body model's vertices):
/// each placed on its body vertex, lifted [`GAP`] off the skin, the rim
/// smoothed by Eq. 6 under the mask `keep`, then the body cleared. The
/// static garment and each DVAE frame are made so.
fn dress(
    model: &BodyModel,
    graph: &BodyGraph,
    body: &[Vec3],
    offsets: &[f32],
    (keep, used): (&[bool], &[usize]),
) -> Vec<Vec3> {
    let graph_body = graph.positions(body);
    let mut placed: Vec<Vec3> =
        graph_body.iter().zip(offsets.chunks_exact(3)).map(|(p, o)| *p + Vec3::new(o[0], o[1], o[2])).collect();
    lift_off_body(&mut placed, &graph_body, &graph.positions(&c3d_core::body::vertex_normals(body, &model.faces)));
    let smoothed = c3d_model::smooth::smooth_boundary(&placed, &graph.faces, keep, c3d_model::smooth::ITERATIONS);
    let mut points: Vec<Vec3> = used.iter().map(|&v| smoothed[v]).collect();
    resolve_inside(&mut points, body, &model.faces);
    points
}

/// The decoder's latent size (tools/gcvae/gcvae.py's LATENT).
/// The networks' input that picks the topology ([1, 1]: 0 body, 1 skirt).
pub const TOPOLOGY_INPUT: &str = "topology";

/// Runs `model` on `inputs` and, where the model takes one, the topology
/// input ([1, 1]: 1 on the skirt topology).
pub(crate) fn run_on(
    model: &mut Model,
    inputs: &[(&str, &Tensor)],
    skirt: bool,
) -> Result<Vec<(String, Tensor)>, GenerateError> {
    let topology = Tensor::new(vec![1, 1], vec![f32::from(u8::from(skirt))]);
    let mut all = inputs.to_vec();
    if model.input_names().iter().any(|n| n == TOPOLOGY_INPUT) {
        all.push((TOPOLOGY_INPUT, &topology));
    }
    Ok(model.run(&all)?)
}

pub const LATENT: usize = 128;
/// SVAE's condition: β (10), gender, γ (2).
pub const CVAR: usize = 13;
/// DVAE's condition: SVAE's, θ over the clip (4 × 72), then z_s.
pub const DVAE_CVAR: usize = CVAR + crate::dataset::CLIP.len() * 72 + LATENT;

#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    File(#[from] c3d_io::Error),
    #[error(transparent)]
    Human(#[from] human::HumanError),
    #[error("{0}")]
    Input(String),
}

/// The garment code: given, or drawn from N(0, I) with a seed.
#[derive(Clone, Debug)]
pub enum Code {
    Given(Vec<f32>),
    Seed(u64),
}

pub struct Request<'a> {
    /// The decoder (`svae_decoder.onnx`).
    pub model: &'a Path,
    /// DVAE's decoder (`dvae_decoder.onnx`), for a motion's frames.
    pub dynamic: Option<&'a Path>,
    /// ONNX Runtime's library (default: `ORT_DYLIB_PATH`).
    pub library: Option<&'a Path>,
    pub gender: Gender,
    pub shape: &'a [f32],
    pub tightness: [f32; 2],
    pub code: Code,
    /// Decode on the skirt topology (skirts and dresses).
    pub skirt: bool,
    /// A motion and how many of its frames to record.
    pub motion: Option<(MotionRequest<'a>, usize)>,
    /// The garment's file name stem.
    pub name: &'a str,
    pub out: &'a Path,
}

/// What was written.
#[derive(Clone, Debug)]
pub struct Generated {
    pub vertices: usize,
    pub faces: usize,
    pub kept: usize,
    pub graph_vertices: usize,
    pub frames: usize,
    /// Running the decoder ([`generate`]: opening it too).
    pub decode_seconds: f64,
    pub files: Vec<PathBuf>,
}

/// z from `code`. Drawn with rand_distr's standard normal from a seeded
/// StdRng, so the same seed gives the same garment.
fn latent(code: &Code) -> Result<Vec<f32>, GenerateError> {
    match code {
        Code::Given(z) if z.len() == LATENT && z.iter().all(|x| x.is_finite()) => Ok(z.clone()),
        Code::Given(z) => {
            Err(GenerateError::Input(format!("garment code: {} finite values wanted, got {}", LATENT, z.len())))
        }
        Code::Seed(s) => {
            let mut rng = rand::rngs::StdRng::seed_from_u64(*s);
            Ok((0..LATENT).map(|_| rand::Rng::sample(&mut rng, rand_distr::StandardNormal)).collect())
        }
    }
}

fn body_err(e: c3d_core::body::BodyError) -> GenerateError {
    GenerateError::Input(format!("the body model: {e}"))
}

/// `model` at β = `shape`: the shaped (zero-pose) body, and its vertices
/// posed in the rest pose.
fn rest_body(model: &BodyModel, shape: &[f32]) -> Result<(Shaped, c3d_core::body::Posed), GenerateError> {
    let shaped = model.shape(shape).map_err(body_err)?;
    let posed = model.pose_shaped(&shaped, &c3d_core::motion::rest_pose(), Vec3::ZERO).map_err(body_err)?;
    Ok((shaped, posed))
}

/// Each body vertex's linear skinning transform in the rest pose (its
/// 3 × 3 part: skinning is affine per vertex, so the part is the change
/// of the posed vertex, from `base` (the rest pose of `shaped`), as its
/// zero-pose position moves by a unit step).
fn rest_skin(model: &BodyModel, shaped: &Shaped, base: &[Vec3]) -> Result<Vec<Mat3>, GenerateError> {
    let rest = c3d_core::motion::rest_pose();
    let mut cols = Vec::new();
    for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
        let moved = Shaped { vertices: shaped.vertices.iter().map(|p| *p + axis).collect(), joints: shaped.joints };
        let p = model.pose_shaped(&moved, &rest, Vec3::ZERO).map_err(body_err)?.vertices;
        cols.push(p.iter().zip(base).map(|(a, b)| *a - *b).collect::<Vec<Vec3>>());
    }
    Ok((0..base.len()).map(|v| Mat3::from_cols(cols[0][v], cols[1][v], cols[2][v])).collect())
}

/// Runs `req` (see the module), opening its decoders for this one garment.
pub fn generate(req: &Request) -> Result<Generated, GenerateError> {
    let t0 = std::time::Instant::now();
    let mut generator = Generator::open(req.model, req.library)?;
    let opened = t0.elapsed().as_secs_f64();
    let mut g = generator.generate(req)?;
    g.decode_seconds += opened;
    Ok(g)
}

/// An opened decoder: one ONNX Runtime session that makes garment after
/// garment (`c3d model generate --count`), where [`generate`] opens one
/// per garment. A DVAE decoder is opened at the first request that names
/// it, and kept while requests name the same file.
pub struct Generator {
    decoder: Model,
    library: Option<PathBuf>,
    dynamic: Option<(PathBuf, Model)>,
}

impl Generator {
    pub fn open(model: &Path, library: Option<&Path>) -> Result<Generator, GenerateError> {
        Ok(Generator { decoder: Model::open(model, library)?, library: library.map(Path::to_path_buf), dynamic: None })
    }

    /// Runs `req` on this decoder; `req.model` names it in messages and
    /// `generated.json` (`decode_seconds` is the decoders' runs alone).
    pub fn generate(&mut self, req: &Request) -> Result<Generated, GenerateError> {
        let dynamic = match req.dynamic {
            None => None,
            Some(path) => {
                if req.motion.is_none() {
                    return Err(GenerateError::Input(format!(
                        "{}: a DVAE decoder makes a motion's frames: give a motion too",
                        path.display()
                    )));
                }
                if self.dynamic.as_ref().is_none_or(|(p, _)| p != path) {
                    let library = req.library.or(self.library.as_deref());
                    self.dynamic = Some((path.to_path_buf(), Model::open(path, library)?));
                }
                self.dynamic.as_mut().map(|(_, m)| m)
            }
        };
        generate_with(&mut self.decoder, dynamic, req)
    }
}

fn generate_with(decoder: &mut Model, dynamic: Option<&mut Model>, req: &Request) -> Result<Generated, GenerateError> {
    if req.name.is_empty() || !req.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        return Err(GenerateError::Input(format!("--name {:?}: use letters, digits, _ and -", req.name)));
    }
    let model = c3d_io::default_model(req.gender);
    if req.shape.len() > model.num_betas {
        return Err(GenerateError::Input(format!(
            "shape: {} values, but the body model has {} shape coefficients",
            req.shape.len(),
            model.num_betas
        )));
    }
    let z = latent(&req.code)?;
    let mut cvar: Vec<f32> = (0..10).map(|i| req.shape.get(i).copied().unwrap_or(0.0)).collect();
    cvar.push(f32::from(req.gender.code()));
    cvar.extend(req.tightness);
    let graph = if req.skirt { BodyGraph::skirt(model).map_err(GenerateError::Input)? } else { BodyGraph::new(model) };
    let t0 = std::time::Instant::now();
    let out = run_on(
        decoder,
        &[("z", &Tensor::new(vec![1, LATENT], z.clone())), ("cvar", &Tensor::new(vec![1, CVAR], cvar.clone()))],
        req.skirt,
    )?;
    let decode_seconds = t0.elapsed().as_secs_f64();
    let get = |name: &str| out.iter().find(|(n, _)| n == name).map(|(_, t)| t);
    let bad = |why: String| GenerateError::Input(format!("{}: {why}", req.model.display()));
    let (Some(offsets), Some(mask)) = (get("offsets"), get("mask")) else {
        return Err(bad("the model has no outputs named offsets and mask".into()));
    };
    let n = graph.len();
    if offsets.shape != [1, n, 3] || mask.shape != [1, n] {
        return Err(bad(format!(
            "offsets {:?} and mask {:?}, but the body graph has {n} vertices ([1, {n}, 3] and [1, {n}])",
            offsets.shape, mask.shape
        )));
    }
    let (shaped, posed_rest) = rest_body(model, req.shape)?;
    let root = posed_rest.joints[0];
    let rest: Vec<Vec3> = posed_rest.vertices.iter().map(|p| *p - root).collect();
    let keep: Vec<bool> = mask.data.iter().map(|&m| m > 0.5).collect();
    // The kept faces, on the graph vertices they use, renumbered.
    let faces: Vec<[u32; 3]> = graph.faces.iter().filter(|f| f.iter().all(|&v| keep[v as usize])).copied().collect();
    if faces.is_empty() {
        return Err(GenerateError::Input(format!(
            "{}: the mask keeps no face of the body graph ({} of {n} vertices above 0.5)",
            req.model.display(),
            keep.iter().filter(|&&k| k).count()
        )));
    }
    let mut index = vec![u32::MAX; n];
    let mut used = Vec::new();
    for f in &faces {
        for &v in f {
            if index[v as usize] == u32::MAX {
                index[v as usize] = used.len() as u32;
                used.push(v as usize);
            }
        }
    }
    let mesh = TriMesh {
        positions: dress(model, &graph, &rest, &offsets.data, (&keep, &used)),
        faces: faces.iter().map(|f| f.map(|v| index[v as usize])).collect(),
        ..TriMesh::default()
    };
    // Posed frames: each used graph vertex's rest point carried to the
    // zero pose by its body vertex's rest transform, then skinned.
    let mut frames: Vec<(Vec<Vec3>, Vec3, Theta)> = Vec::new();
    let mut decode_seconds = decode_seconds;
    if let (Some((motion, count)), Some(dvae)) = (&req.motion, dynamic) {
        let motion = human::load_motion(motion)?;
        let path = req.dynamic.expect("a DVAE decoder was opened for it");
        for f in 0..(*count).min(motion.poses.len()) {
            let posed = model
                .pose_shaped(&shaped, &motion.poses[f], motion.trans[f])
                .map_err(|e| GenerateError::Input(format!("the motion, frame {f}: {e}")))?;
            let root = posed.joints[0];
            let body: Vec<Vec3> = posed.vertices.iter().map(|p| *p - root).collect();
            let mut cond = cvar.clone();
            for back in crate::dataset::CLIP {
                cond.extend(motion.poses[f.saturating_sub(back)].iter().flat_map(|t| t.to_array()));
            }
            cond.extend(&z);
            let t0 = std::time::Instant::now();
            let out = run_on(
                dvae,
                &[
                    ("z", &Tensor::new(vec![1, LATENT], vec![0.0; LATENT])),
                    ("cvar", &Tensor::new(vec![1, DVAE_CVAR], cond)),
                ],
                req.skirt,
            )?;
            decode_seconds += t0.elapsed().as_secs_f64();
            let Some((_, offsets)) = out.iter().find(|(name, _)| name == "offsets") else {
                return Err(GenerateError::Input(format!("{}: the model has no output named offsets", path.display())));
            };
            if offsets.shape != [1, n, 3] {
                return Err(GenerateError::Input(format!(
                    "{}: offsets {:?}, but the body graph has {n} vertices ([1, {n}, 3])",
                    path.display(),
                    offsets.shape
                )));
            }
            frames.push((dress(model, &graph, &body, &offsets.data, (&keep, &used)), root, motion.poses[f]));
        }
    } else if let Some((motion, count)) = &req.motion {
        let motion = human::load_motion(motion)?;
        let skin = rest_skin(model, &shaped, &posed_rest.vertices)?;
        let mut zero = shaped.clone();
        for (k, &g) in used.iter().enumerate() {
            let v = graph.vertices[g] as usize;
            let delta = mesh.positions[k] - rest[v];
            zero.vertices[v] = shaped.vertices[v] + skin[v].inverse() * delta;
        }
        for f in 0..(*count).min(motion.poses.len()) {
            let posed = model
                .pose_shaped(&zero, &motion.poses[f], motion.trans[f])
                .map_err(|e| GenerateError::Input(format!("the motion, frame {f}: {e}")))?;
            let root = posed.joints[0];
            let mut pts: Vec<Vec3> = used.iter().map(|&g| posed.vertices[graph.vertices[g] as usize] - root).collect();
            // Skinning folds the garment with the body at the joints: the
            // body there, without the garment's offsets, clears it.
            let body = model
                .pose_shaped(&shaped, &motion.poses[f], motion.trans[f])
                .map_err(|e| GenerateError::Input(format!("the motion, frame {f}: {e}")))?;
            let at_root: Vec<Vec3> = body.vertices.iter().map(|p| *p - body.joints[0]).collect();
            resolve_inside(&mut pts, &at_root, &model.faces);
            frames.push((pts, root, motion.poses[f]));
        }
    }
    let record = serde_json::json!({
        "model": req.model.display().to_string(),
        "dynamic": req.dynamic.map(|p| p.display().to_string()),
        "frames_from": match (req.dynamic, frames.is_empty()) {
            (_, true) => serde_json::Value::Null,
            (Some(_), false) => "DVAE: offsets decoded per frame on the posed body, z_d = 0".into(),
            (None, false) => "skinning: each vertex follows its body vertex".into(),
        },
        "gender": req.gender.name(),
        "shape": req.shape,
        "tightness": req.tightness,
        "z": z,
        "cvar": cvar,
        "topology": if req.skirt { "skirt" } else { "body" },
        "mask_threshold": 0.5,
        "smoothing_iterations": c3d_model::smooth::ITERATIONS,
        "frames": frames.len(),
        "conventions": "The OBJ is the garment on the rest body of shape (rest pose), relative to its root joint; \
            the .pc16 and info.mat follow a dataset sample's (world = Rz(zrot) (pc16[f] + trans[:, f]), zrot 0).",
    });
    let name = req.name;
    let mut files =
        vec![req.out.join(format!("{name}.obj")), req.out.join("generated.json"), req.out.join("preview.png")];
    if !frames.is_empty() {
        files.push(req.out.join(format!("{name}.pc16")));
        files.push(req.out.join("info.mat"));
    }
    c3d_io::atomic::write_dir(req.out, None, c3d_io::atomic::Existing::RefuseUnlessEmpty, |dir| {
        c3d_io::write_obj(dir.join(format!("{name}.obj")), &mesh)?;
        let text = serde_json::to_string_pretty(&record).expect("json") + "\n";
        std::fs::write(dir.join("generated.json"), text)
            .map_err(|e| c3d_io::Error::new(dir.join("generated.json"), e))?;
        let image = crate::outfit::preview(&model.faces, &rest, &[(&mesh, crate::outfit::PALETTE[0])]);
        c3d_io::preview::write_png(dir.join("preview.png"), &image)?;
        if !frames.is_empty() {
            let data: Vec<Vec3> = frames.iter().flat_map(|f| f.0.iter().copied()).collect();
            let cache = c3d_io::PointCache::from_frames(mesh.positions.len(), data)
                .map_err(|e| c3d_io::Error::new(dir.join(format!("{name}.pc16")), e))?;
            cache.write(dir.join(format!("{name}.pc16")))?;
            let poses: Vec<Theta> = frames.iter().map(|f| f.2).collect();
            let roots: Vec<Vec3> = frames.iter().map(|f| f.1).collect();
            let texture = c3d_garment::outfit::Texture::Color([0.6, 0.6, 0.6]);
            let vars = crate::dataset::info_vars(&crate::dataset::InfoVars {
                shape: req.shape,
                gender: req.gender,
                zrot: 0.0,
                tightness: req.tightness,
                garments: vec![(name.to_string(), "generated", &texture)],
                poses: &poses,
                roots: &roots,
                body_world: body_world(model, req.shape, &poses, &roots)?,
            });
            c3d_io::mat::write_mat(dir.join("info.mat"), &vars)?;
        }
        Ok::<(), GenerateError>(())
    })?;
    Ok(Generated {
        vertices: mesh.positions.len(),
        faces: mesh.faces.len(),
        kept: keep.iter().filter(|&&k| k).count(),
        graph_vertices: n,
        frames: frames.len(),
        decode_seconds,
        files,
    })
}

/// The body's vertices in world space on every frame (for the camera).
fn body_world(model: &BodyModel, shape: &[f32], poses: &[Theta], roots: &[Vec3]) -> Result<Vec<Vec3>, c3d_io::Error> {
    let mut out = Vec::new();
    for (theta, root) in poses.iter().zip(roots) {
        let posed = model
            .pose(shape, theta, Vec3::ZERO)
            .map_err(|e| c3d_io::Error::new(Path::new("info.mat"), c3d_io::ErrorKind::Format(e.to_string())))?;
        let r0 = posed.joints[0];
        out.extend(posed.vertices.iter().map(|p| *p - r0 + *root));
    }
    Ok(out)
}
