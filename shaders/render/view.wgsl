// Shared by every render pass (shaders/render/*.wgsl): the kit's camera and
// the vertex stage. The Rust side (src/render/gpu.rs) prepends this file to
// each pass's fragment stage; keep `View` in sync with `ViewUniform` there.
//
// The camera is CLOTH3D's: it stands at camLoc and looks along -X with Z
// up; camera space is (right, down, forward) = (y, -z, -x) of the offset
// from camLoc, and a point lands on pixel f * (x, y) / z + (W, H) / 2.

struct View {
    // camLoc (world, metres) and the focal length in pixels.
    cam: vec4<f32>,
    // Width and height in pixels, near and far planes in metres.
    size: vec4<f32>,
    // Unit vector toward the light (world) and its power.
    light: vec4<f32>,
    // The surface's albedo, and 1 in w where its texture is sampled.
    albedo: vec4<f32>,
    // The surface's segmentation label in x.
    label: vec4<u32>,
}

@group(0) @binding(0) var<uniform> view: View;
@group(0) @binding(1) var pattern: texture_2d<f32>;
@group(0) @binding(2) var pattern_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) velocity: vec3<f32>,
    @location(3) uv: vec2<f32>,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) velocity: vec3<f32>,
    @location(3) uv: vec2<f32>,
    // Distance along the view axis, metres.
    @location(4) depth: f32,
}

@vertex
fn vs(v: VertexIn) -> VertexOut {
    let d = v.position - view.cam.xyz;
    let c = vec3<f32>(d.y, -d.z, -d.x);
    let f = view.cam.w;
    let near = view.size.z;
    let far = view.size.w;
    var o: VertexOut;
    // NDC x right, y up; depth 0 at the near plane and 1 at the far one.
    o.clip = vec4<f32>(f * c.x / (0.5 * view.size.x), -f * c.y / (0.5 * view.size.y), far / (far - near) * (c.z - near), c.z);
    o.world = v.position;
    o.normal = v.normal;
    o.velocity = v.velocity;
    o.uv = v.uv;
    o.depth = c.z;
    return o;
}

// The unit normal turned toward the camera (cloth is seen from both sides).
fn facing_normal(i: VertexOut) -> vec3<f32> {
    let l = length(i.normal);
    var n = vec3<f32>(0.0, 0.0, 0.0);
    if l > 0.0 {
        n = i.normal / l;
    }
    if dot(n, view.cam.xyz - i.world) < 0.0 {
        n = -n;
    }
    return n;
}

// A world vector in the view frame the normal and velocity maps use:
// x right, y up, z toward the camera.
fn to_view(w: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(w.y, w.z, w.x);
}
