//! The offscreen render passes on wgpu: one pipeline per [`Mode`], each
//! `shaders/render/<mode>.wgsl` behind the shared vertex stage
//! `shaders/render/view.wgsl`. A [`Renderer`] holds one scene's surfaces
//! (their triangles, UVs, looks and labels); each [`Renderer::frame`]
//! uploads that frame's positions, normals and velocities and reads one
//! mode's image back.

use c3d_core::camera::{focal_px, HEIGHT, WIDTH};
use c3d_core::glam::{Vec2, Vec3};
use c3d_sim::Gpu;
use wgpu::util::DeviceExt;

use super::{Frame, Mode, RenderError};

/// The shared vertex stage, prepended to every pass.
pub const VIEW: &str = include_str!("../../shaders/render/view.wgsl");

/// Each mode's fragment stage, in [`Mode::ALL`]'s order.
pub const PASSES: [(&str, &str); 5] = [
    ("rgb.wgsl", include_str!("../../shaders/render/rgb.wgsl")),
    ("segm.wgsl", include_str!("../../shaders/render/segm.wgsl")),
    ("depth.wgsl", include_str!("../../shaders/render/depth.wgsl")),
    ("normals.wgsl", include_str!("../../shaders/render/normals.wgsl")),
    ("velocity.wgsl", include_str!("../../shaders/render/velocity.wgsl")),
];

/// The WGSL of one pass: the view stage, then the pass.
pub fn source(mode: Mode) -> String {
    format!("{VIEW}\n{}", PASSES[mode as usize].1)
}

/// Near and far planes, metres: CLOTH3D's camera stands 4.3–5.8 m away.
const NEAR: f32 = 0.05;
const FAR: f32 = 100.0;

/// `View` in shaders/render/view.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ViewUniform {
    pub cam: [f32; 4],
    pub size: [f32; 4],
    pub light: [f32; 4],
    pub albedo: [f32; 4],
    pub label: [u32; 4],
}

/// How a surface is coloured in the RGB pass.
#[derive(Clone, Debug, PartialEq)]
pub enum Look {
    /// A plain colour, linear RGB in 0..1.
    Colour([f32; 3]),
    /// An 8-bit RGB image mapped by the surface's UVs (`<Garment>.png`).
    Pattern { width: u32, height: u32, rgb: Vec<u8> },
}

/// One surface of a scene, fixed over its frames.
#[derive(Clone, Debug)]
pub struct Surface {
    pub faces: Vec<[u32; 3]>,
    /// Per-corner UVs (`uv_faces` indexes `uvs`); empty for none.
    pub uvs: Vec<Vec2>,
    pub uv_faces: Vec<[u32; 3]>,
    pub label: u8,
    pub look: Look,
}

/// The scene's light: a unit vector toward it and its power (info.mat's `pwr`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    pub toward: Vec3,
    pub power: f32,
}

struct SurfaceGpu {
    /// Indices drawn (three per face).
    indices: u32,
    /// Per frame: position, normal, velocity of each drawn vertex.
    vertices: wgpu::Buffer,
    /// Fixed: each drawn vertex's UV, and the faces over the drawn vertices.
    uvs: wgpu::Buffer,
    faces: wgpu::Buffer,
    /// The surface vertex of each drawn vertex.
    source: Vec<u32>,
    bind: wgpu::BindGroup,
}

/// A surface's drawn vertices: one per distinct (vertex, UV) pair of its
/// corners, so a UV seam splits a vertex and nothing else does. Returns
/// each drawn vertex's source vertex and UV (flipped to texture rows, which
/// run down where OBJ's v runs up), and the faces over them.
fn split(s: &Surface) -> (Vec<u32>, Vec<[f32; 2]>, Vec<[u32; 3]>) {
    let mut index = std::collections::HashMap::new();
    let (mut source, mut uvs) = (Vec::new(), Vec::new());
    let faces = s
        .faces
        .iter()
        .enumerate()
        .map(|(k, f)| {
            std::array::from_fn(|c| {
                let t = s.uv_faces.get(k).map_or(u32::MAX, |t| t[c]);
                *index.entry((f[c], t)).or_insert_with(|| {
                    let uv = s.uvs.get(t as usize).copied().unwrap_or(Vec2::ZERO);
                    source.push(f[c]);
                    uvs.push([uv.x, 1.0 - uv.y]);
                    source.len() as u32 - 1
                })
            })
        })
        .collect();
    (source, uvs, faces)
}

/// Floats per drawn vertex and frame: position, normal, velocity.
const STRIDE: usize = 9;

/// Samples per pixel of the RGB pass (multisampled, then resolved, as
/// Blender's renders are antialiased); every map has one sample, so a
/// label, depth or normal is never a blend of two surfaces.
pub const RGB_SAMPLES: u32 = 4;

fn samples(mode: Mode) -> u32 {
    if mode == Mode::Rgb {
        RGB_SAMPLES
    } else {
        1
    }
}

/// Renders one scene, frame by frame, on the GPU.
pub struct Renderer<'g> {
    gpu: &'g Gpu,
    surfaces: Vec<Surface>,
    pipelines: Vec<wgpu::RenderPipeline>,
    uploaded: Vec<SurfaceGpu>,
    /// Depth buffers: one sample, and [`RGB_SAMPLES`].
    depth: [wgpu::TextureView; 2],
}

fn attachment(device: &wgpu::Device, format: wgpu::TextureFormat, samples: u32, copy: bool) -> wgpu::Texture {
    let mut usage = wgpu::TextureUsages::RENDER_ATTACHMENT;
    if copy {
        usage |= wgpu::TextureUsages::COPY_SRC;
    }
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some("c3d attachment"),
        size: wgpu::Extent3d { width: WIDTH, height: HEIGHT, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: samples,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

fn format(mode: Mode) -> wgpu::TextureFormat {
    match mode {
        Mode::Rgb | Mode::Normals => wgpu::TextureFormat::Rgba8Unorm,
        Mode::Segm => wgpu::TextureFormat::R8Uint,
        Mode::Depth => wgpu::TextureFormat::R32Float,
        Mode::Velocity => wgpu::TextureFormat::Rgba32Float,
    }
}

fn bytes_per_pixel(mode: Mode) -> u32 {
    match mode {
        Mode::Rgb | Mode::Normals => 4,
        Mode::Segm => 1,
        Mode::Depth => 4,
        Mode::Velocity => 16,
    }
}

impl<'g> Renderer<'g> {
    /// Compiles the passes and uploads each surface's look, seen from
    /// `camera` (CLOTH3D's camLoc) under `light`.
    pub fn new(gpu: &'g Gpu, surfaces: Vec<Surface>, camera: Vec3, light: Light) -> Result<Self, RenderError> {
        let device = &gpu.device;
        for s in &surfaces {
            if !s.uv_faces.is_empty() && s.uv_faces.len() != s.faces.len() {
                return Err(RenderError::Scene(format!(
                    "surface {} has {} UV faces for {} faces",
                    s.label,
                    s.uv_faces.len(),
                    s.faces.len()
                )));
            }
        }
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        // One layout for every pass, so each surface's bind group serves all.
        let visible = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("c3d view"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: visible,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: visible,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: visible,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("c3d render"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipelines: Vec<wgpu::RenderPipeline> = Mode::ALL
            .iter()
            .map(|&mode| {
                let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some(PASSES[mode as usize].0),
                    source: wgpu::ShaderSource::Wgsl(source(mode).into()),
                });
                let moving = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3];
                let fixed = wgpu::vertex_attr_array![3 => Float32x2];
                device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some(PASSES[mode as usize].0),
                    layout: Some(&pipeline_layout),
                    vertex: wgpu::VertexState {
                        module: &module,
                        entry_point: Some("vs"),
                        compilation_options: Default::default(),
                        buffers: &[
                            Some(wgpu::VertexBufferLayout {
                                array_stride: (STRIDE * 4) as u64,
                                step_mode: wgpu::VertexStepMode::Vertex,
                                attributes: &moving,
                            }),
                            Some(wgpu::VertexBufferLayout {
                                array_stride: 8,
                                step_mode: wgpu::VertexStepMode::Vertex,
                                attributes: &fixed,
                            }),
                        ],
                    },
                    primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
                    depth_stencil: Some(wgpu::DepthStencilState {
                        format: wgpu::TextureFormat::Depth32Float,
                        depth_write_enabled: Some(true),
                        depth_compare: Some(wgpu::CompareFunction::Less),
                        stencil: Default::default(),
                        bias: Default::default(),
                    }),
                    multisample: wgpu::MultisampleState { count: samples(mode), ..Default::default() },
                    fragment: Some(wgpu::FragmentState {
                        module: &module,
                        entry_point: Some("fs"),
                        compilation_options: Default::default(),
                        targets: &[Some(wgpu::ColorTargetState {
                            format: format(mode),
                            blend: None,
                            write_mask: wgpu::ColorWrites::ALL,
                        })],
                    }),
                    multiview_mask: None,
                    cache: None,
                })
            })
            .collect();
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("c3d pattern"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let focal = focal_px();
        let mut uploaded = Vec::with_capacity(surfaces.len());
        for s in &surfaces {
            let (albedo, (w, h, rgb)) = match &s.look {
                Look::Colour(c) => ([c[0], c[1], c[2], 0.0], (1, 1, vec![255u8; 3])),
                Look::Pattern { width, height, rgb } => ([1.0, 1.0, 1.0, 1.0], (*width, *height, rgb.clone())),
            };
            if rgb.len() != 3 * (w * h) as usize {
                return Err(RenderError::Scene(format!("surface {}'s pattern is not {w} × {h} RGB", s.label)));
            }
            // Colours are display values, as the PNG and info.mat's `data`
            // hold them, and the target stores what the pass writes: no
            // sRGB conversion on either side.
            let rgba: Vec<u8> = rgb.chunks_exact(3).flat_map(|c| [c[0], c[1], c[2], 255]).collect();
            let texture = device.create_texture_with_data(
                &gpu.queue,
                &wgpu::TextureDescriptor {
                    label: Some("c3d pattern"),
                    size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format: wgpu::TextureFormat::Rgba8Unorm,
                    usage: wgpu::TextureUsages::TEXTURE_BINDING,
                    view_formats: &[],
                },
                wgpu::util::TextureDataOrder::LayerMajor,
                &rgba,
            );
            let uniform = ViewUniform {
                cam: [camera.x, camera.y, camera.z, focal],
                size: [WIDTH as f32, HEIGHT as f32, NEAR, FAR],
                light: [light.toward.x, light.toward.y, light.toward.z, light.power],
                albedo,
                label: [u32::from(s.label), 0, 0, 0],
            };
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("c3d view"),
                contents: bytemuck::bytes_of(&uniform),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let view = texture.create_view(&Default::default());
            let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("c3d surface"),
                layout: &layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: buffer.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&view) },
                    wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(&sampler) },
                ],
            });
            let (source, uvs, faces) = split(s);
            let vertices = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("c3d vertices"),
                size: (source.len() * STRIDE * 4).max(16) as u64,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let fixed = |label, contents: &[u8], usage| {
                let mut padded = contents.to_vec();
                padded.resize(contents.len().max(16), 0);
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: &padded,
                    usage,
                })
            };
            let uvs = fixed("c3d uvs", bytemuck::cast_slice(&uvs), wgpu::BufferUsages::VERTEX);
            let indices = 3 * faces.len() as u32;
            let faces = fixed("c3d faces", bytemuck::cast_slice(&faces), wgpu::BufferUsages::INDEX);
            uploaded.push(SurfaceGpu { indices, vertices, uvs, faces, source, bind });
        }
        let depth = [1, RGB_SAMPLES]
            .map(|n| attachment(device, wgpu::TextureFormat::Depth32Float, n, false).create_view(&Default::default()));
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(RenderError::Gpu(e.to_string()));
        }
        Ok(Renderer { gpu, surfaces, pipelines, uploaded, depth })
    }

    /// Renders one frame in `mode`: `positions[s]` and `velocities[s]` are
    /// surface s's vertices (world, metres and m/s). [`Renderer::upload`]
    /// then [`Renderer::render`].
    pub fn frame(&self, positions: &[&[Vec3]], velocities: &[&[Vec3]], mode: Mode) -> Result<Frame, RenderError> {
        self.upload(positions, velocities)?;
        self.render(mode)
    }

    /// The scene's surfaces, as given to [`Renderer::new`].
    pub fn surfaces(&self) -> &[Surface] {
        &self.surfaces
    }

    /// Sets the frame every following [`Renderer::render`] draws.
    pub fn upload(&self, positions: &[&[Vec3]], velocities: &[&[Vec3]]) -> Result<(), RenderError> {
        if positions.len() != self.surfaces.len() || velocities.len() != self.surfaces.len() {
            return Err(RenderError::Scene(format!(
                "{} position and {} velocity arrays for {} surfaces",
                positions.len(),
                velocities.len(),
                self.surfaces.len()
            )));
        }
        for ((s, up), (p, v)) in self.surfaces.iter().zip(&self.uploaded).zip(positions.iter().zip(velocities)) {
            if p.len() != v.len() || s.faces.iter().flatten().any(|&i| i as usize >= p.len()) {
                return Err(RenderError::Scene(format!(
                    "surface {}: {} positions and {} velocities do not cover its faces",
                    s.label,
                    p.len(),
                    v.len()
                )));
            }
            self.gpu.queue.write_buffer(&up.vertices, 0, bytemuck::cast_slice(&moving(s, &up.source, p, v)));
        }
        Ok(())
    }

    /// Draws the uploaded frame in `mode` and reads the image back.
    pub fn render(&self, mode: Mode) -> Result<Frame, RenderError> {
        let (gpu, device) = (self.gpu, &self.gpu.device);
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let target = attachment(device, format(mode), 1, true);
        let view = target.create_view(&Default::default());
        let multi = (samples(mode) > 1)
            .then(|| attachment(device, format(mode), samples(mode), false).create_view(&Default::default()));
        // Rows are padded to wgpu's copy alignment (256 bytes).
        let row = WIDTH * bytes_per_pixel(mode);
        let padded = row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("c3d readback"),
            size: u64::from(padded * HEIGHT),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some(PASSES[mode as usize].0),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: multi.as_ref().unwrap_or(&view),
                    depth_slice: None,
                    resolve_target: multi.as_ref().map(|_| &view),
                    ops: wgpu::Operations { load: wgpu::LoadOp::Clear(background(mode)), store: wgpu::StoreOp::Store },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.depth[usize::from(samples(mode) > 1)],
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                    stencil_ops: None,
                }),
                ..Default::default()
            });
            pass.set_pipeline(&self.pipelines[mode as usize]);
            for up in self.uploaded.iter().filter(|u| u.indices > 0) {
                pass.set_bind_group(0, &up.bind, &[]);
                pass.set_vertex_buffer(0, up.vertices.slice(..));
                pass.set_vertex_buffer(1, up.uvs.slice(..));
                pass.set_index_buffer(up.faces.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..up.indices, 0, 0..1);
            }
        }
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &target,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &readback,
                layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(padded), rows_per_image: None },
            },
            wgpu::Extent3d { width: WIDTH, height: HEIGHT, depth_or_array_layers: 1 },
        );
        gpu.queue.submit([encoder.finish()]);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(RenderError::Gpu(e.to_string()));
        }
        let slice = readback.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        gpu.wait();
        let lost = |e: &dyn std::fmt::Display| RenderError::Gpu(format!("readback failed: {e}"));
        rx.recv().map_err(|e| lost(&e))?.map_err(|e| lost(&e))?;
        let mapped = slice.get_mapped_range().map_err(|e| lost(&e))?;
        let mut bytes = Vec::with_capacity((row * HEIGHT) as usize);
        for r in 0..HEIGHT as usize {
            bytes.extend_from_slice(&mapped[r * padded as usize..r * padded as usize + row as usize]);
        }
        drop(mapped);
        readback.unmap();
        Ok(match mode {
            Mode::Rgb => Frame::Rgb(bytes.chunks_exact(4).flat_map(|c| [c[0], c[1], c[2]]).collect()),
            Mode::Normals => Frame::Normals(bytes.chunks_exact(4).flat_map(|c| [c[0], c[1], c[2]]).collect()),
            Mode::Segm => Frame::Segm(bytes),
            Mode::Depth => Frame::Depth(bytemuck::pod_collect_to_vec(&bytes)),
            Mode::Velocity => Frame::Velocity(
                bytemuck::pod_collect_to_vec::<u8, [f32; 4]>(&bytes)
                    .into_iter()
                    .map(|v| (v[3] > 0.5).then(|| Vec3::new(v[0], v[1], v[2])))
                    .collect(),
            ),
        })
    }
}

/// What each mode's target is cleared to: the RGB background is a mid
/// grey, every other map is 0 where nothing is hit.
fn background(mode: Mode) -> wgpu::Color {
    match mode {
        Mode::Rgb => wgpu::Color { r: 0.5, g: 0.5, b: 0.5, a: 1.0 },
        _ => wgpu::Color::TRANSPARENT,
    }
}

/// This frame's position, normal and velocity of each drawn vertex.
fn moving(s: &Surface, source: &[u32], p: &[Vec3], v: &[Vec3]) -> Vec<f32> {
    let normals = c3d_core::body::vertex_normals(p, &s.faces);
    let mut out = Vec::with_capacity(source.len() * STRIDE);
    for &i in source {
        let i = i as usize;
        out.extend_from_slice(&[
            p[i].x,
            p[i].y,
            p[i].z,
            normals[i].x,
            normals[i].y,
            normals[i].z,
            v[i].x,
            v[i].y,
            v[i].z,
        ]);
    }
    out
}
