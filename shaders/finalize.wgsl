// End of a frame: velocities from positions, then damping. Within a frame
// predict.wgsl does this at the start of each substep after the first.
// CPU twin: crates/c3d-sim/src/cpu/solver.rs `finalize`.

#import step_params

@group(0) @binding(0) var<uniform> p: StepParams;
@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> prev: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> vel: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= p.count {
        return;
    }
    let x = pos[i];
    if x.w == 0.0 {
        vel[i] = vec4<f32>(0.0);
        return;
    }
    let v = (x.xyz - prev[i].xyz) / p.dt;
    vel[i] = vec4<f32>(v / (1.0 + p.damping * p.dt), 0.0);
}
