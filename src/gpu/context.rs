//! Headless wgpu device setup (Vulkan), with a clear error when no adapter exists.

use thiserror::Error;

/// Why no GPU context could be made.
#[derive(Debug, Error)]
pub enum GpuError {
    #[error(
        "no GPU adapter found (Vulkan): {0}. Install a Vulkan driver (e.g. mesa-vulkan-drivers \
        for lavapipe) or use --backend cpu"
    )]
    NoAdapter(String),
    #[error("the adapter '{adapter}' refused a device: {reason}")]
    NoDevice { adapter: String, reason: String },
    #[error("GPU buffer readback failed: {0}")]
    Readback(String),
    #[error("cannot fly this batch: {0}")]
    Input(String),
    #[error("the {what} shader was refused by the device: {message}")]
    Shader { what: String, message: String },
}

impl GpuContext {
    /// Build a compute pipeline from WGSL source, turning a validation or compile error into
    /// `GpuError::Shader` (wgpu would otherwise report it through its panicking handler).
    pub fn compute_pipeline(
        &self,
        what: &str,
        source: &str,
        entry: &str,
    ) -> Result<wgpu::ComputePipeline, GpuError> {
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(what),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
        let pipeline = self
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(what),
                layout: None,
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            });
        match pollster::block_on(scope.pop()) {
            None => Ok(pipeline),
            Some(e) => Err(GpuError::Shader {
                what: what.into(),
                message: e.to_string(),
            }),
        }
    }
}

/// A device and queue on one adapter, and what we know about that adapter.
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    /// The adapter offers 64-bit floats in shaders (wgpu SHADER_F64), and the device has them on.
    pub shader_f64: bool,
    pub limits: wgpu::Limits,
}

impl GpuContext {
    /// Open the highest-performance Vulkan adapter, headless.
    pub fn new() -> Result<Self, GpuError> {
        ensure_runtime_dir();
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = wgpu::Backends::VULKAN;
        let instance = wgpu::Instance::new(desc);
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            ..Default::default()
        }))
        .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        let shader_f64 = adapter.features().contains(wgpu::Features::SHADER_F64);
        let mut features = wgpu::Features::empty();
        if shader_f64 {
            features |= wgpu::Features::SHADER_F64;
        }
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("ascentmc"),
            required_features: features,
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::NoDevice {
            adapter: info.name.clone(),
            reason: e.to_string(),
        })?;
        Ok(GpuContext {
            device,
            queue,
            info,
            shader_f64,
            limits,
        })
    }

    /// One line naming the adapter, its driver and type, for logs and test output.
    pub fn adapter_line(&self) -> String {
        format!(
            "{} ({:?}, driver {} {}, backend {:?}, shader_f64 {})",
            self.info.name,
            self.info.device_type,
            self.info.driver,
            self.info.driver_info,
            self.info.backend,
            self.shader_f64
        )
    }

    /// The adapter and the limits the engine sizes its batches and workgroups by, as JSON.
    pub fn adapter_json(&self) -> serde_json::Value {
        let l = &self.limits;
        serde_json::json!({
            "name": self.info.name,
            "device_type": format!("{:?}", self.info.device_type),
            "driver": self.info.driver,
            "driver_info": self.info.driver_info,
            "backend": format!("{:?}", self.info.backend),
            "shader_f64": self.shader_f64,
            "max_compute_invocations_per_workgroup": l.max_compute_invocations_per_workgroup,
            "max_compute_workgroup_size_x": l.max_compute_workgroup_size_x,
            "max_compute_workgroups_per_dimension": l.max_compute_workgroups_per_dimension,
            "max_storage_buffer_binding_size": l.max_storage_buffer_binding_size,
            "max_buffer_size": l.max_buffer_size,
        })
    }

    /// Whether this adapter is a software rasteriser (lavapipe and the like).
    pub(crate) fn is_software(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// Copy a storage buffer back to the host (blocking).
    pub(crate) fn read_buffer<T: bytemuck::Pod>(
        &self,
        src: &wgpu::Buffer,
        len: usize,
    ) -> Result<Vec<T>, GpuError> {
        let size = (len * std::mem::size_of::<T>()) as u64;
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("readback"),
            });
        enc.copy_buffer_to_buffer(src, 0, &staging, 0, size);
        self.queue.submit([enc.finish()]);
        let slice = staging.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        rx.recv()
            .map_err(|e| GpuError::Readback(e.to_string()))?
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        let data = slice
            .get_mapped_range()
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        let out = bytemuck::cast_slice(&data).to_vec();
        drop(data);
        staging.unmap();
        Ok(out)
    }
}

/// Mesa complains on every instance when XDG_RUNTIME_DIR is unset; give it a private one.
fn ensure_runtime_dir() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let dir = std::env::temp_dir().join(format!("ascentmc-xdg-{}", std::process::id()));
        if std::fs::create_dir_all(&dir).is_ok() {
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
            }
            std::env::set_var("XDG_RUNTIME_DIR", &dir);
        }
    }
}
