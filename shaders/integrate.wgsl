// Predict step: semi-implicit (symplectic) Euler under gravity.
//   v <- v + g dt,  x <- x + v dt
// for every vertex with non-zero inverse mass; pinned vertices (w = 0) keep
// their position and get zero velocity.
// CPU twin: crates/c3d-sim/src/cpu/integrate.rs (same bindings, same order).

// Keep in sync with `IntegrateParams` in crates/c3d-sim/src/kernels/integrate.rs.
struct IntegrateParams {
    // Gravity in m/s² (Z-up, so (0, 0, -9.81) by default).
    gravity: vec3<f32>,
    // Substep length in seconds.
    dt: f32,
    // Number of vertices.
    count: u32,
}

@group(0) @binding(0) var<uniform> params: IntegrateParams;
// xyz = position in metres, w = inverse mass in 1/kg (0 = pinned).
@group(0) @binding(1) var<storage, read_write> positions: array<vec4<f32>>;
// xyz = velocity in m/s, w unused (kept 0).
@group(0) @binding(2) var<storage, read_write> velocities: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= params.count {
        return;
    }
    let p = positions[i];
    if p.w == 0.0 {
        velocities[i] = vec4<f32>(0.0);
        return;
    }
    let v = velocities[i].xyz + params.gravity * params.dt;
    velocities[i] = vec4<f32>(v, 0.0);
    positions[i] = vec4<f32>(p.xyz + v * params.dt, p.w);
}
