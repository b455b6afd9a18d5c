// RGB pass: each surface in its albedo (or its pattern image through its
// UVs), lit by info.mat's light: an ambient term plus Lambert's, scaled by
// the light's power (CLOTH3D's suns have pwr 3).

@fragment
fn fs(i: VertexOut) -> @location(0) vec4<f32> {
    let n = facing_normal(i);
    let sampled = textureSample(pattern, pattern_sampler, i.uv).rgb;
    let albedo = select(view.albedo.rgb, sampled, view.albedo.w > 0.5);
    let lit = 0.35 + 0.25 * view.light.w * max(dot(n, view.light.xyz), 0.0);
    return vec4<f32>(clamp(albedo * lit, vec3<f32>(0.0), vec3<f32>(1.0)), 1.0);
}
