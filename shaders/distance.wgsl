// Substep stage 2 of 3: XPBD distance constraints (stretch, elastic bands,
// sewing), Gauss–Seidel by colour. One dispatch handles one
// colour: no two constraints in it share a vertex, so each writes its two
// vertices without atomics and every run is bit-identical.
// CPU twin: crates/c3d-sim/src/cpu/solver.rs `distance`.

#import step_params

// Keep in sync with `ColorRange` in crates/c3d-sim/src/solver.rs.
struct ColorRange {
    first: u32,
    count: u32,
}

@group(0) @binding(0) var<uniform> p: StepParams;
@group(0) @binding(1) var<uniform> range: ColorRange;
@group(0) @binding(2) var<storage, read_write> work: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> cons: array<Constraint>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= range.count {
        return;
    }
    let c = cons[range.first + id.x];
    let a = work[c.i];
    let b = work[c.j];
    let w = a.w + b.w;
    let d = a.xyz - b.xyz;
    let len = length(d);
    if w == 0.0 || len < 1e-9 {
        return;
    }
    let n = d / len;
    let dl = -(len - c.rest) / (w + c.compliance / (p.dt * p.dt));
    work[c.i] = vec4<f32>(a.xyz + n * (a.w * dl), a.w);
    work[c.j] = vec4<f32>(b.xyz - n * (b.w * dl), b.w);
}
