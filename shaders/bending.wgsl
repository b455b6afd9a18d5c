// Substep stage 2b: bending springs as one Jacobi pass. Each vertex gathers
// the corrections of its own bending springs from the positions after the
// stretch sweep and writes them to `delta`; collide.wgsl adds them. Every
// spring is evaluated from both ends with the same inputs, so the result is
// symmetric and deterministic. Bending springs are soft next to a vertex's
// inertia at these substeps (α/dt² ≫ w), so summing without averaging is safe.
// CPU twin: crates/c3d-sim/src/cpu/solver.rs `bending`.

#import step_params

@group(0) @binding(0) var<uniform> p: StepParams;
@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
// Vertex i's springs are bend[offsets[i] .. offsets[i + 1]], each with i first.
@group(0) @binding(2) var<storage, read> offsets: array<u32>;
@group(0) @binding(3) var<storage, read> bend: array<Constraint>;
@group(0) @binding(4) var<storage, read_write> delta: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= p.count {
        return;
    }
    let a = pos[i];
    var d = vec3<f32>(0.0);
    if a.w != 0.0 {
        for (var k = offsets[i]; k < offsets[i + 1u]; k++) {
            let c = bend[k];
            let b = pos[c.j];
            let e = a.xyz - b.xyz;
            let len = length(e);
            if len < 1e-9 {
                continue;
            }
            let dl = -(len - c.rest) / (a.w + b.w + c.compliance / (p.dt * p.dt));
            d += e / len * (a.w * dl);
        }
    }
    delta[i] = vec4<f32>(d, 0.0);
}
