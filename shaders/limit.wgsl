// Substep stage 3a: the strain limit's Jacobi passes before collide.wgsl's
// own (Config::strain_limit_passes − 1 of them), from `work` into `limited`;
// the host alternates the two buffers' roles. One pass let a silk sleeve's
// hem, shoved 8 mm a substep by an arm swinging through it, reach 5.3 ×
// its rest length for a frame; three hold it under 2 ×.
// CPU twin: `limit` in crates/c3d-sim/src/cpu/solver.rs.

#import step_params

@group(0) @binding(0) var<uniform> p: StepParams;
@group(0) @binding(1) var<storage, read> work: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> limited: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> stretch_offsets: array<u32>;
@group(0) @binding(4) var<storage, read> stretch_edges: array<vec2<u32>>;

#import strain_limit

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= p.count {
        return;
    }
    let a = work[i];
    if a.w == 0.0 {
        limited[i] = a;
        return;
    }
    limited[i] = vec4<f32>(strain_limit(i, a.xyz, a.w), a.w);
}
