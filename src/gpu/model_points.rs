//! The model smoke kernel (shaders/model_points.wgsl): evaluates the atmosphere and
//! aerodynamics at many flight conditions on the GPU, to hold the WGSL model to the Rust one.

use super::context::{GpuContext, GpuError};
use super::prelude;
use crate::model::{Stage, Vehicle};
use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

/// The vehicle parameters as the smoke kernel sees them (WGSL `VehicleParams`, shaders/model_points.wgsl):
/// eight f32, 32 bytes, same field order.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct VehicleParamsGpu {
    pub cl_scale: f32,
    pub cd_scale: f32,
    pub cm_scale: f32,
    pub density_scale: f32,
    pub moment_arm: f32,
    pub thrust_scale: f32,
    pub exhaust_velocity_scale: f32,
    pub iyy_scale: f32,
    /// Every stage's data (prelude::stage_values), four to a row.
    pub sd: [[f32; 4]; prelude::SD_ROWS],
}

impl From<&Vehicle> for VehicleParamsGpu {
    fn from(v: &Vehicle) -> Self {
        VehicleParamsGpu {
            cl_scale: v.cl_scale as f32,
            cd_scale: v.cd_scale as f32,
            cm_scale: v.cm_scale as f32,
            density_scale: v.density_scale as f32,
            moment_arm: v.moment_arm as f32,
            thrust_scale: v.thrust_scale as f32,
            exhaust_velocity_scale: v.exhaust_velocity_scale as f32,
            iyy_scale: v.iyy_scale as f32,
            sd: {
                let mut sd = [[0.0f32; 4]; prelude::SD_ROWS];
                for (j, x) in prelude::stages_values(v.def, &prelude::TableOffsets::default())
                    .iter()
                    .enumerate()
                {
                    sd[j / 4][j % 4] = *x as f32;
                }
                sd
            },
        }
    }
}

/// One flight condition: altitude \[km\], speed \[m/s\], angle of attack \[rad\], stage.
#[derive(Clone, Copy, Debug)]
pub struct ModelPoint {
    pub h_km: f32,
    pub v: f32,
    pub alpha: f32,
    pub stage: Stage,
}

/// Output names, in the kernel's order.
pub const OUTPUTS: [&str; 12] = [
    "mach",
    "sound_speed",
    "rho",
    "pressure",
    "qbar",
    "CL",
    "CD",
    "CM",
    "thrust_total_N",
    "lift_N",
    "drag_N",
    "moment_Nm",
];

/// Evaluate the model at `points` on the GPU; one row of 12 values per point.
pub fn evaluate(
    ctx: &GpuContext,
    veh: &Vehicle,
    points: &[ModelPoint],
) -> Result<Vec<[f32; 12]>, GpuError> {
    if veh.def.atmosphere.table().is_some()
        || !veh.def.aero.tables.is_empty()
        || !veh.def.inertia.tables.is_empty()
    {
        return Err(GpuError::Input(format!(
            "the model-points kernel evaluates Appendix A's atmosphere and aerodynamics only; \
            {} has a table (the closed loop flies it)",
            veh.def.name
        )));
    }
    let dev = &ctx.device;
    let src = prelude::with_model(include_str!("../../shaders/model_points.wgsl"));
    let pipeline = ctx.compute_pipeline("model_points", &src, "main")?;
    let params = VehicleParamsGpu::from(veh);
    let input: Vec<[f32; 4]> = points
        .iter()
        .map(|p| [p.h_km, p.v, p.alpha, p.stage.number() as f32])
        .collect();
    let ubuf = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("vehicle"),
        contents: bytemuck::bytes_of(&params),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let pbuf = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("points"),
        contents: bytemuck::cast_slice(&input),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let out_len = points.len() * 12;
    let obuf = dev.create_buffer(&wgpu::BufferDescriptor {
        label: Some("out"),
        size: (out_len * 4) as u64,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let bind = dev.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("model_points"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: ubuf.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: pbuf.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: obuf.as_entire_binding(),
            },
        ],
    });
    let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("model_points"),
    });
    {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("model_points"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups((points.len() as u32).div_ceil(64), 1, 1);
    }
    ctx.queue.submit([enc.finish()]);
    let flat: Vec<f32> = ctx.read_buffer(&obuf, out_len)?;
    Ok(flat
        .chunks_exact(12)
        .map(|c| c.try_into().expect("12 values"))
        .collect())
}
