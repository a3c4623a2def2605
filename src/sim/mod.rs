//! Closed-loop flight on the CPU (paper ch. 7): the 7-state vehicle (eq. 2.1) flown by the
//! combined law (guidance::law) with RK4 under step control (step.rs: at most dt, bounded by
//! the run's own pitch-mode speed, error-checked on every step), events handled exactly:
//! staging and the alpha switch at their mass thresholds (a step lands on each: the mass flow
//! is constant), the end where a reaches a_f (located within the last step by secant
//! iteration on the step length). This is the CPU fallback of every campaign and the
//! yardstick of the GPU path.

pub mod backend;
pub mod check;
pub(crate) mod closed_loop;
pub mod convergence;
pub(crate) mod engine;
pub(crate) mod flight;
pub mod history;
pub mod lanes;
pub(crate) mod maxima;
pub(crate) mod ordinary;
pub mod peaks;
pub mod run;
pub mod scalar;
pub mod separation;
pub mod step;

pub(crate) use run::{bench_params, gimbal_limit_json, gimbal_limit_text, parse_gimbal_limit_deg};
pub use run::{HistoryRow, RunParams, RunResult, SimSettings, Status};
pub use scalar::{fly, fly_batch};
pub use step::{StepControl, StepMode};
