//! The Backend abstraction: run a batch of RunParams against a Schedule, get RunResults.
//! The CPU implementation is here; the GPU one lives in crate::gpu; choosing between them is
//! crate::backend's job (above both).

use super::run::{RunParams, RunResult, SimSettings};
use super::scalar::fly_batch;
use crate::guidance::schedule::Schedule;
use crate::model::Vehicle;

/// A way to fly batches of closed-loop runs.
pub trait Backend: Send + Sync {
    /// "cpu" or the GPU adapter's name.
    fn name(&self) -> String;
    /// "cpu" or "gpu".
    fn kind(&self) -> &'static str;
    /// What flew the runs as the parts' `adapter` column and `bench --json` name it: the GPU
    /// adapter's name, or "rayon" on the CPU.
    fn adapter(&self) -> String {
        self.name()
    }
    /// Precision or integration mode, for provenance.
    fn mode(&self) -> String;
    /// What a batch's numbers depend on, of `mode` (a campaign's manifest compares it, so that
    /// a resumed or sharded campaign is flown by the same arithmetic): details that change no
    /// result (the CPU's thread count and lane width) are left out.
    fn results_mode(&self) -> String {
        self.mode()
    }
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

/// Which CPU engine flies the runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CpuEngine {
    /// The lane engine (sim::lanes): W runs per SIMD register, the default.
    Lanes(super::lanes::LaneWidth),
    /// The scalar reference path (sim::fly, libm), one run at a time per thread.
    Scalar,
}

/// The rayon CPU path, f64 throughout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CpuBackend {
    pub engine: CpuEngine,
}

impl Default for CpuBackend {
    /// The lane engine at this machine's widest lanes (the scalar path without AVX2 or
    /// AVX-512).
    fn default() -> Self {
        CpuBackend::at_width(super::lanes::LaneWidth::detect(), false)
    }
}

impl CpuBackend {
    /// The lane engine at the width `ASCENTMC_CPU_LANES` asks for, else the widest; where the
    /// CPU has neither AVX2 nor AVX-512 (2 lanes, measured slower than one run at a time) the
    /// scalar path, unless 2 lanes are asked for.
    pub fn lanes_from_env() -> Result<Self, BackendError> {
        let w = super::lanes::LaneWidth::from_env().map_err(|message| BackendError {
            backend: "cpu".into(),
            message,
        })?;
        let asked = std::env::var_os("ASCENTMC_CPU_LANES").is_some();
        Ok(CpuBackend::at_width(w, asked))
    }

    /// The lane engine at `w`, or the scalar path where `w` is 2 lanes and was not `asked` for.
    fn at_width(w: super::lanes::LaneWidth, asked: bool) -> Self {
        CpuBackend {
            engine: if w == super::lanes::LaneWidth::X2 && !asked {
                CpuEngine::Scalar
            } else {
                CpuEngine::Lanes(w)
            },
        }
    }

    /// The scalar reference path.
    pub fn scalar() -> Self {
        CpuBackend {
            engine: CpuEngine::Scalar,
        }
    }
}

impl Backend for CpuBackend {
    fn name(&self) -> String {
        "cpu".into()
    }
    fn adapter(&self) -> String {
        "rayon".into()
    }
    fn kind(&self) -> &'static str {
        "cpu"
    }
    fn mode(&self) -> String {
        let threads = rayon::current_num_threads();
        match self.engine {
            CpuEngine::Lanes(w) => format!(
                "f64 lane engine, {} lanes ({}), rayon on {threads} threads",
                w.lanes(),
                w.isa()
            ),
            CpuEngine::Scalar => format!("f64 scalar path, rayon on {threads} threads"),
        }
    }
    fn results_mode(&self) -> String {
        match self.engine {
            CpuEngine::Lanes(_) => "f64 lane engine".into(),
            CpuEngine::Scalar => "f64 scalar path".into(),
        }
    }
    fn run_batch(
        &self,
        schedule: &Schedule,
        nominal: &Vehicle,
        params: &[RunParams],
        settings: &SimSettings,
    ) -> Result<Vec<RunResult>, BackendError> {
        Ok(match self.engine {
            CpuEngine::Lanes(w) => {
                super::lanes::fly_batch_lanes(schedule, nominal, params, settings, w)
            }
            CpuEngine::Scalar => fly_batch(schedule, nominal, params, settings),
        })
    }
}
