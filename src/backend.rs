//! Choosing the engine a batch runs on: a hardware GPU (crate::gpu) or the rayon CPU path
//! (crate::sim). It sits above both, so that neither depends on the other.

pub use crate::sim::backend::{Backend, BackendError, CpuBackend, CpuEngine};

/// Which backend a batch runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum BackendChoice {
    /// A hardware GPU when one is found, else the CPU lane engine (a software adapter such as
    /// lavapipe is not chosen: the lane engine measured 8x its throughput on the 2-core
    /// machine, docs/performance.md).
    #[default]
    Auto,
    /// The wgpu engine on whatever adapter exists (lavapipe included); an error without one.
    Gpu,
    /// The rayon CPU path: the lane engine (SIMD across runs).
    Cpu,
    /// The scalar CPU reference path (one run at a time per thread, libm).
    #[serde(rename = "cpu-scalar")]
    CpuScalar,
}

impl BackendChoice {
    /// The choice as specs, manifests and the command line spell it.
    pub fn name(self) -> &'static str {
        match self {
            BackendChoice::Auto => "auto",
            BackendChoice::Gpu => "gpu",
            BackendChoice::Cpu => "cpu",
            BackendChoice::CpuScalar => "cpu-scalar",
        }
    }
}

/// Open the backend for a choice. `log` receives one line saying what was chosen and why.
pub fn open(
    choice: BackendChoice,
    log: &mut dyn FnMut(&str),
) -> Result<Box<dyn Backend>, BackendError> {
    match choice {
        BackendChoice::Cpu => {
            let b = CpuBackend::lanes_from_env()?;
            log(&format!("backend: cpu ({})", b.mode()));
            Ok(Box::new(b))
        }
        BackendChoice::CpuScalar => {
            let b = CpuBackend::scalar();
            log(&format!("backend: cpu ({})", b.mode()));
            Ok(Box::new(b))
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
                log(&format!(
                    "backend: auto -> cpu (the only adapter, {}, is a software \
                    rasteriser; the CPU lane engine is faster)",
                    g.name()
                ));
                Ok(Box::new(CpuBackend::lanes_from_env()?))
            }
            Err(e) => {
                log(&format!("backend: auto -> cpu (no GPU: {e})"));
                Ok(Box::new(CpuBackend::lanes_from_env()?))
            }
        },
    }
}

/// The backend whose results mode (`Backend::results_mode`) is `mode`, so that recorded runs
/// are flown again by the arithmetic that flew them: the lane engine (at this machine's
/// width, even where `open` would take the scalar path: every lane width gives the same bits),
/// the scalar path, or a GPU whose mode is `mode`.
pub fn open_for_results(mode: &str) -> Result<Box<dyn Backend>, BackendError> {
    if mode == "f64 lane engine" {
        return Ok(Box::new(CpuBackend {
            engine: CpuEngine::Lanes(crate::sim::lanes::LaneWidth::detect()),
        }));
    }
    if mode == "f64 scalar path" {
        return Ok(Box::new(CpuBackend::scalar()));
    }
    let g = crate::gpu::GpuBackend::open().map_err(|e| BackendError {
        backend: "gpu".into(),
        message: format!("the runs were flown on the GPU ({mode}) and this machine has none ({e})"),
    })?;
    if g.results_mode() != mode {
        return Err(BackendError {
            backend: "gpu".into(),
            message: format!(
                "the runs were flown by {mode:?}; this machine's GPU flies {:?}",
                g.results_mode()
            ),
        });
    }
    Ok(Box::new(g))
}
