// Segmentation pass: the surface's label (0 is the background, which the
// pass clears to; 1 the body; 2, 3, ... the garments in info.mat's order).

@fragment
fn fs(i: VertexOut) -> @location(0) vec4<u32> {
    return vec4<u32>(view.label.x, 0u, 0u, 0u);
}
