// A body attachment's position: body triangle t = (p0, p1, p2) (`a.w` = t),
// and the attachment's foot in its plane at p0 + u (p1 - p0) + v (p2 - p0)
// (`a.xy` = (u, v), unclamped), raised by `a.z` along the triangle's unit
// normal. The triangle is the body's nearest to the attached cloth vertex
// when it was attached, so the attachment moves with the skin beneath it:
// neighbouring attachments stay as far apart as the skin between them is
// stretched, and turn with it. Needs `tris` and `body_at(v)` (the body's
// vertex v at this substep). CPU twin: crates/c3d-sim/src/cpu/solver.rs
// `attached`.
fn attached(a: vec4<f32>) -> vec3<f32> {
    let t = tris[u32(a.w)];
    let p0 = body_at(t[0]);
    let e1 = body_at(t[1]) - p0;
    let e2 = body_at(t[2]) - p0;
    let n = normalize(cross(e1, e2));
    return p0 + e1 * a.x + e2 * a.y + n * a.z;
}
