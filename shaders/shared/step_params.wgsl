// Uniforms of one solver substep, shared by every solver kernel.
// Keep in sync with `StepParams` in crates/c3d-sim/src/solver.rs.
struct StepParams {
    // Gravity, m/s² (Z up).
    gravity: vec3<f32>,
    // Substep length, s.
    dt: f32,
    // Air drag rate, 1/s.
    drag: f32,
    // Velocity damping rate, 1/s.
    damping: f32,
    // Collision margin, m.
    margin: f32,
    // Coulomb friction coefficient.
    friction: f32,
    // Body interpolation within the frame, 0..1, at the end of this substep.
    alpha: f32,
    count: u32,
    body_tris: u32,
    // Substeps in this frame.
    substeps: u32,
    // FINALIZE_FIRST, or 0.
    flags: u32,
    body_vertices: u32,
    // Distance an outer garment keeps from the one inside it, m.
    layer_gap: f32,
    // Triangles of the cloth (layer candidates index them).
    cloth_faces: u32,
    // Strain limit: a stretch edge is kept within (1 + this) × its rest
    // length (0 = none; collide.wgsl).
    max_stretch: f32,
    pad0: u32,
    pad1: u32,
    pad2: u32,
}

// A weight-1 soft pin's stiffness per unit mass, 1/s². Keep in sync with
// `PIN_RATE` in crates/c3d-sim/src/cloth.rs.
const PIN_RATE: f32 = 1.0e4;

// predict.wgsl first derives the velocity from the previous substep.
const FINALIZE_FIRST: u32 = 1u;

// One distance constraint. Keep in sync with `Constraint` in crates/c3d-sim/src/cloth.rs.
struct Constraint {
    i: u32,
    j: u32,
    rest: f32,
    // Compliance, m/N (inverse stiffness).
    compliance: f32,
}
