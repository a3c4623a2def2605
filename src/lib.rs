//! ascentmc: a Monte Carlo dispersion engine for booster ascent guidance with pitch dynamics.
//!
//! The data flow runs one way, without circles: `model` (vehicle and environment) ->
//! `dynamics` (equations of motion) -> `ocp` (the reduced optimal ascent) -> `guidance` (gain
//! schedules) -> `sim` (closed-loop flight on the CPU) -> `gpu` (the same in WGSL) ->
//! `backend` (choosing between them) -> `campaign` (specs, runs, parts, campaign reports);
//! `output` (Parquet tables) and `report` (statistics, figures, the paper's tables) serve
//! them. docs/model.md describes the model.

// Negated comparisons such as `!(err <= 1.0)` are deliberate throughout: NaN fails them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod backend;
pub mod build_info;
pub mod campaign;
pub mod commands;
pub mod dynamics;
pub mod family;
pub mod fuzz;
pub mod gpu;
pub mod guidance;
pub mod integrate;
mod located;
pub mod model;
pub mod num;
pub mod ocp;
pub mod output;
pub mod paper;
pub mod report;
pub mod sim;
pub mod studies;

// The API a program built on ascentmc needs, in one place. The modules stay public for tools
// and tests that go deeper; what is re-exported here is what we keep stable.
pub use backend::{open as open_backend, Backend, BackendChoice};
pub use campaign::{run as run_campaign, CampaignOptions, CampaignOutcome, Spec};
pub use guidance::schedule::Schedule;
pub use guidance::{build as build_schedule, rebuild_for_iyy, GainBuild, ScheduleOptions};
pub use model::{Stage, Vehicle};
pub use ocp::{Problem, Reference, SolveSettings};
pub use sim::{fly, fly_batch, RunParams, RunResult, SimSettings, Status, StepControl, StepMode};
