//! The cloth solver: implicit Euler for the springs, position-level contact.
//!
//! **One substep** is declared once, here, and run by both executors (GPU
//! and CPU twin): predict (which first finalizes the previous substep's
//! velocities) → the springs by one linearised implicit Euler step solved
//! with block-Jacobi preconditioned conjugate gradients (shaders/implicit.wgsl)
//! (stretch, sewing and bending hinges) → the strain limit's first Jacobi
//! passes (shaders/limit.wgsl) → its last pass, soft pins, and body and
//! cloth contact (shaders/collide.wgsl); a frame ends with
//! finalize. The CPU prepares data once per frame only (body positions at the
//! frame's start and end, and each cloth vertex's candidate triangles);
//! every substep of a frame is encoded into one GPU submission.
//!
//! Why implicit Euler with CG (Baraff & Witkin 1998, as Blender's cloth,
//! whose data CLOTH3D is): fabric is stiff (stress waves at 70–115 m/s,
//! about 100 rows of a 1 cm mesh per frame), so a solver that only reaches
//! a vertex's neighbours per sweep (XPBD's Gauss–Seidel, Vertex Block
//! Descent; both tried, see ARCHITECTURE.md) leaves long spans stretched
//! far beyond what the material says. CG reaches the whole garment in
//! every iteration, and because the system's right side vanishes at an
//! equilibrium, a cloth at rest stays at its true equilibrium however few
//! iterations run. Dot products are summed per workgroup in a fixed order
//! and never with atomics, so a rerun on the same device is bit-identical.

use c3d_core::glam::{Vec3, Vec4, Vec4Swizzles};
use wgpu::util::DeviceExt;

use crate::cloth::{Cloth, Constraint, Hinge};
use crate::cpu;
use crate::device::{DeviceError, Gpu};
use crate::fabric::Fabric;
use crate::proximity::{BodyBvh, NONE};
use crate::shaders;

/// Uniforms of one substep. Keep in sync with `StepParams` in shaders/shared/step_params.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct StepParams {
    pub gravity: [f32; 3],
    pub dt: f32,
    pub drag: f32,
    pub damping: f32,
    pub margin: f32,
    pub friction: f32,
    pub alpha: f32,
    pub count: u32,
    pub body_tris: u32,
    pub substeps: u32,
    /// [`FINALIZE_FIRST`] or 0.
    pub flags: u32,
    pub body_vertices: u32,
    pub layer_gap: f32,
    pub cloth_faces: u32,
    /// [`Config::max_stretch`]; 0 = no strain limit.
    pub max_stretch: f32,
    pub pad0: u32,
    pub pad1: u32,
    pub pad2: u32,
}

/// Bit 31 of a self-contact candidate: the vertex stays behind the triangle
/// (against its winding's normal). Also in shaders/collide.wgsl.
pub const SELF_BACK: u32 = 1 << 31;

fn ring_offsets(offsets: &[u32], i: usize) -> std::ops::Range<usize> {
    offsets[i] as usize..offsets[i + 1] as usize
}

/// The cloth's triangles for collide.wgsl: the three corners, and in the
/// fourth word bit k set where the edge from corner k to corner k + 1 is
/// open (a boundary: a hem, a cuff, a waistband), which the layering contact
/// needs to tell a vertex beside an inner garment from one under it.
fn faces_with_open_edges(faces: &[[u32; 3]]) -> Vec<[u32; 4]> {
    let key = |a: u32, b: u32| (a.min(b), a.max(b));
    let mut count: std::collections::HashMap<(u32, u32), u32> = Default::default();
    for f in faces {
        for k in 0..3 {
            *count.entry(key(f[k], f[(k + 1) % 3])).or_default() += 1;
        }
    }
    faces
        .iter()
        .map(|f| {
            let open = (0..3).filter(|&k| count[&key(f[k], f[(k + 1) % 3])] == 1).fold(0, |m, k| m | (1 << k));
            [f[0], f[1], f[2], open]
        })
        .collect()
}

/// Per vertex, the sorted faces within its two-ring (faces that touch it or
/// a neighbour), which self-contact ignores: they are the cloth's own
/// smooth surface around it. CSR: vertex i's are `faces[offsets[i]..offsets[i + 1]]`.
fn two_rings(n: usize, faces: &[[u32; 3]]) -> (Vec<u32>, Vec<u32>) {
    let mut vf: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (t, f) in faces.iter().enumerate() {
        for &v in f {
            vf[v as usize].push(t as u32);
        }
    }
    let mut offsets = vec![0u32];
    let mut out = Vec::new();
    for v in 0..n {
        let mut ring: Vec<u32> = Vec::new();
        for &t in &vf[v] {
            for &u in &faces[t as usize] {
                ring.extend(&vf[u as usize]);
            }
        }
        ring.sort_unstable();
        ring.dedup();
        out.extend(ring);
        offsets.push(out.len() as u32);
    }
    (offsets, out)
}

/// `StepParams::flags`: predict first finalizes the previous substep.
pub const FINALIZE_FIRST: u32 = 1;

/// Uniforms of one conjugate-gradient iteration. Keep in sync with
/// `CgParams` in shaders/implicit.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct CgParams {
    pub iter: u32,
    /// Workgroups over the vertices (partial sums per dot product).
    pub groups: u32,
    pub tolerance: f32,
    pub pad: u32,
}

/// Solver settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    /// m/s², Z up.
    pub gravity: Vec3,
    /// Frame length, s (1/30 for CLOTH3D).
    pub frame_dt: f32,
    /// Substeps per frame (one implicit solve and one contact pass each). 30
    /// at 30 fps is 900 per second (CLOTH3D ran Blender at 420–600): contact
    /// is resolved once per substep, and on a walking body fewer substeps
    /// let the cloth sink into fast limbs (10 substeps: twice the t-shirt's
    /// mean strain).
    pub substeps: u32,
    /// Cloth–body distance kept, m (2 mm, as the paper).
    pub margin: f32,
    /// Distance an outer garment keeps from the garment inside it, and a
    /// garment from its own other parts, m.
    pub layer_gap: f32,
    /// A garment's contact with itself. Off by default: its per-frame
    /// candidate search over the cloth's own triangles costs more than the
    /// whole solve on a 20k-vertex garment (239 s of proximity against 7 s
    /// for the body over 330 frames on this 2-core machine).
    pub self_contact: bool,
    /// Conjugate-gradient iterations encoded per substep (the cap; see
    /// shaders/implicit.wgsl), and the relative tolerance on the
    /// preconditioned residual after which the rest change nothing. Each
    /// iteration is two passes over the cloth. An equilibrium is exact at
    /// any count (the solve starts from the last substep's motion), but
    /// transients settle slower with fewer: after 1.5 s a 1 m cotton sheet's
    /// top strain is 1.15× the material's at 8 iterations, 3.5× at 4.
    pub cg_iterations: u32,
    pub cg_tolerance: f32,
    /// The strain limit (Provot 1995): at the end of every substep, before
    /// contact, a stretch edge longer than (1 + this) × its rest length is
    /// shortened to it, its ends moved by their inverse masses (Jacobi
    /// passes, each vertex averaging its over-long edges' corrections;
    /// `strain_limit_passes` of them). 0 turns
    /// it off. The springs alone let a loose silk leg, flung at 3 m/s round a
    /// running knee, stretch one vertex's edges to 4.5 × their rest, which
    /// then cut 13 mm deep across the leg; real CLOTH3D garments' p99.9
    /// strain is 26–34 % (formats.md), so 50 % leaves the cloth's own
    /// stretch alone and bounds only such events.
    pub max_stretch: f32,
    /// Jacobi passes of the strain limit per substep (the last one in
    /// collide.wgsl, the others in limit.wgsl; at least 1). With one, a
    /// silk sleeve's hem that a running arm shoved 8 mm a substep reached
    /// 5.3 × its rest length for a frame (the t-shirt on `run` in
    /// `every_garment_type_on_five_motions_at_the_defaults`); with three, 1.9 ×.
    pub strain_limit_passes: u32,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            gravity: Vec3::new(0.0, 0.0, -9.81),
            frame_dt: 1.0 / 30.0,
            substeps: 30,
            margin: 0.002,
            layer_gap: 0.002,
            self_contact: false,
            cg_iterations: 8,
            cg_tolerance: 1e-2,
            max_stretch: 0.5,
            strain_limit_passes: 3,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("frame {frame}: the simulation became unstable ({what})")]
    Unstable { frame: usize, what: String },
    #[error("the body has {got} vertices, expected {expected}")]
    BodyMismatch { got: usize, expected: usize },
    #[error(transparent)]
    Device(#[from] DeviceError),
}

/// How far each substep runs: every stage (the solver), or, to compare one
/// kernel of the GPU with its CPU twin, only up to a stage; then the
/// substep's `work` positions become its result and the frame ends without
/// finalize.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stages {
    Predict,
    /// Predict and the implicit solve of the springs.
    Solve,
    Collide,
    All,
}

/// Which executor runs the substeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    Gpu,
    Cpu,
}

/// Per-frame quality figures (paper's checks and ours), for the whole
/// cloth and per garment. Penetration is the independent measure
/// ([`crate::measure`]: the winding number of the whole posed body), never
/// the solver's own contact candidates.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct FrameQuality {
    /// Cloth vertices inside the body at the frame's end.
    pub inside_body: usize,
    /// Deepest such vertex (distance to the body surface), m.
    pub deepest_inside: f32,
    /// Outer-garment vertices behind the garment inside them (within 1 cm
    /// of its surface, so that a vertex past the inner garment's edge does
    /// not count).
    pub inside_inner: usize,
    /// Edge strain |l − L|/L over the stretch edges the solver moves: the
    /// largest, the mean, the 99th and 99.9th percentiles, and how many
    /// edges are stretched more than 50 %.
    pub max_strain: f32,
    pub mean_strain: f32,
    pub p99_strain: f32,
    pub p999_strain: f32,
    pub edges_over_half: usize,
    /// Stretch edges that span a limb: one end inside the body and the edge
    /// longer than 3× its rest length.
    pub spanning_edges: usize,
    /// The fastest cloth vertex over the frame, m/s: its move over the
    /// frame by the frame time, as the body's is measured, so what the
    /// recorded frames show. (The last substep's velocity, used before,
    /// reached 24 m/s on a loose top's hem that struck the back, which the
    /// recorded frames showed moving at 3 m/s.)
    pub max_speed: f32,
    /// The fastest body vertex over the frame, m/s (what `max_speed` is
    /// compared with to find a velocity spike).
    pub body_max_speed: f32,
    /// Kinetic energy, J.
    pub kinetic_energy: f32,
    /// The same figures per garment, inner to outer ([`Cloth::parts`]).
    pub garments: Vec<GarmentQuality>,
}

/// One garment's share of a [`FrameQuality`].
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct GarmentQuality {
    pub inside_body: usize,
    pub deepest_inside: f32,
    pub max_strain: f32,
    pub mean_strain: f32,
    pub p99_strain: f32,
    pub p999_strain: f32,
    pub edges_over_half: usize,
    pub spanning_edges: usize,
    pub max_speed: f32,
}

/// Mean, 99th and 99.9th percentile and largest of `strains` (sorted in
/// place; NaN counts as infinite).
fn strain_stats(strains: &mut [f32]) -> (f32, f32, f32, f32) {
    for s in strains.iter_mut() {
        if s.is_nan() {
            *s = f32::INFINITY;
        }
    }
    let sum: f64 = strains.iter().map(|&e| f64::from(e)).sum();
    let mean = (sum / strains.len().max(1) as f64) as f32;
    strains.sort_unstable_by(f32::total_cmp);
    let pct = |p: f64| strains.get(((strains.len() as f64 - 1.0) * p).round() as usize).copied().unwrap_or(0.0);
    (mean, pct(0.99), pct(0.999), pct(1.0))
}

struct GpuState {
    /// Settled positions (after collision); `work` holds a substep's
    /// predicted and constrained positions.
    pos: wgpu::Buffer,
    work: wgpu::Buffer,
    vel: wgpu::Buffer,
    body_from: wgpu::Buffer,
    body_to: wgpu::Buffer,
    candidates: wgpu::Buffer,
    layer_candidates: wgpu::Buffer,
    self_candidates: wgpu::Buffer,
    attach: wgpu::Buffer,
    vertex_normals: wgpu::Buffer,
    edge_normals: wgpu::Buffer,
    params: wgpu::Buffer,
    predict: (wgpu::ComputePipeline, wgpu::BindGroup),
    /// limit.wgsl, from `work` into `limited` and back; collide.wgsl,
    /// reading `work` or (after an odd number of limit passes) `limited`.
    limit: (wgpu::ComputePipeline, Vec<wgpu::BindGroup>),
    collide: (wgpu::ComputePipeline, Vec<wgpu::BindGroup>),
    finalize: (wgpu::ComputePipeline, wgpu::BindGroup),
    /// implicit.wgsl's entry points, in order: init, product, update; each
    /// with the bind groups of even and odd iterations (the two direction
    /// buffers swap roles).
    implicit: [(wgpu::ComputePipeline, Vec<wgpu::BindGroup>); 5],
    /// Workgroups over the bending hinges.
    hinge_groups: u32,
    stride: u64,
}

struct CpuState {
    prev: Vec<Vec4>,
    work: Vec<Vec4>,
    body_from: Vec<Vec4>,
    body_to: Vec<Vec4>,
    body_now: Vec<Vec4>,
    candidates: Vec<[u32; 4]>,
    layer_candidates: Vec<[u32; 4]>,
    self_candidates: Vec<[u32; 4]>,
    vertex_normals: Vec<Vec4>,
    edge_normals: Vec<Vec4>,
    /// The strain limit's other buffer (`work` and it alternate).
    limited: Vec<Vec4>,
    cg: cpu::implicit::CgState,
}

enum Exec<'g> {
    Gpu(&'g Gpu, Box<GpuState>),
    Cpu(Box<CpuState>),
}

/// A cloth being simulated, on either backend.
pub struct Solver<'g> {
    pub cloth: Cloth,
    pub fabric: Fabric,
    pub config: Config,
    body_faces: Vec<[u32; 3]>,
    body_vertices: usize,
    tris: Vec<[u32; 4]>,
    /// The face across each body triangle's edges (for pseudo-normals).
    body_adjacent: Vec<[u32; 3]>,
    /// Each body triangle's part ([`Solver::set_body_parts`]).
    body_parts: Option<Vec<u32>>,
    /// Body attachments as the kernels read them: (u, v) on the plane of
    /// body triangle w and the height above it (w = -1: none; see
    /// shaders/shared/attach.wgsl); converted from [`Cloth::attach`]'s
    /// world offsets on the first frame's body (`attach_local`).
    attach: Vec<Vec4>,
    attach_local: bool,
    /// Positions (w = inverse mass) and velocities after the last frame.
    pos: Vec<Vec4>,
    vel: Vec<Vec4>,
    exec: Exec<'g>,
    frame: usize,
    /// Wall time spent in per-frame proximity queries, s.
    pub prox_seconds: f64,
    /// Frames solved a second time because contacts went stale
    /// ([`Solver::step_frame`]).
    pub resolved_frames: usize,
    /// The body at the last frame's end, for the quality report's
    /// independent penetration measure, and its fastest vertex over that
    /// frame, m/s.
    body_end: Vec<Vec3>,
    body_max_speed: f32,
    /// The cloth at this (or the last) frame's start: where the frame's
    /// proximity queries look from, and the quality report's speed over
    /// the frame.
    frame_start: Vec<Vec3>,
    /// Each vertex's candidate triangles found this frame (seeds the next
    /// frame's search).
    candidates: Vec<[u32; crate::proximity::CANDIDATES]>,
    /// Each outer-garment vertex's candidate triangles of the garment
    /// inside it (indices into `cloth.faces`), found this frame.
    layer_candidates: Vec<[u32; crate::proximity::CANDIDATES]>,
    /// Faces as the shaders read them.
    faces4: Vec<[u32; 4]>,
    /// Each free vertex's self-contact candidates (see `find_cloth_candidates`).
    self_candidates: Vec<[u32; 4]>,
    ring2: Vec<u32>,
    ring2_offsets: Vec<u32>,
    /// See [`Stages`]; `All` except in kernel tests.
    pub stages: Stages,
}

const WG: u32 = 64;

fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn uniform_entry(binding: u32, size: u64) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: true,
            min_binding_size: wgpu::BufferSize::new(size),
        },
        count: None,
    }
}

/// A pipeline and its bind group; `uniforms` are (buffer, size) bound with
/// dynamic offsets at bindings 0.., then `storage` buffers follow.
fn pipeline(
    gpu: &Gpu,
    shader: shaders::Shader,
    uniforms: &[(&wgpu::Buffer, u64)],
    storage: &[(&wgpu::Buffer, bool)],
) -> (wgpu::ComputePipeline, wgpu::BindGroup) {
    let (pipe, mut groups) = pipeline_at(gpu, shader, "main", uniforms, &[storage]);
    (pipe, groups.remove(0))
}

/// [`pipeline`] with a named entry point and one bind group per storage
/// set (the sets bind different buffers in the same layout).
fn pipeline_at(
    gpu: &Gpu,
    shader: shaders::Shader,
    entry: &str,
    uniforms: &[(&wgpu::Buffer, u64)],
    sets: &[&[(&wgpu::Buffer, bool)]],
) -> (wgpu::ComputePipeline, Vec<wgpu::BindGroup>) {
    let storage = sets[0];
    let d = &gpu.device;
    let mut entries: Vec<wgpu::BindGroupLayoutEntry> =
        uniforms.iter().enumerate().map(|(k, (_, size))| uniform_entry(k as u32, *size)).collect();
    entries.extend(storage.iter().enumerate().map(|(k, (_, ro))| storage_entry((uniforms.len() + k) as u32, *ro)));
    let layout =
        d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(shader.name), entries: &entries });
    let module = d.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(shader.name),
        source: wgpu::ShaderSource::Wgsl(shader.source()),
    });
    let pl = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(shader.name),
        bind_group_layouts: &[Some(&layout)],
        immediate_size: 0,
    });
    let pipe = d.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(shader.name),
        layout: Some(&pl),
        module: &module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    });
    let bind: Vec<wgpu::BindGroupEntry> = uniforms
        .iter()
        .enumerate()
        .map(|(k, (b, size))| wgpu::BindGroupEntry {
            binding: k as u32,
            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: b,
                offset: 0,
                size: wgpu::BufferSize::new(*size),
            }),
        })
        .collect();
    let groups = sets
        .iter()
        .map(|set| {
            let mut entries = bind.clone();
            entries.extend(set.iter().enumerate().map(|(k, (b, _))| wgpu::BindGroupEntry {
                binding: (uniforms.len() + k) as u32,
                resource: b.as_entire_binding(),
            }));
            d.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(shader.name),
                layout: &layout,
                entries: &entries,
            })
        })
        .collect();
    (pipe, groups)
}

impl<'g> Solver<'g> {
    /// A solver for `cloth`, colliding with a body mesh of `body_vertices`
    /// vertices and `body_faces` (none: no body). `gpu` selects the GPU
    /// backend; `None` runs the CPU twin.
    pub fn new(
        gpu: Option<&'g Gpu>,
        cloth: Cloth,
        fabric: Fabric,
        config: Config,
        body_faces: &[[u32; 3]],
        body_vertices: usize,
    ) -> Solver<'g> {
        let n = cloth.vertex_count();
        let pos: Vec<Vec4> = cloth.rest.iter().zip(&cloth.inv_mass).map(|(p, &w)| p.extend(w)).collect();
        let vel = vec![Vec4::ZERO; n];
        let tris: Vec<[u32; 4]> = body_faces.iter().map(|f| [f[0], f[1], f[2], 0]).collect();
        let (ring2_offsets, ring2) =
            if config.self_contact { two_rings(n, &cloth.faces) } else { (vec![0; n + 1], Vec::new()) };
        let cloth_faces4 = faces_with_open_edges(&cloth.faces);
        let body_adjacent = c3d_core::geometry::edge_neighbours(body_faces);
        let exec = match gpu {
            None => Exec::Cpu(Box::new(CpuState {
                prev: pos.clone(),
                work: pos.clone(),
                body_from: vec![Vec4::ZERO; body_vertices],
                body_to: vec![Vec4::ZERO; body_vertices],
                body_now: vec![Vec4::ZERO; body_vertices],
                candidates: vec![[NONE; 4]; n],
                layer_candidates: vec![[NONE; 4]; n],
                self_candidates: vec![[NONE; 4]; n],
                vertex_normals: vec![Vec4::ZERO; 2 * body_vertices],
                edge_normals: vec![Vec4::ZERO; 6 * tris.len()],
                limited: pos.clone(),
                cg: cpu::implicit::CgState::new(n, cloth.springs.len(), cloth.hinges.len(), config.cg_iterations),
            })),
            Some(gpu) => Exec::Gpu(
                gpu,
                Box::new(Self::gpu_state(
                    gpu,
                    &cloth,
                    &pos,
                    &tris,
                    &body_adjacent,
                    &cloth_faces4,
                    body_vertices,
                    &config,
                )),
            ),
        };
        let attach_world = cloth.attach.clone();
        Solver {
            cloth,
            fabric,
            config,
            body_faces: body_faces.to_vec(),
            body_vertices,
            body_adjacent,
            body_parts: None,
            attach: attach_world,
            attach_local: false,
            tris,
            pos,
            vel,
            exec,
            frame: 0,
            prox_seconds: 0.0,
            resolved_frames: 0,
            body_end: Vec::new(),
            body_max_speed: 0.0,
            frame_start: Vec::new(),
            candidates: Vec::new(),
            layer_candidates: Vec::new(),
            faces4: cloth_faces4,
            self_candidates: Vec::new(),
            ring2,
            ring2_offsets,
            stages: Stages::All,
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn gpu_state(
        gpu: &Gpu,
        cloth: &Cloth,
        pos: &[Vec4],
        tris: &[[u32; 4]],
        body_adjacent: &[[u32; 3]],
        faces4: &[[u32; 4]],
        body_vertices: usize,
        config: &Config,
    ) -> GpuState {
        let substeps = config.substeps;
        let d = &gpu.device;
        let usage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC;
        let init = |label, bytes: &[u8]| {
            // Bindings can't be empty: pad to one element.
            let pad = [0u8; 16];
            let contents = if bytes.is_empty() { &pad[..] } else { bytes };
            d.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents, usage })
        };
        let n = pos.len();
        let pos_b = init("pos", bytemuck::cast_slice(pos));
        let prev_b = init("prev", bytemuck::cast_slice(pos));
        let vel_b = init("vel", bytemuck::cast_slice(&vec![Vec4::ZERO; n]));
        let zeros = vec![Vec4::ZERO; body_vertices.max(1)];
        let body_from = init("body_from", bytemuck::cast_slice(&zeros));
        let body_to = init("body_to", bytemuck::cast_slice(&zeros));
        let body_now = init("body_now", bytemuck::cast_slice(&zeros));
        let tris_b = init("tris", bytemuck::cast_slice(tris));
        let candidates = init("candidates", bytemuck::cast_slice(&vec![[NONE; 4]; n]));
        let layer_candidates = init("layer candidates", bytemuck::cast_slice(&vec![[NONE; 4]; n]));
        let self_candidates = init("self candidates", bytemuck::cast_slice(&vec![[NONE; 4]; n]));
        let vertex_normals = init("body vertex normals", bytemuck::cast_slice(&vec![Vec4::ZERO; 2 * body_vertices]));
        let edge_normals = init("body edge normals", bytemuck::cast_slice(&vec![Vec4::ZERO; 6 * tris.len()]));
        let adjacent4: Vec<[u32; 4]> = body_adjacent.iter().map(|a| [a[0], a[1], a[2], NONE]).collect();
        let body_adjacent = init("body adjacency", bytemuck::cast_slice(&adjacent4));
        let faces_b = init("faces", bytemuck::cast_slice(faces4));
        let attach = init("attach", bytemuck::cast_slice(&cloth.attach));
        let goal = init("goal", bytemuck::cast_slice(&cloth.goal));
        let work = init("work", bytemuck::cast_slice(pos));
        let stride = u64::from(d.limits().min_uniform_buffer_offset_alignment).max(256);
        let uni = |label, entries: u64| {
            d.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: stride * entries.max(1),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let params = uni("step params", u64::from(substeps));
        let ps = std::mem::size_of::<StepParams>() as u64;
        let predict = pipeline(
            gpu,
            shaders::PREDICT,
            &[(&params, ps)],
            &[
                (&pos_b, true),
                (&prev_b, false),
                (&vel_b, false),
                (&work, false),
                (&body_from, true),
                (&body_to, true),
                (&attach, true),
                (&body_now, false),
                (&tris_b, true),
            ],
        );
        let stretch_offsets = init("stretch offsets", bytemuck::cast_slice(&cloth.stretch_offsets));
        let stretch_edges = init("stretch edges", bytemuck::cast_slice(&cloth.stretch_edges));
        let limited = init("limited", bytemuck::cast_slice(pos));
        let limit = pipeline_at(
            gpu,
            shaders::LIMIT,
            "main",
            &[(&params, ps)],
            &[
                &[(&work, true), (&limited, false), (&stretch_offsets, true), (&stretch_edges, true)],
                &[(&limited, true), (&work, false), (&stretch_offsets, true), (&stretch_edges, true)],
            ],
        );
        // The same bindings reading `work` or `limited`.
        macro_rules! collide_set {
            ($input:expr) => {
                [
                    ($input, true),
                    (&pos_b, false),
                    (&prev_b, true),
                    (&body_from, true),
                    (&body_to, true),
                    (&tris_b, true),
                    (&candidates, true),
                    (&body_now, true),
                    (&faces_b, true),
                    (&layer_candidates, true),
                    (&goal, true),
                    (&attach, true),
                    (&self_candidates, true),
                    (&vertex_normals, true),
                    (&edge_normals, true),
                    (&stretch_offsets, true),
                    (&stretch_edges, true),
                    (&body_adjacent, true),
                ]
            };
        }
        let collide = pipeline_at(
            gpu,
            shaders::COLLIDE,
            "main",
            &[(&params, ps)],
            &[&collide_set!(&work), &collide_set!(&limited)],
        );
        let finalize =
            pipeline(gpu, shaders::FINALIZE, &[(&params, ps)], &[(&pos_b, true), (&prev_b, true), (&vel_b, false)]);
        let iterations = config.cg_iterations.max(1);
        let groups = (n as u32).div_ceil(cpu::implicit::WG as u32);
        let cg_params = uni("cg params", u64::from(iterations));
        let mut cg_bytes = vec![0u8; stride as usize * iterations as usize];
        for k in 0..iterations {
            let at = k as usize * stride as usize;
            let c = CgParams { iter: k, groups, tolerance: config.cg_tolerance, pad: 0 };
            cg_bytes[at..at + std::mem::size_of::<CgParams>()].copy_from_slice(bytemuck::bytes_of(&c));
        }
        gpu.queue.write_buffer(&cg_params, 0, &cg_bytes);
        let zeros4 = vec![Vec4::ZERO; n];
        let (res, pre, dir_a, dir_b, prod) = (
            init("cg residual", bytemuck::cast_slice(&zeros4)),
            init("cg preconditioned", bytemuck::cast_slice(&zeros4)),
            init("cg direction a", bytemuck::cast_slice(&zeros4)),
            init("cg direction b", bytemuck::cast_slice(&zeros4)),
            init("cg product", bytemuck::cast_slice(&zeros4)),
        );
        let partials = init(
            "cg partials",
            bytemuck::cast_slice(&vec![0f32; cpu::implicit::partials_len(groups as usize, iterations)]),
        );
        let dinv = init("cg block inverse", bytemuck::cast_slice(&vec![Vec4::ZERO; 3 * n]));
        let spring_offsets = init("spring offsets", bytemuck::cast_slice(&cloth.spring_offsets));
        let springs = init("springs", bytemuck::cast_slice::<Constraint, u8>(&cloth.springs));
        let coef = init("spring coefficients", bytemuck::cast_slice(&vec![Vec4::ZERO; 2 * cloth.springs.len()]));
        let hinge_offsets = init("hinge offsets", bytemuck::cast_slice(&cloth.hinge_offsets));
        let hinge_refs = init("hinge refs", bytemuck::cast_slice(&cloth.hinge_refs));
        let hinges = init("hinges", bytemuck::cast_slice::<Hinge, u8>(&cloth.hinges));
        let hinge_grads = init("hinge gradients", bytemuck::cast_slice(&vec![Vec4::ZERO; 4 * cloth.hinges.len()]));
        let hinge_dots = init("hinge dots", bytemuck::cast_slice(&vec![0f32; cloth.hinges.len().max(4)]));
        let cs = std::mem::size_of::<CgParams>() as u64;
        // The same bindings with the two direction buffers in either role.
        macro_rules! set {
            ($dir:expr, $dir_old:expr) => {
                [
                    (&prev_b, true),
                    (&work, false),
                    (&vel_b, true),
                    (&spring_offsets, true),
                    (&springs, true),
                    (&res, false),
                    (&pre, false),
                    ($dir, false),
                    (&prod, false),
                    (&partials, false),
                    (&dinv, false),
                    ($dir_old, true),
                    (&coef, false),
                    (&hinge_offsets, true),
                    (&hinge_refs, true),
                    (&hinges, true),
                    (&hinge_grads, false),
                    (&hinge_dots, false),
                ]
            };
        }
        // Even iterations write direction b from a; odd ones a from b.
        let (even, odd) = (set!(&dir_b, &dir_a), set!(&dir_a, &dir_b));
        let implicit = ["bend", "init", "hinge_dot", "product", "update"].map(|entry| {
            pipeline_at(gpu, shaders::IMPLICIT, entry, &[(&params, ps), (&cg_params, cs)], &[&even, &odd])
        });
        GpuState {
            pos: pos_b,
            work,
            vel: vel_b,
            body_from,
            body_to,
            candidates,
            layer_candidates,
            self_candidates,
            attach,
            vertex_normals,
            edge_normals,
            params,
            predict,
            limit,
            collide,
            finalize,
            implicit,
            hinge_groups: (cloth.hinges.len() as u32).div_ceil(WG),
            stride,
        }
    }

    /// Re-expresses each attachment's world offset (on `body`, the body
    /// the garment was attached on: the first frame's start) on the body
    /// triangle nearest to the attached point, among those within two
    /// edges of its body vertex (`cpu::solver::attachment_on`), so that it
    /// moves with the skin beneath it. (In the frame of one triangle at the
    /// body vertex, a 17 mm offset swung with that triangle: when the body
    /// stage's fold smoothing let a vertex of it go, 19 mm, during a shape
    /// transition, two waistband neighbours ended 20.7 mm apart, 2.7 × their
    /// rest, for the whole sample.)
    fn hold_attachments(&mut self, body: &[Vec3]) {
        let mut faces_of: Vec<Vec<u32>> = vec![Vec::new(); self.body_vertices];
        for (t, f) in self.body_faces.iter().enumerate() {
            for &v in f {
                if let Some(list) = faces_of.get_mut(v as usize) {
                    list.push(t as u32);
                }
            }
        }
        let tri = |t: u32| self.body_faces[t as usize].map(|v| body[v as usize]);
        for (a, x) in self.attach.iter_mut().zip(&self.pos) {
            if a.w < 0.0 {
                continue;
            }
            let b = a.w as usize;
            let p = x.xyz();
            // The triangles within two edges of b, in index order.
            let mut near: Vec<u32> = Vec::new();
            for &t in faces_of.get(b).into_iter().flatten() {
                for &v in &self.body_faces[t as usize] {
                    near.extend(&faces_of[v as usize]);
                }
            }
            near.sort_unstable();
            near.dedup();
            let mut best: Option<(f32, Vec4)> = None;
            for &t in &near {
                let Some(held) = cpu::solver::attachment_on(p, tri(t), t) else { continue };
                let d = p.distance_squared(cpu::solver::closest_on_triangle(p, tri(t)));
                if best.is_none_or(|(e, _)| d < e) {
                    best = Some((d, held));
                }
            }
            // A body vertex on no sound triangle holds nothing: the vertex
            // is left free.
            *a = best.map_or(Vec4::new(0.0, 0.0, 0.0, -1.0), |(_, held)| held);
        }
        if let Exec::Gpu(gpu, s) = &self.exec {
            gpu.queue.write_buffer(&s.attach, 0, bytemuck::cast_slice(&self.attach));
        }
        self.attach_local = true;
    }

    /// Names each body vertex's part (SMPL's 24 segments, say), so that a
    /// cloth vertex near two parts keeps candidates on both. A triangle
    /// belongs to the part most of its corners do (its first corner's if
    /// all differ).
    pub fn set_body_parts(&mut self, vertex_parts: &[u8]) {
        let part = |v: u32| u32::from(vertex_parts.get(v as usize).copied().unwrap_or(0));
        self.body_parts = Some(
            self.body_faces
                .iter()
                .map(|f| {
                    let [a, b, c] = f.map(part);
                    if b == c {
                        b
                    } else {
                        a
                    }
                })
                .collect(),
        );
    }

    pub fn backend(&self) -> Backend {
        match self.exec {
            Exec::Gpu(..) => Backend::Gpu,
            Exec::Cpu(_) => Backend::Cpu,
        }
    }

    /// Current cloth positions.
    pub fn positions(&self) -> Vec<Vec3> {
        self.pos.iter().map(|p| p.xyz()).collect()
    }

    /// Current cloth velocities, m/s.
    pub fn velocities(&self) -> Vec<Vec3> {
        self.vel.iter().map(|v| v.xyz()).collect()
    }

    /// Replaces positions and velocities (to continue another solver's run).
    pub fn set_state(&mut self, p: &[Vec3], v: &[Vec3]) {
        for (x, q) in self.pos.iter_mut().zip(p) {
            *x = q.extend(x.w);
        }
        for (x, q) in self.vel.iter_mut().zip(v) {
            *x = q.extend(0.0);
        }
        self.upload_state();
    }

    /// Replaces the cloth positions and zeroes velocities (used to start from a drape).
    pub fn set_positions(&mut self, p: &[Vec3]) {
        for (x, q) in self.pos.iter_mut().zip(p) {
            *x = q.extend(x.w);
        }
        self.vel.iter_mut().for_each(|v| *v = Vec4::ZERO);
        self.upload_state();
    }

    fn upload_state(&mut self) {
        match &mut self.exec {
            Exec::Gpu(gpu, s) => {
                gpu.queue.write_buffer(&s.pos, 0, bytemuck::cast_slice(&self.pos));
                gpu.queue.write_buffer(&s.vel, 0, bytemuck::cast_slice(&self.vel));
            }
            Exec::Cpu(_) => {}
        }
    }

    fn params(&self, alpha: f32) -> StepParams {
        let c = &self.config;
        StepParams {
            gravity: c.gravity.to_array(),
            dt: c.frame_dt / c.substeps as f32,
            drag: self.fabric.drag,
            damping: self.fabric.damping,
            margin: c.margin,
            friction: self.fabric.friction,
            alpha,
            count: self.pos.len() as u32,
            body_tris: self.tris.len() as u32,
            substeps: c.substeps,
            flags: 0,
            body_vertices: if self.tris.is_empty() { 0 } else { self.body_vertices as u32 },
            layer_gap: c.layer_gap,
            cloth_faces: self.cloth.faces.len() as u32,
            max_stretch: c.max_stretch,
            pad0: 0,
            pad1: 0,
            pad2: 0,
        }
    }

    /// Cloth–cloth candidates, once per frame from one BVH over the
    /// cloth's triangles at the frame's start: for each vertex of an outer
    /// garment, the nearest triangles of the garment just inside it; and for
    /// each free vertex, the nearest triangles of its own garment outside
    /// its two-ring (self-contact), each tagged in bit 31 with the side of
    /// the triangle the vertex is on now ([`SELF_BACK`]), which the contact
    /// then keeps. A list is empty when it does not apply.
    fn find_cloth_candidates(&mut self) -> (Vec<[u32; 4]>, Vec<[u32; 4]>) {
        let n = self.pos.len();
        if !self.config.self_contact && self.cloth.parts.len() < 2 {
            return (Vec::new(), Vec::new());
        }
        let positions = &self.frame_start;
        let layer = &self.cloth.layer;
        let faces = &self.cloth.faces;
        let face_layer = |t: u32| layer[faces[t as usize][0] as usize];
        let dt = self.config.frame_dt;
        let gap = self.config.layer_gap;
        let vel = &self.vel;
        let layered = if self.cloth.parts.len() > 1 {
            // Only the garments something lies over go in this BVH (not the
            // outermost one): a query would otherwise wade through its own
            // garment's triangles, all nearer than the one beneath, and
            // reject them one by one.
            let top = layer.iter().copied().max().unwrap_or(0);
            let inner: Vec<u32> = (0..faces.len() as u32).filter(|&t| face_layer(t) < top).collect();
            let inner_faces: Vec<[u32; 3]> = inner.iter().map(|&t| faces[t as usize]).collect();
            let bvh = BodyBvh::new(positions, &inner_faces);
            // Both garments move: cover this vertex's motion over the frame
            // and as much again for the inner garment.
            let reach =
                |i: usize| if layer[i] == 0 { 0.0 } else { 0.01 + gap + 2.0 * (vel[i].xyz().length() * dt).min(0.25) };
            // Seeds and results are in the inner list's numbering here.
            let local = |t: u32| inner.binary_search(&t).map_or(NONE, |k| k as u32);
            let seeds: Option<Vec<[u32; 4]>> = (self.layer_candidates.len() == n).then(|| {
                self.layer_candidates.iter().map(|c| c.map(|t| if t == NONE { NONE } else { local(t) })).collect()
            });
            let found = bvh.candidates_where(positions, reach, seeds.as_deref(), |i, t| {
                layer[i] > 0 && face_layer(inner[t as usize]) == layer[i] - 1
            });
            found.into_iter().map(|c| c.map(|t| if t == NONE { NONE } else { inner[t as usize] })).collect()
        } else {
            Vec::new()
        };
        let own = if self.config.self_contact {
            let bvh = BodyBvh::new(positions, &self.cloth.faces);
            let (ring, offsets) = (&self.ring2, &self.ring2_offsets);
            let pos = &self.pos;
            let reach = |i: usize| {
                if pos[i].w == 0.0 {
                    0.0
                } else {
                    0.01 + gap + 1.5 * (vel[i].xyz().length() * dt).min(0.25)
                }
            };
            let strip = |c: &[u32; 4]| c.map(|t| if t == NONE { NONE } else { t & !SELF_BACK });
            let seeds: Option<Vec<[u32; 4]>> =
                (self.self_candidates.len() == n).then(|| self.self_candidates.iter().map(strip).collect());
            let keep = |i: usize, t: u32| {
                face_layer(t) == layer[i] && ring[ring_offsets(offsets, i)].binary_search(&t).is_err()
            };
            let found = bvh.candidates_where(positions, reach, seeds.as_deref(), keep);
            // Keep a triangle only if the vertex is clearly above or below
            // it (not beside it in its plane, as a neighbour past the two-
            // ring is on a compressed patch), and tag the side it is on.
            found
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    let mut out = [NONE; 4];
                    let mut k = 0;
                    for &t in c.iter().take_while(|t| **t != NONE) {
                        let [a, b, d] = faces[t as usize].map(|v| positions[v as usize]);
                        let q = cpu::solver::closest_on_triangle(positions[i], [a, b, d]);
                        let (e, n) = (positions[i] - q, (b - a).cross(d - a).normalize_or_zero());
                        if e.dot(n).abs() >= 0.5 * e.length() && e.length() > 0.0 {
                            out[k] = if e.dot(n) < 0.0 { t | SELF_BACK } else { t };
                            k += 1;
                        }
                    }
                    out
                })
                .collect()
        } else {
            Vec::new()
        };
        self.layer_candidates.clone_from(&layered);
        self.self_candidates.clone_from(&own);
        (layered, own)
    }

    /// Advances one frame while the body moves from `body_from` to `body_to`
    /// (both empty when there is no body). A frame whose contacts went
    /// stale is solved twice ([`Solver::resolved_frames`] counts them).
    pub fn step_frame(&mut self, body_from: &[Vec3], body_to: &[Vec3]) -> Result<(), SimError> {
        let has_body = !self.tris.is_empty();
        if has_body && (body_from.len() != self.body_vertices || body_to.len() != self.body_vertices) {
            return Err(SimError::BodyMismatch {
                got: body_from.len().min(body_to.len()),
                expected: self.body_vertices,
            });
        }
        if has_body && !self.attach_local {
            self.hold_attachments(body_from);
        }
        self.frame_start = self.positions();
        let (pos0, vel0, cand0) = (self.pos.clone(), self.vel.clone(), self.candidates.clone());
        let (predicted, bvh) = self.solve_frame(body_from, body_to, None)?;
        if let Some(bvh) = bvh {
            // A vertex that left its predicted path may end beside body
            // triangles its candidates lack, which its contact then never
            // saw: a loose top's belly, pulled in 2.5–4.6 cm off its path
            // as a jump's landing crouch bottomed out, ended 13.6 mm inside
            // the navel's dent, 25 mm from all four of its candidates and
            // 0.3 mm from triangles not among them. Such a frame is solved
            // again from its start, those vertices' candidates found along
            // the paths they took, every other vertex's as before (taking
            // the paths for all let a ball at 3 m/s push a hanging sheet's
            // vertex 3.2 mm inside it).
            let t_prox = std::time::Instant::now();
            let end = self.positions();
            let stale = self.stale_contacts(&bvh, body_to, &predicted, &end);
            self.prox_seconds += t_prox.elapsed().as_secs_f64();
            if !stale.is_empty() {
                self.pos = pos0;
                self.vel = vel0;
                self.candidates = cand0;
                self.upload_state();
                self.frame -= 1;
                self.resolved_frames += 1;
                let mut taken = vec![None; end.len()];
                for i in stale {
                    taken[i] = Some(end[i] - self.frame_start[i]);
                }
                self.solve_frame(body_from, body_to, Some(&taken))?;
            }
        }
        Ok(())
    }

    /// The cloth vertices that ended the frame (at `end`, having started at
    /// `frame_start` and been predicted to move by `predicted`) more than
    /// 5 mm off their predicted path, behind (inside) a body triangle, within
    /// the margin plus 2 cm, that is at least 5 mm nearer than any of their
    /// candidates (at the frame's end). A vertex that ends outside needs
    /// nothing: the next frame's candidates always keep the triangle
    /// nearest its start. (Counting those within the margin plus 5 mm in
    /// front too, as at 475ca8d, solved 48 of a run's 120 frames again and
    /// 82 of a jump's 360; counting only those inside, 18 and 3, with no
    /// vertex deeper: 9.2 and 0.3 mm where it was 9.2 and 0.8, with the
    /// strain limit that came since. At 475ca8d, before the limit, counting
    /// only those within the margin in front had left 23 vertices of that
    /// jump's loose top up to 7.0 mm inside as it landed.) `bvh` is the
    /// frame's swept BVH, which the solve built.
    fn stale_contacts(&self, bvh: &BodyBvh, body_to: &[Vec3], predicted: &[Vec3], end: &[Vec3]) -> Vec<usize> {
        const SLACK: f32 = 0.005;
        const BEHIND: f32 = 0.02;
        let off: Vec<usize> = (0..end.len())
            .filter(|&i| self.pos[i].w != 0.0 && end[i].distance(self.frame_start[i] + predicted[i]) > SLACK)
            .collect();
        if off.is_empty() {
            return off;
        }
        // (`candidates` measures from a point moved by the body's mean motion.)
        let points: Vec<Vec3> = off.iter().map(|&i| end[i] - bvh.shift()).collect();
        let behind = self.config.margin + BEHIND;
        let nearest = bvh.candidates(&points, behind);
        let tri = |t: u32| self.body_faces[t as usize].map(|v| body_to[v as usize]);
        let dist = |p: Vec3, t: u32| p.distance(cpu::solver::closest_on_triangle(p, tri(t)));
        off.iter()
            .zip(&nearest)
            .filter(|(&i, near)| {
                let Some(&t) = near.first().filter(|t| **t != NONE) else { return false };
                let [a, b, c] = tri(t);
                let p = end[i];
                let q = cpu::solver::closest_on_triangle(p, [a, b, c]);
                let (d, in_front) = (p.distance(q), (p - q).dot((b - a).cross(c - a)) >= 0.0);
                let had = self.candidates[i].iter().filter(|t| **t != NONE).map(|&c| dist(p, c));
                !in_front && d <= behind && had.fold(f32::INFINITY, f32::min) > d + SLACK
            })
            .map(|(&i, _)| i)
            .collect()
    }

    /// One frame's proximity and solve, from the frame's start; the cloth's
    /// predicted motion over it is returned, with the frame's swept body
    /// BVH (none without a body). A vertex given a motion in
    /// `taken` (the path a first solve took) is predicted to move by it.
    fn solve_frame(
        &mut self,
        body_from: &[Vec3],
        body_to: &[Vec3],
        taken: Option<&[Option<Vec3>]>,
    ) -> Result<(Vec<Vec3>, Option<BodyBvh>), SimError> {
        let has_body = !self.tris.is_empty();
        let t_prox = std::time::Instant::now();
        let mut predicted = Vec::new();
        let mut swept = None;
        let candidates = if has_body {
            // Each vertex's path over the frame is predicted (proximity.rs):
            // one within a centimetre of its nearest body triangle of the
            // last frame moves with that triangle (contact and friction
            // carry it: cloth dragged by the 3 m/s sphere in tests/cloth.rs
            // slipped a centimetre inside when predicted by its lagging
            // velocity), any other by its velocity. The query reaches 3 cm
            // plus the margin beyond the path, plus twice the vertex's
            // motion relative to the body's mean: cloth under tension
            // slides around a limb faster than predicted.
            let (dt, margin) = (self.config.frame_dt, self.config.margin);
            let bvh = BodyBvh::swept(body_from, body_to, &self.body_faces);
            let shift = bvh.shift();
            let positions = &self.frame_start;
            let motion: Vec<Vec3> = (0..positions.len())
                .map(|i| {
                    if let Some(m) = taken.and_then(|t| t.get(i).copied().flatten()) {
                        return m.clamp_length_max(0.25);
                    }
                    let carrier = self.candidates.get(i).map(|c| c[0]).filter(|&t| t != NONE).and_then(|t| {
                        let f = self.body_faces[t as usize].map(|v| v as usize);
                        let tri = f.map(|v| body_from[v]);
                        let near = positions[i].distance(cpu::solver::closest_on_triangle(positions[i], tri)) < 0.01;
                        near.then(|| f.iter().map(|&v| body_to[v] - body_from[v]).sum::<Vec3>() / 3.0)
                    });
                    carrier.unwrap_or(self.vel[i].xyz() * dt).clamp_length_max(0.25)
                })
                .collect();
            let reach = |i: usize| 0.03 + margin + 2.0 * (motion[i] - shift).length();
            let parts = self.body_parts.as_deref().map(|p| (p, 0.03 + margin));
            let found = bvh.path_candidates(positions, &motion, reach, parts);
            self.candidates.clone_from(&found);
            self.body_end.clear();
            self.body_end.extend_from_slice(body_to);
            let fastest = body_from.iter().zip(body_to).map(|(a, b)| a.distance_squared(*b)).fold(0.0, f32::max);
            self.body_max_speed = fastest.sqrt() / dt.max(1e-9);
            predicted = motion;
            swept = Some(bvh);
            found
        } else {
            Vec::new()
        };
        let (vertex_normals, edge_normals) = if has_body {
            let (from_v, from_e) = c3d_core::geometry::pseudo_normals(body_from, &self.body_faces, &self.body_adjacent);
            let (to_v, to_e) = c3d_core::geometry::pseudo_normals(body_to, &self.body_faces, &self.body_adjacent);
            let v: Vec<Vec4> = from_v.iter().zip(&to_v).flat_map(|(a, b)| [a.extend(0.0), b.extend(0.0)]).collect();
            let e: Vec<Vec4> = from_e
                .iter()
                .zip(&to_e)
                .flat_map(|(a, b)| [a[0], a[1], a[2], b[0], b[1], b[2]].map(|n| n.extend(0.0)))
                .collect();
            (v, e)
        } else {
            (Vec::new(), Vec::new())
        };
        let (layer_candidates, self_candidates) = self.find_cloth_candidates();
        self.prox_seconds += t_prox.elapsed().as_secs_f64();
        let to4 = |v: &[Vec3]| v.iter().map(|p| p.extend(0.0)).collect::<Vec<Vec4>>();
        let substeps = self.config.substeps;
        let extra_limits = self.config.strain_limit_passes.max(1) as usize - 1;
        let groups = (self.pos.len() as u32).div_ceil(WG);
        let cg_groups = (self.pos.len() as u32).div_ceil(cpu::implicit::WG as u32);
        let cg_params: Vec<CgParams> = (0..self.config.cg_iterations.max(1))
            .map(|iter| CgParams { iter, groups: cg_groups, tolerance: self.config.cg_tolerance, pad: 0 })
            .collect();
        let all_params: Vec<StepParams> = (0..substeps)
            .map(|s| StepParams {
                flags: if s > 0 { FINALIZE_FIRST } else { 0 },
                ..self.params((s + 1) as f32 / substeps as f32)
            })
            .collect();
        match &mut self.exec {
            Exec::Cpu(s) => {
                if has_body {
                    s.body_from = to4(body_from);
                    s.body_to = to4(body_to);
                    s.candidates = candidates;
                    s.vertex_normals = vertex_normals;
                    s.edge_normals = edge_normals;
                }
                if !layer_candidates.is_empty() {
                    s.layer_candidates = layer_candidates;
                }
                if !self_candidates.is_empty() {
                    s.self_candidates = self_candidates;
                }
                for p in &all_params {
                    cpu::solver::predict(
                        p,
                        &self.pos,
                        &mut s.prev,
                        &mut self.vel,
                        &mut s.work,
                        &s.body_from,
                        &s.body_to,
                        &self.attach,
                        &mut s.body_now,
                        &self.tris,
                    );
                    let stages = self.stages;
                    if stages >= Stages::Solve {
                        let (offsets, springs) = (&self.cloth.spring_offsets, &self.cloth.springs);
                        let c = &self.cloth;
                        let (ho, hr, hinges) = (&c.hinge_offsets, &c.hinge_refs, &c.hinges);
                        cpu::implicit::bend(p, &s.prev, &s.work, hinges, &mut s.cg);
                        cpu::implicit::init(p, &s.prev, &s.work, &self.vel, offsets, springs, ho, hr, &mut s.cg);
                        for cg in &cg_params {
                            cpu::implicit::hinge_dot(cg, hinges, &mut s.cg);
                            cpu::implicit::product(p, cg, &s.prev, offsets, ho, hr, &mut s.cg);
                            cpu::implicit::update(p, cg, &mut s.work, &mut s.cg);
                            std::mem::swap(&mut s.cg.dir, &mut s.cg.dir_old);
                        }
                    }
                    if stages < Stages::Collide {
                        self.pos.clone_from(&s.work);
                        continue;
                    }
                    let stretch = cpu::solver::StretchEdges {
                        offsets: &self.cloth.stretch_offsets,
                        edges: &self.cloth.stretch_edges,
                    };
                    for _ in 0..extra_limits {
                        cpu::solver::limit(p, &s.work, &mut s.limited, &stretch);
                        std::mem::swap(&mut s.work, &mut s.limited);
                    }
                    cpu::solver::collide(
                        p,
                        &s.work,
                        &mut self.pos,
                        &s.prev,
                        &s.body_from,
                        &s.body_to,
                        &self.tris,
                        &s.candidates,
                        &s.body_now,
                        &self.faces4,
                        &s.layer_candidates,
                        &self.cloth.goal,
                        &self.attach,
                        &s.self_candidates,
                        &cpu::solver::BodyNormals {
                            vertex: &s.vertex_normals,
                            edge: &s.edge_normals,
                            adjacent: &self.body_adjacent,
                        },
                        &stretch,
                    );
                }
                if let Some(p) = all_params.last().filter(|_| self.stages == Stages::All) {
                    cpu::solver::finalize(p, &self.pos, &s.prev, &mut self.vel);
                }
            }
            Exec::Gpu(gpu, s) => {
                if has_body {
                    gpu.queue.write_buffer(&s.body_from, 0, bytemuck::cast_slice(&to4(body_from)));
                    gpu.queue.write_buffer(&s.body_to, 0, bytemuck::cast_slice(&to4(body_to)));
                    gpu.queue.write_buffer(&s.candidates, 0, bytemuck::cast_slice(&candidates));
                    gpu.queue.write_buffer(&s.vertex_normals, 0, bytemuck::cast_slice(&vertex_normals));
                    gpu.queue.write_buffer(&s.edge_normals, 0, bytemuck::cast_slice(&edge_normals));
                }
                if !layer_candidates.is_empty() {
                    gpu.queue.write_buffer(&s.layer_candidates, 0, bytemuck::cast_slice(&layer_candidates));
                }
                if !self_candidates.is_empty() {
                    gpu.queue.write_buffer(&s.self_candidates, 0, bytemuck::cast_slice(&self_candidates));
                }
                let mut bytes = vec![0u8; s.stride as usize * substeps as usize];
                for (k, p) in all_params.iter().enumerate() {
                    let at = k * s.stride as usize;
                    bytes[at..at + std::mem::size_of::<StepParams>()].copy_from_slice(bytemuck::bytes_of(p));
                }
                gpu.queue.write_buffer(&s.params, 0, &bytes);
                // predict.wgsl also interpolates the body's vertices.
                let predict_groups = (self.pos.len().max(all_params[0].body_vertices as usize) as u32).div_ceil(WG);
                let mut enc = gpu.device.create_command_encoder(&Default::default());
                let stages = self.stages;
                if stages < Stages::Collide {
                    // Kernel tests: each substep's `work` becomes its result.
                    for k in 0..substeps {
                        let off = (k as u64 * s.stride) as u32;
                        {
                            let mut pass = enc.begin_compute_pass(&Default::default());
                            pass.set_pipeline(&s.predict.0);
                            pass.set_bind_group(0, &s.predict.1, &[off]);
                            pass.dispatch_workgroups(predict_groups, 1, 1);
                            if stages >= Stages::Solve {
                                Self::encode_solve(&mut pass, s, off, cg_groups, cg_params.len());
                            }
                        }
                        enc.copy_buffer_to_buffer(&s.work, 0, &s.pos, 0, self.pos.len() as u64 * 16);
                    }
                } else {
                    let mut pass = enc.begin_compute_pass(&Default::default());
                    for k in 0..substeps {
                        let off = (k as u64 * s.stride) as u32;
                        pass.set_pipeline(&s.predict.0);
                        pass.set_bind_group(0, &s.predict.1, &[off]);
                        pass.dispatch_workgroups(predict_groups, 1, 1);
                        Self::encode_solve(&mut pass, s, off, cg_groups, cg_params.len());
                        for k in 0..extra_limits {
                            pass.set_pipeline(&s.limit.0);
                            pass.set_bind_group(0, &s.limit.1[k % 2], &[off]);
                            pass.dispatch_workgroups(groups, 1, 1);
                        }
                        pass.set_pipeline(&s.collide.0);
                        pass.set_bind_group(0, &s.collide.1[extra_limits % 2], &[off]);
                        pass.dispatch_workgroups(groups, 1, 1);
                    }
                    if substeps > 0 && stages == Stages::All {
                        let off = (u64::from(substeps - 1) * s.stride) as u32;
                        pass.set_pipeline(&s.finalize.0);
                        pass.set_bind_group(0, &s.finalize.1, &[off]);
                        pass.dispatch_workgroups(groups, 1, 1);
                    }
                }
                gpu.queue.submit([enc.finish()]);
                let size = self.pos.len() as u64 * 16;
                self.pos = bytemuck::pod_collect_to_vec(&gpu.read_buffer(&s.pos, size)?);
                self.vel = bytemuck::pod_collect_to_vec(&gpu.read_buffer(&s.vel, size)?);
            }
        }
        let frame = self.frame;
        self.frame += 1;
        if let Some(i) = self.pos.iter().position(|p| !p.is_finite()) {
            return Err(SimError::Unstable { frame, what: format!("vertex {i} is not finite") });
        }
        let vmax = self.vel.iter().map(|v| v.xyz().length()).fold(0.0, f32::max);
        if vmax > 100.0 {
            return Err(SimError::Unstable { frame, what: format!("a vertex moves at {vmax:.0} m/s") });
        }
        Ok((predicted, swept))
    }

    /// Encodes one substep's implicit solve (shaders/implicit.wgsl) at
    /// step-parameter offset `off`: bend and init, then per iteration
    /// hinge_dot, product and update.
    fn encode_solve(pass: &mut wgpu::ComputePass, s: &GpuState, off: u32, groups: u32, iterations: usize) {
        let hinge_groups = s.hinge_groups;
        let [bend, init, hinge_dot, product, update] = &s.implicit;
        pass.set_pipeline(&bend.0);
        pass.set_bind_group(0, &bend.1[0], &[off, 0]);
        pass.dispatch_workgroups(hinge_groups, 1, 1);
        pass.set_pipeline(&init.0);
        pass.set_bind_group(0, &init.1[0], &[off, 0]);
        pass.dispatch_workgroups(groups, 1, 1);
        for k in 0..iterations {
            let cg = (k as u64 * s.stride) as u32;
            for ((pipe, sets), n) in [(hinge_dot, hinge_groups), (product, groups), (update, groups)] {
                pass.set_pipeline(pipe);
                pass.set_bind_group(0, &sets[k % 2], &[off, cg]);
                pass.dispatch_workgroups(n, 1, 1);
            }
        }
    }

    /// The current state's quality: vertices inside the body at the end of
    /// the last frame (independently, by winding number), edge strain,
    /// limb-spanning edges, speeds and kinetic energy, for the whole cloth
    /// and per garment.
    pub fn quality(&self) -> FrameQuality {
        use rayon::prelude::*;
        let mut q = FrameQuality { body_max_speed: self.body_max_speed, ..Default::default() };
        let p = self.positions();
        let depth: Vec<Option<f32>> = if self.body_end.is_empty() {
            vec![None; p.len()]
        } else {
            let inside = crate::measure::Inside::new(&self.body_end, &self.body_faces);
            p.par_iter().map(|x| inside.depth(*x)).collect()
        };
        for (i, c) in self.layer_candidates.iter().enumerate() {
            let x = self.pos[i].xyz();
            let mut best = (f32::INFINITY, 0.0f32, -1.0f32);
            for &t in c.iter().take_while(|&&t| t != NONE) {
                let f = self.cloth.faces[t as usize].map(|v| self.pos[v as usize].xyz());
                let q = cpu::solver::closest_on_triangle(x, f);
                let n = (f[1] - f[0]).cross(f[2] - f[0]).normalize_or_zero();
                let d = x.distance_squared(q);
                if d < best.0 {
                    best = (d, (x - q).dot(n), cpu::solver::past_open_edge(x, f, n, self.faces4[t as usize][3]));
                }
            }
            // Behind the nearest inner triangle, within the layering's reach
            // (1 cm at the default gap), and under it rather than beside its
            // edge or past its open edge (the layering contact's rule).
            let reach = cpu::solver::LAYER_REACH * self.config.layer_gap;
            if best.0 < reach * reach && best.1 < 0.0 && best.1 * best.1 >= 0.25 * best.0 && best.2 <= 0.0 {
                q.inside_inner += 1;
            }
        }
        let parts: Vec<(u32, u32)> =
            if self.cloth.parts.is_empty() { vec![(0, p.len() as u32)] } else { self.cloth.parts.clone() };
        let part_of = |v: u32| parts.iter().position(|&(first, n)| (first..first + n).contains(&v)).unwrap_or(0);
        let mut strains: Vec<Vec<f32>> = vec![Vec::new(); parts.len()];
        q.garments = vec![GarmentQuality::default(); parts.len()];
        for (c, &k) in self.cloth.constraints.iter().zip(&self.cloth.kinds) {
            // Stretch edges only, and only those the solver moves: an edge
            // between two pinned (or body-attached) vertices follows the pins.
            if k != 0 || (self.pos[c.i as usize].w == 0.0 && self.pos[c.j as usize].w == 0.0) {
                continue;
            }
            let len = p[c.i as usize].distance(p[c.j as usize]);
            let g = &mut q.garments[part_of(c.i)];
            strains[part_of(c.i)].push((len - c.rest).abs() / c.rest);
            g.edges_over_half += usize::from(len > 1.5 * c.rest);
            let inside = depth[c.i as usize].is_some() || depth[c.j as usize].is_some();
            g.spanning_edges += usize::from(inside && len > 3.0 * c.rest);
        }
        for (g, (s, &(first, n))) in q.garments.iter_mut().zip(strains.iter_mut().zip(&parts)) {
            (g.mean_strain, g.p99_strain, g.p999_strain, g.max_strain) = strain_stats(s);
            let range = first as usize..(first + n) as usize;
            for d in depth[range.clone()].iter().flatten() {
                g.inside_body += 1;
                g.deepest_inside = g.deepest_inside.max(*d);
            }
            let dt = self.config.frame_dt.max(1e-9);
            g.max_speed = self
                .frame_start
                .get(range.clone())
                .into_iter()
                .flatten()
                .zip(&p[range])
                .map(|(a, b)| a.distance(*b) / dt)
                .fold(0.0, f32::max);
        }
        let mut all: Vec<f32> = strains.concat();
        (q.mean_strain, q.p99_strain, q.p999_strain, q.max_strain) = strain_stats(&mut all);
        for g in &q.garments {
            q.inside_body += g.inside_body;
            q.deepest_inside = q.deepest_inside.max(g.deepest_inside);
            q.edges_over_half += g.edges_over_half;
            q.spanning_edges += g.spanning_edges;
            q.max_speed = q.max_speed.max(g.max_speed);
        }
        q.kinetic_energy = self
            .vel
            .iter()
            .zip(&self.cloth.inv_mass)
            .filter(|(_, &w)| w > 0.0)
            .map(|(v, &w)| 0.5 * v.xyz().length_squared() / w)
            .sum();
        q
    }
}
