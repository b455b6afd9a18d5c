// Substep stage 1 of 3 (predict → stretch constraints → bending + collide),
// with the previous substep's finalize folded in so that each substep reads
// and writes the vertex arrays once less (one dispatch fewer on lavapipe).
// If `FINALIZE_FIRST` is set, the velocity is first derived from the settled
// positions of the previous substep and damped (as finalize.wgsl does).
// Then the position is saved, gravity and air drag act on the velocity, and
// each free vertex moves by it into `work`. Pinned vertices (w = 0) stay,
// unless they are attached to a body vertex: then they follow it
// (interpolated within the frame) at an offset held in the frame of one of
// its triangles, so that it turns as the body turns.
// The same dispatch also interpolates the body's vertices for this substep
// into `body_now` (one thread per body vertex), which collide.wgsl reads.
// CPU twin: crates/c3d-sim/src/cpu/solver.rs `predict`.

#import step_params

@group(0) @binding(0) var<uniform> p: StepParams;
@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> prev: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> vel: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> work: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> body_from: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> body_to: array<vec4<f32>>;
// xy = barycentric (u, v) on body triangle w's plane, z = height above it
// (see `attached`), or w = -1 if not attached.
@group(0) @binding(7) var<storage, read> attach: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> body_now: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read> tris: array<vec4<u32>>;

fn body_at(v: u32) -> vec3<f32> {
    return mix(body_from[v].xyz, body_to[v].xyz, p.alpha);
}

#import attach

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i < p.body_vertices {
        body_now[i] = vec4<f32>(mix(body_from[i].xyz, body_to[i].xyz, p.alpha), 0.0);
    }
    if i >= p.count {
        return;
    }
    let x = pos[i];
    var v = vel[i].xyz;
    if (p.flags & FINALIZE_FIRST) != 0u {
        v = (x.xyz - prev[i].xyz) / p.dt / (1.0 + p.damping * p.dt);
    }
    prev[i] = x;
    if x.w == 0.0 {
        vel[i] = vec4<f32>(0.0);
        let a = attach[i];
        if a.w >= 0.0 {
            work[i] = vec4<f32>(attached(a), 0.0);
        } else {
            work[i] = x;
        }
        return;
    }
    // The solve (implicit.wgsl) takes this velocity, with gravity; it
    // starts from the motion without gravity's kick. A cloth that hangs or
    // rests is then already at its answer, and a falling one's fall is the
    // one even motion, which the first CG iteration finds whole. Starting
    // from the fall, the few iterations left part of every substep's fall
    // in the slow modes of a held cloth: a 1 m cotton strip at 1 cm hung
    // 4.4 mm where its weight stretches it 0.65 mm, and a denim strip over
    // a ledge drooped 78° where Peirce says 41.5°.
    let coast = v / (1.0 + p.drag * p.dt);
    v = (v + p.gravity * p.dt) / (1.0 + p.drag * p.dt);
    vel[i] = vec4<f32>(v, 0.0);
    work[i] = vec4<f32>(x.xyz + coast * p.dt, x.w);
}
