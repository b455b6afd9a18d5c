// A body attachment's position: `a.xyz` is the offset in the frame of body
// triangle t at its corner k (`a.w` = 3t + k): origin the corner's vertex,
// e1 along the edge to the next corner, n the triangle's normal, e2 = n x e1.
// The offset turns with the body. Needs `tris` and `body_at(v)` (the body's
// vertex v at this substep). CPU twin: crates/c3d-sim/src/cpu/solver.rs
// `attached`.
fn attached(a: vec4<f32>) -> vec3<f32> {
    let code = u32(a.w);
    let t = tris[code / 3u];
    let k = code % 3u;
    let b = body_at(t[k]);
    let c = body_at(t[(k + 1u) % 3u]);
    let d = body_at(t[(k + 2u) % 3u]);
    let e1 = normalize(c - b);
    let n = normalize(cross(c - b, d - b));
    return b + e1 * a.x + cross(n, e1) * a.y + n * a.z;
}
