//! Host side of `shaders/integrate.wgsl`: the predict substep.

use c3d_core::glam::{Vec3, Vec4};
use wgpu::util::DeviceExt;

use crate::device::{DeviceError, Gpu};
use crate::shaders;

/// Vertices per workgroup; keep equal to `@workgroup_size` in the shader.
pub const WORKGROUP: u32 = 64;

/// Uniforms of one dispatch.
/// Keep in sync with `IntegrateParams` in shaders/integrate.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct IntegrateParams {
    /// Gravity, m/s².
    pub gravity: [f32; 3],
    /// Substep length, s.
    pub dt: f32,
    /// Number of vertices.
    pub count: u32,
    pub _pad: [u32; 3],
}

impl IntegrateParams {
    pub fn new(gravity: Vec3, dt: f32, count: u32) -> Self {
        IntegrateParams { gravity: gravity.to_array(), dt, count, _pad: [0; 3] }
    }
}

/// The compiled predict pipeline; build once per device.
#[derive(Debug)]
pub struct Integrator {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
}

/// Vertex state on the GPU: positions (w = inverse mass, 0 = pinned) and
/// velocities, plus the uniform buffer and bind group that use them.
#[derive(Debug)]
pub struct Particles {
    positions: wgpu::Buffer,
    velocities: wgpu::Buffer,
    params: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    count: u32,
}

impl Integrator {
    pub fn new(gpu: &Gpu) -> Self {
        let module = gpu.device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(shaders::INTEGRATE.name),
            source: wgpu::ShaderSource::Wgsl(shaders::INTEGRATE.source()),
        });
        let pipeline = gpu.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("integrate"),
            layout: None,
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        let layout = pipeline.get_bind_group_layout(0);
        Integrator { pipeline, layout }
    }

    /// Uploads vertex state. `positions` and `velocities` have equal length.
    pub fn upload(&self, gpu: &Gpu, positions: &[Vec4], velocities: &[Vec4]) -> Particles {
        assert_eq!(positions.len(), velocities.len(), "one velocity per position");
        let storage = |label, data: &[Vec4]| {
            // A binding can't be empty: give an empty set one unused vertex.
            let data = if data.is_empty() { &[Vec4::ZERO][..] } else { data };
            gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::cast_slice(data),
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
            })
        };
        let positions_buf = storage("positions", positions);
        let velocities_buf = storage("velocities", velocities);
        let params = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("integrate params"),
            size: std::mem::size_of::<IntegrateParams>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("integrate"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: params.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: positions_buf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: velocities_buf.as_entire_binding() },
            ],
        });
        Particles {
            positions: positions_buf,
            velocities: velocities_buf,
            params,
            bind_group,
            count: positions.len() as u32,
        }
    }

    /// Runs `substeps` predict substeps of `dt` seconds in one submission.
    /// The uniforms are written once for all of them.
    pub fn run(&self, gpu: &Gpu, particles: &Particles, gravity: Vec3, dt: f32, substeps: u32) {
        let params = IntegrateParams::new(gravity, dt, particles.count);
        gpu.queue.write_buffer(&particles.params, 0, bytemuck::bytes_of(&params));
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &particles.bind_group, &[]);
            for _ in 0..substeps {
                pass.dispatch_workgroups(particles.count.div_ceil(WORKGROUP), 1, 1);
            }
        }
        gpu.queue.submit([encoder.finish()]);
    }
}

impl Particles {
    pub fn len(&self) -> usize {
        self.count as usize
    }

    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Reads positions and velocities back.
    pub fn download(&self, gpu: &Gpu) -> Result<(Vec<Vec4>, Vec<Vec4>), DeviceError> {
        if self.count == 0 {
            return Ok((Vec::new(), Vec::new()));
        }
        let size = u64::from(self.count) * 16;
        let read = |b| gpu.read_buffer(b, size).map(|bytes| bytemuck::pod_collect_to_vec(&bytes));
        Ok((read(&self.positions)?, read(&self.velocities)?))
    }
}
