//! The GPU side: a headless wgpu context, the WGSL prelude generated from the Rust model's
//! constants, and the kernels.

pub(crate) mod codegen;
pub mod context;
pub mod engine;
pub mod model_points;
pub mod prelude;

pub use context::{GpuContext, GpuError};

use crate::guidance::schedule::Schedule;
use crate::model::Vehicle;
use crate::sim::backend::{Backend, BackendError};
use crate::sim::{RunParams, RunResult, SimSettings};

/// The GPU backend: the closed-loop engine on one adapter.
pub struct GpuBackend {
    pub engine: engine::GpuEngine,
}

impl GpuBackend {
    pub fn open() -> Result<Self, GpuError> {
        Ok(GpuBackend {
            engine: engine::GpuEngine::open()?,
        })
    }
    /// A software adapter (lavapipe, device type Cpu).
    pub(crate) fn is_software(&self) -> bool {
        self.engine.ctx.is_software()
    }
}

impl Backend for GpuBackend {
    fn name(&self) -> String {
        self.engine.ctx.info.name.clone()
    }
    fn kind(&self) -> &'static str {
        "gpu"
    }
    fn mode(&self) -> String {
        format!(
            "{}, workgroup {}",
            self.engine.precision.describe(),
            self.engine.workgroup
        )
    }
    fn run_batch(
        &self,
        schedule: &Schedule,
        nominal: &Vehicle,
        params: &[RunParams],
        settings: &SimSettings,
    ) -> Result<Vec<RunResult>, BackendError> {
        self.engine
            .run_batch(schedule, nominal, params, settings)
            .map_err(|e| BackendError {
                backend: self.name(),
                message: e.to_string(),
            })
    }
}
