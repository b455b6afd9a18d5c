//! `c3d model export-data`: a dataset's garments registered onto the body
//! graph (`c3d_model::register`) as the GCVAE's training arrays, one `.npz`
//! that numpy reads.
//!
//! Each garment of each sample gives one **static** row: its rest OBJ
//! registered on the rest body it was fitted to (shape + tightness, rest
//! pose, relative to the root joint: the OBJ's frame). Every `every`-th
//! recorded frame gives one **dynamic** row: that PC16 frame registered on
//! the body posed by info.mat's θ of that frame (shape β, relative to the
//! root joint: the PC16's frame). In a `dataset generate --static`
//! dataset, the frame rows (`--every 1`) are the outfits draped in the rest
//! pose after the shape transition: the paper's SVAE data, which
//! `tools/gcvae/train.py` takes from them.
//!
//! Skirts and dresses register on the skirt topology
//! ([`BodyGraph::skirt`]: the inner legs joined), the rest on the body's;
//! `topology` says which, per static row. A skirt's frames take the graph
//! points its rest registration found ([`Registration::follow`]), as the
//! paper registers once per sequence: matching against a posed body with
//! its legs smoothed together would misbehave.

use super::*;
use c3d_core::{BodyModel, TriMesh};
use c3d_model::register::{register, skirt_like, BodyGraph, Registration};

/// Levels of the pooling hierarchy written (the graph and five coarser
/// ones, the last one node per segment: the paper's six).
pub const POOL_LEVELS: usize = 6;

/// The garment codes of the `garment` arrays.
pub const GARMENT_TYPES: [&str; 6] = ["Tshirt", "Top", "Trousers", "Skirt", "Jumpsuit", "Dress"];

/// What an export wrote, and the registration's own error by garment type:
/// (rows, mean over the rows of each row's mean, and of its 95th
/// percentile, m), for the static and the dynamic rows.
#[derive(Clone, Debug, Default)]
pub struct Exported {
    pub samples: usize,
    pub static_rows: usize,
    pub dynamic_rows: usize,
    pub graph_vertices: usize,
    pub errors: BTreeMap<String, (usize, f32, f32)>,
    pub frame_errors: BTreeMap<String, (usize, f32, f32)>,
}

fn tally(
    into: &mut BTreeMap<String, (usize, f32, f32)>,
    name: &str,
    e: Option<c3d_model::register::RegistrationError>,
) -> f32 {
    let (mean, p95) = e.map_or((f32::NAN, f32::NAN), |e| (e.mean, e.p95));
    let entry = into.entry(name.to_string()).or_default();
    *entry = (entry.0 + 1, entry.1 + mean, entry.2 + p95);
    mean
}

/// The frames of a dynamic row's pose clip, counted back from the row's
/// own (clamped at the motion's first): four frames 3 apart, a 12-frame
/// clip, as the paper's DVAE is conditioned (Tab. 4).
pub const CLIP: [usize; 4] = [9, 6, 3, 0];

/// Registered rows: per row the graph's offsets (x, y, z per vertex), mask
/// and body positions, flat.
#[derive(Clone, Debug, Default)]
pub struct Rows {
    pub offsets: Vec<f32>,
    pub mask: Vec<u8>,
    pub body: Vec<f32>,
    pub count: usize,
}

/// A dataset registered onto the body graph, in memory: what
/// [`export_training`] writes, and what `c3d model eval` measures.
pub struct Registered {
    pub graph: BodyGraph,
    /// The skirt topology: the same vertices, the inner legs joined.
    pub skirt: BodyGraph,
    /// Per static row: 1 where it registered on the skirt topology.
    pub topology: Vec<i32>,
    /// One static row per garment of each sample.
    pub rows: Rows,
    /// Per static row: β (10), gender code, γ (2), garment code
    /// ([`GARMENT_TYPES`]), split (1 = test), sample index, registration
    /// error (mm).
    pub shape: Vec<f32>,
    pub gender: Vec<i32>,
    pub tightness: Vec<f32>,
    pub garment: Vec<i32>,
    pub split: Vec<i32>,
    pub sample: Vec<i32>,
    pub error_mm: Vec<f32>,
    /// The dynamic rows, and per row θ (72), θ of the frames [`CLIP`]
    /// before it (4 × 72, DVAE's condition), its static row, its frame and
    /// its registration error (mm).
    pub frames: Rows,
    pub frame_pose: Vec<f32>,
    pub frame_clip_pose: Vec<f32>,
    pub frame_static: Vec<i32>,
    pub frame_index: Vec<i32>,
    pub frame_error_mm: Vec<f32>,
    /// The body models read, by gender code.
    pub models: BTreeMap<u8, BodyModel>,
    /// Each sample's folder, by the `sample` index.
    pub paths: Vec<std::path::PathBuf>,
    pub exported: Exported,
}

impl Rows {
    fn push(&mut self, reg: &Registration, graph_body: &[Vec3]) {
        self.offsets.extend(reg.offsets.iter().flat_map(|o| o.to_array()));
        self.mask.extend(reg.mask.iter().map(|&m| m as u8));
        self.body.extend(graph_body.iter().flat_map(|p| p.to_array()));
        self.count += 1;
    }
}

/// `model`'s vertices at `betas` and `theta`, relative to the root joint.
fn at_root(model: &BodyModel, betas: &[f32], theta: &Theta, path: &Path) -> Result<Vec<Vec3>, DatasetError> {
    let posed = model
        .pose(betas, theta, Vec3::ZERO)
        .map_err(|e| DatasetError::File(c3d_io::Error::new(path, c3d_io::ErrorKind::Format(e.to_string()))))?;
    let r = posed.joints[0];
    Ok(posed.vertices.iter().map(|p| *p - r).collect())
}

/// Registers every garment of the dataset in `dir` (see the module).
/// `every` ≥ 1 picks the dynamic frames; 0 registers none.
pub fn register_dataset(dir: &Path, every: usize) -> Result<Registered, DatasetError> {
    let (rec, _) = report::read_record(dir)?;
    let mut models: BTreeMap<u8, BodyModel> = BTreeMap::new();
    let mut graph: Option<(BodyGraph, BodyGraph)> = None;
    let mut topology = Vec::new();
    let (mut stat, mut dynamic) = (Rows::default(), Rows::default());
    let (mut shape, mut gender, mut tightness, mut garment, mut split, mut sample_of, mut error_mm) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut frame_pose, mut frame_static, mut frame_index, mut frame_error_mm) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut frame_clip_pose = Vec::new();
    let mut done = Exported::default();
    let samples = samples_of(dir)?;
    if samples.is_empty() {
        return Err(DatasetError::Input(format!("{}: no samples under train/ or test/", dir.display())));
    }
    for (k, (sp, _, path)) in samples.iter().enumerate() {
        let info = crate::export::read_info(path)?;
        let model = match models.entry(info.gender.code()) {
            std::collections::btree_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::btree_map::Entry::Vacant(e) => e.insert(match &rec.plan.body_models {
                Some(m) => c3d_io::read_body_model(m.path(info.gender))?,
                None => c3d_io::default_model(info.gender).clone(),
            }),
        };
        if graph.is_none() {
            let skirt = BodyGraph::skirt(model).map_err(|e| DatasetError::Input(format!("{}: {e}", path.display())))?;
            graph = Some((BodyGraph::new(model), skirt));
        }
        let (body_graph, skirt_graph) = graph.as_ref().expect("built above");
        if body_graph.vertices.last().is_some_and(|&v| v as usize >= model.vertex_count()) {
            return Err(DatasetError::Input(format!(
                "{}: the female and male body models differ in vertex count",
                path.display()
            )));
        }
        let mat = path.join("info.mat");
        let garment_shape = c3d_garment::garment_betas(&info.shape, info.tightness, model.size_betas_grow());
        let rest = at_root(model, &garment_shape, &c3d_core::motion::rest_pose(), &mat)?;
        let rest_graph = body_graph.positions(&rest);
        let posed: Vec<(usize, Vec<Vec3>)> = match every {
            0 => Vec::new(),
            n => (0..info.poses.len())
                .step_by(n)
                .map(|f| Ok((f, at_root(model, &info.shape, &info.poses[f], &mat)?)))
                .collect::<Result<_, DatasetError>>()?,
        };
        for (name, _) in &info.outfit {
            let Some(code) = GARMENT_TYPES.iter().position(|t| t == name) else {
                return Err(DatasetError::Input(format!("{}: unknown garment {name:?} in info.mat", mat.display())));
            };
            let obj = c3d_io::read_obj(path.join(format!("{name}.obj")))?;
            let skirt = skirt_like(name);
            let g = if skirt { skirt_graph } else { body_graph };
            let reg = register(&rest, g, &obj);
            topology.push(skirt as i32);
            let mean = tally(&mut done.errors, name, reg.error(&rest, g, &obj));
            let row = stat.count as i32;
            stat.push(&reg, &rest_graph);
            shape.extend((0..10).map(|i| info.shape.get(i).copied().unwrap_or(0.0)));
            gender.push(info.gender.code() as i32);
            tightness.extend(info.tightness);
            garment.push(code as i32);
            split.push((sp == "test") as i32);
            sample_of.push(k as i32);
            error_mm.push(mean * 1e3);
            if posed.is_empty() {
                continue;
            }
            let cache = crate::export::read_cache(path, name, obj.positions.len(), info.poses.len())?;
            let frames: Vec<&[Vec3]> = cache.frames().collect();
            for (f, body) in &posed {
                let mesh = TriMesh { positions: frames[*f].to_vec(), faces: obj.faces.clone(), ..TriMesh::default() };
                let reg = if skirt { reg.follow(body, g, &mesh) } else { register(body, g, &mesh) };
                frame_error_mm.push(1e3 * tally(&mut done.frame_errors, name, reg.error(body, g, &mesh)));
                dynamic.push(&reg, &g.positions(body));
                frame_pose.extend(info.poses[*f].iter().flat_map(|t| t.to_array()));
                for back in CLIP {
                    frame_clip_pose.extend(info.poses[f.saturating_sub(back)].iter().flat_map(|t| t.to_array()));
                }
                frame_static.push(row);
                frame_index.push(*f as i32);
            }
        }
        done.samples += 1;
    }
    let (graph, skirt) = graph.expect("a sample was read");
    for e in done.errors.values_mut().chain(done.frame_errors.values_mut()) {
        *e = (e.0, e.1 / e.0 as f32, e.2 / e.0 as f32);
    }
    let exported =
        Exported { static_rows: stat.count, dynamic_rows: dynamic.count, graph_vertices: graph.len(), ..done };
    Ok(Registered {
        graph,
        skirt,
        topology,
        rows: stat,
        shape,
        gender,
        tightness,
        garment,
        split,
        sample: sample_of,
        error_mm,
        frames: dynamic,
        frame_pose,
        frame_clip_pose,
        frame_static,
        frame_index,
        frame_error_mm,
        models,
        paths: samples.iter().map(|(_, _, p)| p.clone()).collect(),
        exported,
    })
}

/// Registers every garment of the dataset in `dir` and writes the arrays
/// to `out` (see the module, and `c3d model export-data --help` for the
/// arrays). `every` ≥ 1 picks the dynamic frames; 0 writes none.
pub fn export_training(dir: &Path, out: &Path, every: usize) -> Result<Exported, DatasetError> {
    let r = register_dataset(dir, every)?;
    let (g, stat, dynamic) = (&r.graph, &r.rows, &r.frames);
    let (n, s, d) = (g.len(), stat.count, dynamic.count);
    // The pooling hierarchy, on the first sample's body model at its mean
    // shape (segments are the model's parts; both genders share them).
    let model = r.models.values().next().expect("a sample was read");
    let mean = model
        .pose(&[], &c3d_core::motion::rest_pose(), Vec3::ZERO)
        .map_err(|e| DatasetError::Input(format!("the body model: {e}")))?;
    let segment = c3d_model::pool::segments(model, g, &mean.vertices, mean.joints[0]);
    let h = c3d_model::pool::hierarchy(&g.positions(&mean.vertices), &g.faces, &segment, POOL_LEVELS);
    // The skirt topology's edges at every level, through the same pooling.
    let skirt_edges = h.carry_edges(&c3d_model::pool::mesh_edges(&r.skirt.faces));
    let segment: Vec<i32> = segment.iter().map(|&x| x as i32).collect();
    let mut levels: Vec<(String, Vec<usize>, Vec<i32>)> = Vec::new();
    for (l, level) in h.levels.iter().enumerate() {
        let edges = level.edges.iter().flatten().map(|&v| v as i32).collect();
        levels.push((format!("level{l}_edges"), vec![level.edges.len(), 2], edges));
        let skirt: Vec<i32> = skirt_edges[l].iter().flatten().map(|&v| v as i32).collect();
        levels.push((format!("level{l}_skirt_edges"), vec![skirt_edges[l].len(), 2], skirt));
        levels.push((
            format!("level{l}_segment"),
            vec![level.segment.len()],
            level.segment.iter().map(|&x| x as i32).collect(),
        ));
        if l + 1 < h.levels.len() {
            let (rows, width, table) = h.pool_table(l);
            levels.push((format!("level{l}_pool"), vec![rows, width], table.iter().map(|&x| x as i32).collect()));
            levels.push((
                format!("level{l}_unpool"),
                vec![h.parent[l].len()],
                h.parent[l].iter().map(|&x| x as i32).collect(),
            ));
        }
    }
    let graph_vertices: Vec<i32> = g.vertices.iter().map(|&v| v as i32).collect();
    let graph_faces: Vec<i32> = g.faces.iter().flatten().map(|&v| v as i32).collect();
    let skirt_faces: Vec<i32> = r.skirt.faces.iter().flatten().map(|&v| v as i32).collect();
    use c3d_io::npz::Values::{F32, I32, U8};
    let mut arrays = vec![
        ("graph_vertices", vec![n], I32(&graph_vertices)),
        ("graph_faces", vec![g.faces.len(), 3], I32(&graph_faces)),
        ("skirt_faces", vec![r.skirt.faces.len(), 3], I32(&skirt_faces)),
        ("topology", vec![s], I32(&r.topology)),
        ("offsets", vec![s, n, 3], F32(&stat.offsets)),
        ("mask", vec![s, n], U8(&stat.mask)),
        ("body", vec![s, n, 3], F32(&stat.body)),
        ("shape", vec![s, 10], F32(&r.shape)),
        ("gender", vec![s], I32(&r.gender)),
        ("tightness", vec![s, 2], F32(&r.tightness)),
        ("garment", vec![s], I32(&r.garment)),
        ("split", vec![s], I32(&r.split)),
        ("sample", vec![s], I32(&r.sample)),
        ("registration_error_mm", vec![s], F32(&r.error_mm)),
        ("frame_offsets", vec![d, n, 3], F32(&dynamic.offsets)),
        ("frame_mask", vec![d, n], U8(&dynamic.mask)),
        ("frame_body", vec![d, n, 3], F32(&dynamic.body)),
        ("frame_pose", vec![d, 72], F32(&r.frame_pose)),
        ("frame_clip_pose", vec![d, CLIP.len(), 72], F32(&r.frame_clip_pose)),
        ("frame_static", vec![d], I32(&r.frame_static)),
        ("frame_index", vec![d], I32(&r.frame_index)),
        ("frame_registration_error_mm", vec![d], F32(&r.frame_error_mm)),
        ("segment", vec![n], I32(&segment)),
    ];
    arrays.extend(levels.iter().map(|(name, shape, v)| (name.as_str(), shape.clone(), I32(v))));
    c3d_io::npz::write_npz(out, &arrays)?;
    Ok(r.exported.clone())
}
