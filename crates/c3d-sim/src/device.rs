//! Choosing and opening the GPU.
//!
//! c3d prefers a real GPU and falls back to a software one (Mesa's lavapipe,
//! which is how CI runs every kernel). `WGPU_BACKEND` restricts the backends
//! searched; `C3D_ADAPTER` picks an adapter whose name contains the given
//! text, for machines with several GPUs.

use std::fmt;

/// What c3d reports about the adapter it chose.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AdapterSummary {
    pub name: String,
    /// `Vulkan`, `Metal`, `Dx12` or `Gl`.
    pub backend: String,
    /// `DiscreteGpu`, `IntegratedGpu`, `VirtualGpu`, `Cpu` or `Other`.
    pub device_type: String,
    pub driver: String,
}

impl AdapterSummary {
    fn of(info: &wgpu::AdapterInfo) -> Self {
        AdapterSummary {
            name: info.name.clone(),
            backend: format!("{:?}", info.backend),
            device_type: format!("{:?}", info.device_type),
            driver: [info.driver.as_str(), info.driver_info.as_str()]
                .iter()
                .filter(|s| !s.is_empty())
                .copied()
                .collect::<Vec<_>>()
                .join(" "),
        }
    }
}

impl AdapterSummary {
    /// A software rasteriser (lavapipe, llvmpipe's GL, SwiftShader): there
    /// the solver's CPU twin is faster (`cargo bench --bench solver`).
    pub fn is_software(&self) -> bool {
        self.device_type == "Cpu"
    }
}

impl fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (backend {}, type {}", self.name, self.backend, self.device_type)?;
        if !self.driver.is_empty() {
            write!(f, ", driver {}", self.driver)?;
        }
        f.write_str(")")
    }
}

#[derive(Debug, thiserror::Error)]
pub enum DeviceError {
    #[error(
        "no GPU adapter found (no Vulkan, Metal, DX12 or GL device); on a machine without a GPU install \
         Mesa's software Vulkan driver: apt-get install mesa-vulkan-drivers libvulkan1"
    )]
    NoAdapter,
    #[error("no adapter's name contains C3D_ADAPTER={wanted:?}; available: {available}")]
    NoMatchingAdapter { wanted: String, available: String },
    #[error(
        "{adapter} offers {have} storage buffers per shader stage and the solver's shaders bind \
         up to {need}: use a Vulkan, Metal or DX12 adapter (apt-get install mesa-vulkan-drivers \
         libvulkan1 for lavapipe) or --backend cpu"
    )]
    TooFewStorageBuffers { adapter: AdapterSummary, have: u32, need: u32 },
    #[error("GPU readback failed (device lost?): {0}")]
    Readback(String),
    #[error("could not open {adapter}: {source}")]
    RequestDevice {
        adapter: AdapterSummary,
        #[source]
        source: Box<wgpu::RequestDeviceError>,
    },
}

/// An open device and its queue.
#[derive(Debug)]
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter: AdapterSummary,
}

/// Lower is better: real GPUs first, then software; native APIs before GL.
fn preference(info: &wgpu::AdapterInfo) -> (u8, u8) {
    let device = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    };
    let backend = match info.backend {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 0,
        _ => 1,
    };
    (device, backend)
}

impl Gpu {
    /// Opens the preferred adapter (see the module docs).
    pub fn new() -> Result<Gpu, DeviceError> {
        pollster::block_on(Self::open(std::env::var("C3D_ADAPTER").ok()))
    }

    async fn open(wanted: Option<String>) -> Result<Gpu, DeviceError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let mut adapters = instance.enumerate_adapters(wgpu::Backends::all()).await;
        if adapters.is_empty() {
            return Err(DeviceError::NoAdapter);
        }
        if let Some(wanted) = wanted.filter(|w| !w.is_empty()) {
            let available: Vec<String> =
                adapters.iter().map(|a| AdapterSummary::of(&a.get_info()).to_string()).collect();
            let needle = wanted.to_lowercase();
            adapters.retain(|a| a.get_info().name.to_lowercase().contains(&needle));
            if adapters.is_empty() {
                return Err(DeviceError::NoMatchingAdapter { wanted, available: available.join("; ") });
            }
        }
        adapters.sort_by_key(|a| preference(&a.get_info()));
        let adapter = adapters.swap_remove(0);
        let summary = AdapterSummary::of(&adapter.get_info());
        let descriptor = wgpu::DeviceDescriptor {
            label: Some("c3d"),
            // Everything the adapter offers, so large garments fit real GPUs;
            // no optional features (no float atomics, no f16): real GPUs
            // don't all have them.
            required_limits: adapter.limits(),
            ..Default::default()
        };
        let (device, queue) = adapter
            .request_device(&descriptor)
            .await
            .map_err(|source| DeviceError::RequestDevice { adapter: summary.clone(), source: Box::new(source) })?;
        Ok(Gpu { device, queue, adapter: summary })
    }

    /// Whether this device can run the solver's shaders: it must offer
    /// [`crate::shaders::STORAGE_BUFFERS`] storage buffers per stage, which
    /// llvmpipe's GL does not (wgpu then panics building the first
    /// layout past its limit, collide.wgsl's).
    pub fn check_solver(&self) -> Result<(), DeviceError> {
        let (have, need) = (self.device.limits().max_storage_buffers_per_shader_stage, crate::shaders::STORAGE_BUFFERS);
        if have < need {
            return Err(DeviceError::TooFewStorageBuffers { adapter: self.adapter.clone(), have, need });
        }
        Ok(())
    }

    /// Blocks until all submitted work is done.
    pub fn wait(&self) {
        // Waiting without a timeout fails only if the device is lost, which
        // the next use of the device reports.
        let _ = self.device.poll(wgpu::PollType::Wait { submission_index: None, timeout: None });
    }

    /// Copies `size` bytes of a storage buffer back to the CPU.
    pub fn read_buffer(&self, buffer: &wgpu::Buffer, size: u64) -> Result<Vec<u8>, DeviceError> {
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("c3d readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = self.device.create_command_encoder(&Default::default());
        encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, size);
        self.queue.submit([encoder.finish()]);
        let slice = staging.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.wait();
        let lost = |e: &dyn fmt::Display| DeviceError::Readback(e.to_string());
        rx.recv().map_err(|e| lost(&e))?.map_err(|e| lost(&e))?;
        let bytes = slice.get_mapped_range().map_err(|e| lost(&e))?.to_vec();
        staging.unmap();
        Ok(bytes)
    }
}
