// The strain limit's one Jacobi pass at vertex i (Provot 1995): x (its
// `work` position, inverse mass w) moved by the mean correction of its
// stretch edges longer than (1 + max_stretch) × rest, against the other
// ends' `work` positions. Used by collide.wgsl and limit.wgsl, which
// declare `p`, `work`, `stretch_offsets` and `stretch_edges`.
// CPU twin: `strain_limit` in crates/c3d-sim/src/cpu/solver.rs.
fn strain_limit(i: u32, x: vec3<f32>, w: f32) -> vec3<f32> {
    if p.max_stretch <= 0.0 {
        return x;
    }
    var sum = vec3<f32>(0.0);
    var count = 0u;
    for (var k = stretch_offsets[i]; k < stretch_offsets[i + 1u]; k++) {
        let e = stretch_edges[k];
        let other = work[e.x];
        let longest = (1.0 + p.max_stretch) * bitcast<f32>(e.y);
        let d = other.xyz - x;
        let len = length(d);
        if len > longest {
            sum += d * ((len - longest) / len * w / (w + other.w));
            count += 1u;
        }
    }
    if count == 0u {
        return x;
    }
    return x + sum / f32(count);
}
