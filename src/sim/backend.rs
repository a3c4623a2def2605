//! The Backend abstraction: run a batch of RunParams against a Schedule, get RunResults.
//! The CPU implementation is here; the GPU one lives in crate::gpu.

use super::{fly_batch, RunParams, RunResult, SimSettings};
use crate::guidance::schedule::Schedule;
use crate::model::Vehicle;

/// A way to fly batches of closed-loop runs.
pub trait Backend: Send + Sync {
    /// "cpu" or the GPU adapter's name.
    fn name(&self) -> String;
    /// Precision or integration mode, for provenance.
    fn mode(&self) -> String;
    fn run_batch(
        &self,
        schedule: &Schedule,
        nominal: &Vehicle,
        params: &[RunParams],
        settings: &SimSettings,
    ) -> Result<Vec<RunResult>, BackendError>;
}

/// A batch that could not be flown (the GPU failed; a CPU batch does not fail: failing runs
/// come back with their status).
#[derive(Debug, thiserror::Error)]
#[error("{backend}: {message}")]
pub struct BackendError {
    pub backend: String,
    pub message: String,
}

/// Which backend a batch runs on.
#[derive(
    Clone,
    Copy,
    Debug,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
    Default,
)]
#[serde(rename_all = "lowercase")]
pub enum BackendChoice {
    /// A hardware GPU when one is found, else the CPU (a software adapter such as lavapipe
    /// is not chosen: measured no faster than rayon on the 2-core machine, see README).
    #[default]
    Auto,
    /// The wgpu engine on whatever adapter exists (lavapipe included); an error without one.
    Gpu,
    /// The rayon CPU path.
    Cpu,
}

/// Open the backend for a choice. `log` receives one line saying what was chosen and why.
pub fn open(
    choice: BackendChoice,
    log: &mut dyn FnMut(&str),
) -> Result<Box<dyn Backend>, BackendError> {
    match choice {
        BackendChoice::Cpu => {
            log("backend: cpu (rayon, f64)");
            Ok(Box::new(CpuBackend))
        }
        BackendChoice::Gpu => {
            let g = crate::gpu::GpuBackend::open().map_err(|e| BackendError {
                backend: "gpu".into(),
                message: e.to_string(),
            })?;
            log(&format!("backend: gpu on {} ({})", g.name(), g.mode()));
            Ok(Box::new(g))
        }
        BackendChoice::Auto => match crate::gpu::GpuBackend::open() {
            Ok(g) if !g.is_software() => {
                log(&format!(
                    "backend: auto -> gpu on {} ({})",
                    g.name(),
                    g.mode()
                ));
                Ok(Box::new(g))
            }
            Ok(g) => {
                log(&format!("backend: auto -> cpu (the only adapter, {}, is a software rasteriser; rayon is as fast on this machine)", g.name()));
                Ok(Box::new(CpuBackend))
            }
            Err(e) => {
                log(&format!("backend: auto -> cpu (no GPU: {e})"));
                Ok(Box::new(CpuBackend))
            }
        },
    }
}

/// The rayon CPU path, f64 throughout.
#[derive(Clone, Copy, Debug, Default)]
pub struct CpuBackend;

impl Backend for CpuBackend {
    fn name(&self) -> String {
        "cpu".into()
    }
    fn mode(&self) -> String {
        format!("f64, rayon on {} threads", rayon::current_num_threads())
    }
    fn run_batch(
        &self,
        schedule: &Schedule,
        nominal: &Vehicle,
        params: &[RunParams],
        settings: &SimSettings,
    ) -> Result<Vec<RunResult>, BackendError> {
        Ok(fly_batch(schedule, nominal, params, settings))
    }
}
