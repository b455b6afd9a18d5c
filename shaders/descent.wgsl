// Substep stage 2 of 3: one Vertex Block Descent sweep over one colour
// (Chen et al., SIGGRAPH 2024). Each vertex of the colour takes one Newton
// step on its own energy with its neighbours held fixed:
//   G(x) = m/(2h²)·|x − y|² + Σ springs k/2·(|x − x_j| − L)² + pin,
// f = −∇G, H = m/h²·I + Σ k·n·nᵀ + k·max(0, 1 − L/l)·(I − n·nᵀ) + pin
// (each spring's Hessian with its negative part dropped, so H is positive
// definite and the step always lowers G), x += H⁻¹·f.
// No two vertices of a colour share a spring: each thread reads only
// neighbours that this dispatch does not write, so there are no atomics
// and every run is bit-identical. Springs are stretch, shear, bending,
// elastic bands and sewing (rest 0), listed per vertex.
// Each step is bounded to MAX_CORRECTION_SPEED·h.
// Soft pins are springs of weight·PIN_RATE per unit mass to the goal (the
// rest position, or a body vertex plus an offset).
// CPU twin: crates/c3d-sim/src/cpu/solver.rs `descent`.

#import step_params

// Keep in sync with `ColorRange` in crates/c3d-sim/src/solver.rs.
struct ColorRange {
    first: u32,
    count: u32,
}

@group(0) @binding(0) var<uniform> p: StepParams;
@group(0) @binding(1) var<uniform> range: ColorRange;
// Vertices sorted by colour.
@group(0) @binding(2) var<storage, read> order: array<u32>;
@group(0) @binding(3) var<storage, read_write> work: array<vec4<f32>>;
// Inertial targets y (predict.wgsl).
@group(0) @binding(4) var<storage, read> inertia: array<vec4<f32>>;
// Vertex i's springs are springs[offsets[i] .. offsets[i + 1]], each with i first.
@group(0) @binding(5) var<storage, read> offsets: array<u32>;
@group(0) @binding(6) var<storage, read> springs: array<Constraint>;
// Soft pins: goal xyz = rest position, w = pin weight (0 = none); a soft pin
// attached to the body (attach w = body vertex) aims at the body instead.
@group(0) @binding(7) var<storage, read> goal: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read> attach: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read> body_now: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= range.count {
        return;
    }
    let i = order[range.first + id.x];
    let a = work[i];
    if a.w == 0.0 {
        return;
    }
    let x = a.xyz;
    let inert = 1.0 / (a.w * p.dt * p.dt);
    var f = (inertia[i].xyz - x) * inert;
    var h = mat3x3<f32>(vec3<f32>(inert, 0.0, 0.0), vec3<f32>(0.0, inert, 0.0), vec3<f32>(0.0, 0.0, inert));
    let eye = mat3x3<f32>(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0));
    for (var s = offsets[i]; s < offsets[i + 1u]; s++) {
        let c = springs[s];
        let k = 1.0 / c.compliance;
        let d = x - work[c.j].xyz;
        if c.rest == 0.0 {
            // A sewing spring: k·|d|²/2, Hessian k·I.
            f -= k * d;
            h += k * eye;
            continue;
        }
        let l = length(d);
        if l < 1e-9 {
            continue;
        }
        let n = d / l;
        let nn = mat3x3<f32>(n * n.x, n * n.y, n * n.z);
        f -= (k * (l - c.rest)) * n;
        h += k * nn + (k * max(0.0, 1.0 - c.rest / l)) * (eye - nn);
    }
    let g = goal[i];
    if g.w > 0.0 {
        var aim = g.xyz;
        let at = attach[i];
        if at.w >= 0.0 {
            aim = body_now[u32(at.w)].xyz + at.xyz;
        }
        let kp = g.w * PIN_RATE / a.w;
        f += kp * (aim - x);
        h += kp * eye;
    }
    // H is symmetric positive definite: H⁻¹ has rows cross(h1, h2),
    // cross(h2, h0), cross(h0, h1) over det H.
    let c0 = cross(h[1], h[2]);
    let c1 = cross(h[2], h[0]);
    let c2 = cross(h[0], h[1]);
    let det = dot(h[0], c0);
    if det <= 0.0 {
        return;
    }
    var dx = vec3<f32>(dot(c0, f), dot(c1, f), dot(c2, f)) / det;
    // The step bound: a vertex held far from its neighbours (by contact)
    // would otherwise jump all the way to their equilibrium in one substep.
    let most = MAX_CORRECTION_SPEED * p.dt;
    let len = length(dx);
    if len > most {
        dx *= most / len;
    }
    work[i] = vec4<f32>(x + dx, a.w);
}
