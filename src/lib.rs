//! ascentmc: a Monte Carlo dispersion engine for booster ascent guidance with pitch dynamics.
//!
//! The data flow runs one way (DESIGN.md): `model` (vehicle and environment) -> `dynamics`
//! (equations of motion) -> `ocp` (the reduced optimal ascent) -> `guidance` (gain schedules)
//! -> `sim` / `gpu` (closed-loop flight) -> `output` and `report`.

// Negated comparisons such as `!(err <= 1.0)` are deliberate throughout: NaN fails them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod campaign;
pub mod dynamics;
pub mod gpu;
pub mod guidance;
pub mod integrate;
pub mod model;
pub mod ocp;
pub mod output;
pub mod paper;
pub mod report;
pub mod sim;
