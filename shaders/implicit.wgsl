// Substep stage 2 of 3: the springs (stretch, elastic bands, sewing) by one
// implicit Euler step, linearised at the substep's start (Baraff & Witkin
// 1998, as Blender's cloth), solved by conjugate gradients preconditioned
// with each vertex's 3×3 diagonal block:
//
//     (M + h²·K) Δx = h·M·v + h²·f(x₀),    x = x₀ + Δx
//
// with v the velocity after gravity and drag (predict.wgsl), f the springs'
// and the bending hinges' forces and K their stiffness matrix at x₀. A spring of stiffness k, rest
// length L and length l along n contributes k·(n nᵀ + max(0, 1 − L/l)·(I − n nᵀ))
// (the transverse term clamped so K stays positive semi-definite). At rest
// under load the right side is zero, so an unconverged solve leaves the
// equilibrium alone: the sag XPBD's one sweep left on long spans is gone.
//
// A hinge (energy ½·κ·(θ − θ̄)² in its dihedral angle θ; crates/c3d-sim/src/
// cloth.rs) adds its force −κ·(θ − θ̄)·∇θ and its Gauss–Newton stiffness
// κ·∇θ ∇θᵀ (positive semi-definite, zero on rigid motions) over its four
// vertices. `bend` evaluates each hinge once per substep at x₀; each vertex
// then gathers the hinges it is in.
//
// Matrix-free: each product gathers over the vertex's springs (the CSR
// `springs`), recomputing n and the coefficients from x₀. Pinned and
// body-carried vertices (w = 0) keep the displacement predict gave them;
// their residual and directions are zero (the "filter" of Baraff–Witkin).
// Dot products are summed per workgroup in a fixed order into `partials`,
// and every workgroup that needs the total adds the partials itself in the
// same fixed order: no atomics, and reruns are bit-identical. A fixed
// number of iterations is encoded; once r·z ≤ tolerance²·(r·z)₀ the step
// length is 0 and the remaining iterations change nothing.
//
// Entry points, in order: `bend` and `init` once, then per iteration k:
// `hinge_dot`, `product`
// (which first sets the direction d = z + β·d_old, into the other of two
// direction buffers) and `update`.
// CPU twin: crates/c3d-sim/src/cpu/implicit.rs.

#import step_params

// Keep in sync with `CgParams` in crates/c3d-sim/src/solver.rs.
struct CgParams {
    // This iteration, from 0.
    iter: u32,
    // Workgroups over the vertices: the partial sums of one dot product.
    groups: u32,
    // Relative tolerance on the preconditioned residual.
    tolerance: f32,
    pad: u32,
}

@group(0) @binding(0) var<uniform> p: StepParams;
@group(0) @binding(1) var<uniform> cg: CgParams;
// Positions at the substep's start, w = inverse mass (0 = pinned).
@group(0) @binding(2) var<storage, read> prev: array<vec4<f32>>;
// In: the prediction x₀ + h·v; out: x₀ + Δx.
@group(0) @binding(3) var<storage, read_write> work: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> offsets: array<u32>;
@group(0) @binding(6) var<storage, read> springs: array<Constraint>;
// CG vectors: residual r, preconditioned residual z, direction d, product A·d.
@group(0) @binding(7) var<storage, read_write> res: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> pre: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read_write> dir: array<vec4<f32>>;
@group(0) @binding(10) var<storage, read_write> prod: array<vec4<f32>>;
// Per-workgroup partial sums: r·z of iteration k at 2k·groups, d·Ad at (2k + 1)·groups.
@group(0) @binding(11) var<storage, read_write> partials: array<f32>;
// Inverse of each vertex's diagonal block, three rows per vertex.
@group(0) @binding(12) var<storage, read_write> dinv: array<vec4<f32>>;
// The last iteration's direction (the other buffer of the pair).
@group(0) @binding(13) var<storage, read> dir_old: array<vec4<f32>>;
// Per spring entry at x₀, set by init: (n, coefficient of n nᵀ), then
// (coefficient of I, 0, 0, 0).
@group(0) @binding(14) var<storage, read_write> coef: array<vec4<f32>>;
// Vertex i is in hinges hinge_refs[hinge_offsets[i] .. hinge_offsets[i + 1]],
// each 4·hinge + its place in the hinge's v.
@group(0) @binding(15) var<storage, read> hinge_offsets: array<u32>;
@group(0) @binding(16) var<storage, read> hinge_refs: array<u32>;
@group(0) @binding(17) var<storage, read> hinges: array<Hinge>;
// Per hinge at x₀, set by `bend`: ∇θ at its four vertices, with w
// h²·κ at the first and h²·κ·(θ − θ̄) at the second.
@group(0) @binding(18) var<storage, read_write> hinge_grads: array<vec4<f32>>;
// Per hinge: ∇θ·Δx of the solve's start over its four vertices (set by
// `bend`, read by `init`), then ∇θ·d (set by `hinge_dot` each iteration).
@group(0) @binding(19) var<storage, read_write> hinge_dots: array<f32>;

// Keep in sync with `Hinge` in crates/c3d-sim/src/cloth.rs: (edge start,
// edge end, opposite in the triangle that runs start → end, other
// opposite), rest angle, κ.
struct Hinge {
    v: vec4<u32>,
    rest: f32,
    stiffness: f32,
    pad: vec2<u32>,
}

const WG: u32 = 64u;
// Barriers cost on lavapipe (it runs a workgroup as coroutines that switch
// at each one): a tree's six per sum made the solve 20 % slower. So lane 0
// adds the lanes in lane order, and each kernel gathers all the totals it
// needs side by side behind one pair of barriers.
var<workgroup> lanes: array<vec4<f32>, 64>;
var<workgroup> shared_totals: vec4<f32>;
var<workgroup> tail: array<f32, 64>;

// The workgroup's partial of one dot product: lane t's `v` added in lane
// order, written by lane 0 at `at`.
fn write_partial(t: u32, v: f32, at: u32) {
    tail[t] = v;
    workgroupBarrier();
    if t == 0u {
        var s = 0.0;
        for (var u = 0u; u < WG; u++) {
            s += tail[u];
        }
        partials[at] = s;
    }
}

// The totals of up to four dot products whose partials start at `bases`
// (unused ones repeat a base): lane t adds partials t, t + 64, … in order,
// then lane 0 adds the lanes in lane order. Every lane gets them.
fn totals(t: u32, bases: vec4<u32>) -> vec4<f32> {
    var s = vec4<f32>(0.0);
    for (var j = t; j < cg.groups; j += WG) {
        s += vec4<f32>(partials[bases.x + j], partials[bases.y + j], partials[bases.z + j], partials[bases.w + j]);
    }
    lanes[t] = s;
    workgroupBarrier();
    if t == 0u {
        var total = vec4<f32>(0.0);
        for (var u = 0u; u < WG; u++) {
            total += lanes[u];
        }
        shared_totals = total;
    }
    workgroupBarrier();
    return shared_totals;
}

// Spring c of a vertex at x₀: (n, coefficient of n nᵀ, coefficient of I, length).
struct Spring {
    n: vec3<f32>,
    along: f32,
    across: f32,
    len: f32,
}

fn spring(x: vec3<f32>, c: Constraint) -> Spring {
    let e = x - prev[c.j].xyz;
    let len = length(e);
    let k = 1.0 / c.compliance;
    if len < 1e-9 {
        return Spring(vec3<f32>(0.0), 0.0, k, len);
    }
    let across = k * max(0.0, 1.0 - c.rest / len);
    return Spring(e / len, k - across, across, len);
}

// A triangle lower than this over the hinge's edge, relative to the edge,
// bends as one this high (`FLAT` in cloth.rs).
const FLAT: f32 = 0.005;

// A hinge's dihedral angle and its gradient (Bridson et al. 2003), written
// to hinge_grads. CPU twin: `dihedral` in cloth.rs.
@compute @workgroup_size(64)
fn bend(@builtin(global_invocation_id) id: vec3<u32>) {
    let k = id.x;
    if k >= arrayLength(&hinges) {
        return;
    }
    let hg = hinges[k];
    let x0 = prev[hg.v.x].xyz;
    let x1 = prev[hg.v.y].xyz;
    let x2 = prev[hg.v.z].xyz;
    let x3 = prev[hg.v.w].xyz;
    let e = x1 - x0;
    let len = length(e);
    let n1 = cross(e, x2 - x0);
    let n2 = cross(x3 - x0, e);
    let l1 = dot(n1, n1);
    let l2 = dot(n2, n2);
    var g0 = vec3<f32>(0.0);
    var g1 = vec3<f32>(0.0);
    var g2 = vec3<f32>(0.0);
    var g3 = vec3<f32>(0.0);
    var theta = 0.0;
    // A flat triangle's gradient is that of one FLAT × the edge high: see `dihedral`.
    let cap = FLAT * dot(e, e);
    if len >= 1e-12 && l1 >= 1e-24 && l2 >= 1e-24 {
        let u = e / len;
        theta = atan2_poly(dot(cross(n1, n2), u), dot(n1, n2));
        var a1 = n1 / l1;
        var a2 = n2 / l2;
        if l1 < cap * cap {
            a1 = n1 / (sqrt(l1) * cap);
        }
        if l2 < cap * cap {
            a2 = n2 / (sqrt(l2) * cap);
        }
        g2 = -len * a1;
        g3 = -len * a2;
        g0 = -(dot(x2 - x1, u) * a1 + dot(x3 - x1, u) * a2);
        g1 = dot(x2 - x0, u) * a1 + dot(x3 - x0, u) * a2;
    }
    let c = p.dt * p.dt * hg.stiffness;
    // ∇θ·Δx of the solve's start, for `init`.
    var s = dot(g0, work[hg.v.x].xyz - x0);
    s += dot(g1, work[hg.v.y].xyz - x1);
    s += dot(g2, work[hg.v.z].xyz - x2);
    s += dot(g3, work[hg.v.w].xyz - x3);
    hinge_dots[k] = s;
    hinge_grads[4u * k] = vec4<f32>(g0, c);
    hinge_grads[4u * k + 1u] = vec4<f32>(g1, c * wrap_angle(theta - hg.rest));
    hinge_grads[4u * k + 2u] = vec4<f32>(g2, 0.0);
    hinge_grads[4u * k + 3u] = vec4<f32>(g3, 0.0);
}

// atan2 within 1e-5 rad, as `atan2` in cloth.rs operation for operation
// (the built-in rounds differently from the CPU twin's).
fn atan2_poly(y: f32, x: f32) -> f32 {
    let ax = abs(x);
    let ay = abs(y);
    let hi = max(ax, ay);
    if hi == 0.0 {
        return 0.0;
    }
    let a = min(ax, ay) / hi;
    let s = a * a;
    var r = a * (0.999866 + s * (-0.3302995 + s * (0.180141 + s * (-0.085133 + s * 0.0208351))));
    if ay > ax {
        r = 1.5707963267948966 - r;
    }
    if x < 0.0 {
        r = 3.141592653589793 - r;
    }
    if y < 0.0 {
        r = -r;
    }
    return r;
}

// `a` wrapped into (−π, π].
fn wrap_angle(a: f32) -> f32 {
    let pi = 3.14159265358979;
    return a - 2.0 * pi * ceil((a + pi) / (2.0 * pi)) + 2.0 * pi;
}

fn apply(s: Spring, v: vec3<f32>) -> vec3<f32> {
    return s.n * (s.along * dot(s.n, v)) + s.across * v;
}

// The direction at vertex j for step length β: z + β·d_old.
fn direction_at(j: u32, beta: f32) -> vec3<f32> {
    return pre[j].xyz + beta * dir_old[j].xyz;
}

fn precondition(i: u32, r: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(dot(dinv[3u * i].xyz, r), dot(dinv[3u * i + 1u].xyz, r), dot(dinv[3u * i + 2u].xyz, r));
}

@compute @workgroup_size(64)
fn init(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_index) t: u32,
        @builtin(workgroup_id) wg: vec3<u32>) {
    let i = id.x;
    var rz = 0.0;
    if i < p.count {
        let x = prev[i];
        var r = vec3<f32>(0.0);
        var z = vec3<f32>(0.0);
        // The inverse diagonal block's rows; zero for a pinned vertex.
        var c0 = vec3<f32>(0.0);
        var c1 = vec3<f32>(0.0);
        var c2 = vec3<f32>(0.0);
        if x.w > 0.0 {
            let h = p.dt;
            let h2 = h * h;
            let m = 1.0 / x.w;
            var b = m * h * vel[i].xyz;
            var a = mat3x3<f32>(vec3<f32>(m, 0.0, 0.0), vec3<f32>(0.0, m, 0.0), vec3<f32>(0.0, 0.0, m));
            let dxi = work[i].xyz - x.xyz;
            var adx = m * dxi;
            for (var k = offsets[i]; k < offsets[i + 1u]; k++) {
                let c = springs[k];
                let s = spring(x.xyz, c);
                coef[2u * k] = vec4<f32>(s.n, s.along);
                coef[2u * k + 1u] = vec4<f32>(s.across, 0.0, 0.0, 0.0);
                b -= h2 * (1.0 / c.compliance) * (s.len - c.rest) * s.n;
                let o = s.along * h2;
                a += mat3x3<f32>(s.n * (o * s.n.x), s.n * (o * s.n.y), s.n * (o * s.n.z));
                let d = h2 * s.across;
                a += mat3x3<f32>(vec3<f32>(d, 0.0, 0.0), vec3<f32>(0.0, d, 0.0), vec3<f32>(0.0, 0.0, d));
                adx += h2 * apply(s, dxi - (work[c.j].xyz - prev[c.j].xyz));
            }
            for (var k = hinge_offsets[i]; k < hinge_offsets[i + 1u]; k++) {
                let ref_ = hinge_refs[k];
                let h4 = ref_ & ~3u;
                let g = hinge_grads[ref_].xyz;
                let c = hinge_grads[h4].w;
                b -= hinge_grads[h4 + 1u].w * g;
                a += mat3x3<f32>(g * (c * g.x), g * (c * g.y), g * (c * g.z));
                adx += (c * hinge_dots[ref_ >> 2u]) * g;
            }
            r = b - adx;
            // The block is symmetric positive definite: its inverse by
            // cofactors. It is m·I plus positive semidefinite terms, so its
            // determinant is at least m³; one below that has cancelled in
            // f32 (a stiff hinge's rank-one term), and the diagonal's
            // inverse preconditions instead (`block_inverse` in cpu/implicit.rs).
            let det = dot(a[0], cross(a[1], a[2]));
            if det >= m * m * m {
                c0 = cross(a[1], a[2]) / det;
                c1 = cross(a[2], a[0]) / det;
                c2 = cross(a[0], a[1]) / det;
            } else {
                c0 = vec3<f32>(1.0 / a[0].x, 0.0, 0.0);
                c1 = vec3<f32>(0.0, 1.0 / a[1].y, 0.0);
                c2 = vec3<f32>(0.0, 0.0, 1.0 / a[2].z);
            }
            z = vec3<f32>(dot(c0, r), dot(c1, r), dot(c2, r));
            rz = dot(r, z);
        }
        dinv[3u * i] = vec4<f32>(c0, 0.0);
        dinv[3u * i + 1u] = vec4<f32>(c1, 0.0);
        dinv[3u * i + 2u] = vec4<f32>(c2, 0.0);
        res[i] = vec4<f32>(r, 0.0);
        pre[i] = vec4<f32>(z, 0.0);
    }
    write_partial(t, rz, wg.x);
}

// This iteration's β = (r·z)ₖ / (r·z)ₖ₋₁ (0 in the first); every lane must call it.
fn beta_of(t: u32) -> f32 {
    let k = cg.iter;
    var beta = 0.0;
    if k > 0u {
        let g = cg.groups;
        let sums = totals(t, vec4<u32>(2u * k * g, 2u * (k - 1u) * g, 0u, 0u));
        if sums.y > 0.0 {
            beta = sums.x / sums.y;
        }
    }
    return beta;
}

// Each hinge's ∇θ·d over its four vertices, once per iteration, for
// `product` to gather (evaluated per vertex, it took four times the reads).
@compute @workgroup_size(64)
fn hinge_dot(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_index) t: u32) {
    let beta = beta_of(t);
    let h = id.x;
    if h >= arrayLength(&hinges) {
        return;
    }
    let v = hinges[h].v;
    var s = dot(hinge_grads[4u * h].xyz, direction_at(v.x, beta));
    s += dot(hinge_grads[4u * h + 1u].xyz, direction_at(v.y, beta));
    s += dot(hinge_grads[4u * h + 2u].xyz, direction_at(v.z, beta));
    s += dot(hinge_grads[4u * h + 3u].xyz, direction_at(v.w, beta));
    hinge_dots[h] = s;
}

@compute @workgroup_size(64)
fn product(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_index) t: u32,
           @builtin(workgroup_id) wg: vec3<u32>) {
    let k = cg.iter;
    let beta = beta_of(t);
    let i = id.x;
    var dq = 0.0;
    if i < p.count {
        let x = prev[i];
        let d = direction_at(i, beta);
        var q = vec3<f32>(0.0);
        if x.w > 0.0 {
            let h2 = p.dt * p.dt;
            q = d / x.w;
            for (var e = offsets[i]; e < offsets[i + 1u]; e++) {
                let a = coef[2u * e];
                let s = Spring(a.xyz, a.w, coef[2u * e + 1u].x, 0.0);
                q += h2 * apply(s, d - direction_at(springs[e].j, beta));
            }
            for (var e = hinge_offsets[i]; e < hinge_offsets[i + 1u]; e++) {
                let ref_ = hinge_refs[e];
                q += (hinge_grads[ref_ & ~3u].w * hinge_dots[ref_ >> 2u]) * hinge_grads[ref_].xyz;
            }
            dq = dot(d, q);
        }
        dir[i] = vec4<f32>(d, 0.0);
        prod[i] = vec4<f32>(q, 0.0);
    }
    write_partial(t, dq, (2u * k + 1u) * cg.groups + wg.x);
}

@compute @workgroup_size(64)
fn update(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_index) t: u32,
          @builtin(workgroup_id) wg: vec3<u32>) {
    let k = cg.iter;
    let g = cg.groups;
    let sums = totals(t, vec4<u32>(2u * k * g, (2u * k + 1u) * g, 0u, 0u));
    let rz = sums.x;
    let dq = sums.y;
    let rz0 = sums.z;
    var alpha = 0.0;
    if dq > 0.0 && rz > cg.tolerance * cg.tolerance * rz0 {
        alpha = rz / dq;
    }
    let i = id.x;
    var rz_next = 0.0;
    if i < p.count {
        let x = work[i];
        work[i] = vec4<f32>(x.xyz + alpha * dir[i].xyz, x.w);
        let r = res[i].xyz - alpha * prod[i].xyz;
        let z = precondition(i, r);
        res[i] = vec4<f32>(r, 0.0);
        pre[i] = vec4<f32>(z, 0.0);
        rz_next = dot(r, z);
    }
    write_partial(t, rz_next, 2u * (k + 1u) * g + wg.x);
}
