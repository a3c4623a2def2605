//! The Backend abstraction: run a batch of RunParams against a Schedule, get RunResults.
//! The CPU implementation is here; the GPU one lives in crate::gpu; choosing between them is
//! crate::backend's job (above both).

use super::{fly_batch, RunParams, RunResult, SimSettings};
use crate::guidance::schedule::Schedule;
use crate::model::Vehicle;

/// A way to fly batches of closed-loop runs.
pub trait Backend: Send + Sync {
    /// "cpu" or the GPU adapter's name.
    fn name(&self) -> String;
    /// "cpu" or "gpu".
    fn kind(&self) -> &'static str;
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

/// The rayon CPU path, f64 throughout.
#[derive(Clone, Copy, Debug, Default)]
pub struct CpuBackend;

impl Backend for CpuBackend {
    fn name(&self) -> String {
        "cpu".into()
    }
    fn kind(&self) -> &'static str {
        "cpu"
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
