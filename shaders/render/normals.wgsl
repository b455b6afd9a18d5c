// Normals pass: the unit normal facing the camera, in the view frame
// (x right, y up, z toward the camera), mapped from [-1, 1] to [0, 1].

@fragment
fn fs(i: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(0.5 * to_view(facing_normal(i)) + 0.5, 1.0);
}
