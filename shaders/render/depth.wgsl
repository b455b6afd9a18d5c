// Depth pass: the distance along the view axis in metres (0 where nothing
// is hit). Perspective-correct interpolation makes it exact on a plane.

@fragment
fn fs(i: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(i.depth, 0.0, 0.0, 0.0);
}
