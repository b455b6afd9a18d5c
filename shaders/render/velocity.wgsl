// Velocity pass: the surface's 3D velocity (m/s; per vertex from the
// neighbouring frames, interpolated over the triangle) in the view frame
// (x right, y up, z toward the camera); w is 1 where a surface is hit.

@fragment
fn fs(i: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(to_view(i.velocity), 1.0);
}
