// Substep stage 1 of 4 (predict → constraints → collide → finalize).
// Saves the position, applies gravity and air drag to the velocity, and
// moves each free vertex by it. Pinned vertices (w = 0) stay, unless they
// are attached to a body vertex: then they follow it (interpolated within
// the frame) at a fixed offset.
// CPU twin: crates/c3d-sim/src/cpu/solver.rs `predict`.

#import step_params

@group(0) @binding(0) var<uniform> p: StepParams;
@group(0) @binding(1) var<storage, read_write> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> prev: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> vel: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> body_from: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> body_to: array<vec4<f32>>;
// xyz = offset from the body vertex, w = body vertex index, or -1 if not attached.
@group(0) @binding(6) var<storage, read> attach: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= p.count {
        return;
    }
    let x = pos[i];
    prev[i] = x;
    if x.w == 0.0 {
        let a = attach[i];
        if a.w >= 0.0 {
            let b = u32(a.w);
            pos[i] = vec4<f32>(mix(body_from[b].xyz, body_to[b].xyz, p.alpha) + a.xyz, 0.0);
        }
        return;
    }
    let v = (vel[i].xyz + p.gravity * p.dt) / (1.0 + p.drag * p.dt);
    vel[i] = vec4<f32>(v, 0.0);
    pos[i] = vec4<f32>(x.xyz + v * p.dt, x.w);
}
