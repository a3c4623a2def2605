//! The library's choices as the command line spells them: clap's `ValueEnum` for each, here in
//! the command layer so that the library's types carry no command-line parser. The names are
//! the types' own (`name()`, the same words as their serde form in specs and manifests).

use crate::backend::BackendChoice;
use crate::campaign::execution::rerun::RerunEngine;
use crate::guidance::inner::Variant;
use crate::sim::StepMode;
use clap::builder::PossibleValue;
use clap::ValueEnum;

/// One value: its name and the help line `--help` shows beside it.
fn value(name: &'static str, help: &'static str) -> Option<PossibleValue> {
    Some(PossibleValue::new(name).help(help))
}

impl ValueEnum for BackendChoice {
    fn value_variants<'a>() -> &'a [Self] {
        &[
            BackendChoice::Auto,
            BackendChoice::Gpu,
            BackendChoice::Cpu,
            BackendChoice::CpuScalar,
        ]
    }
    fn to_possible_value(&self) -> Option<PossibleValue> {
        let help = match self {
            BackendChoice::Auto => {
                "A hardware GPU when one is found, else the CPU lane engine (a software adapter \
                such as lavapipe is not chosen: the lane engine is faster)"
            }
            BackendChoice::Gpu => {
                "The wgpu engine on whatever adapter exists (lavapipe included); an error \
                without one"
            }
            BackendChoice::Cpu => "The rayon CPU path: the lane engine (SIMD across runs)",
            BackendChoice::CpuScalar => {
                "The scalar CPU reference path (one run at a time per thread, libm)"
            }
        };
        value(self.name(), help)
    }
}

impl ValueEnum for StepMode {
    fn value_variants<'a>() -> &'a [Self] {
        &[StepMode::Adaptive, StepMode::Fixed]
    }
    fn to_possible_value(&self) -> Option<PossibleValue> {
        match self {
            StepMode::Adaptive => value(
                "adaptive",
                "At most dt and the pitch-mode bound, error-checked on every step",
            ),
            StepMode::Fixed => value(
                "fixed",
                "Exactly dt on every step, no retry; a step above the error bound ends \
                step_unresolved (step-convergence studies)",
            ),
        }
    }
}

impl ValueEnum for Variant {
    fn value_variants<'a>() -> &'a [Self] {
        &[Variant::Paper, Variant::Consistent]
    }
    fn to_possible_value(&self) -> Option<PossibleValue> {
        match self {
            Variant::Paper => value(
                "paper",
                "The paper's printed B_beta (its gains and tables were computed this way)",
            ),
            Variant::Consistent => value("consistent", "The true H_betabeta"),
        }
    }
}

impl ValueEnum for RerunEngine {
    fn value_variants<'a>() -> &'a [Self] {
        &[RerunEngine::Recorded, RerunEngine::Cpu]
    }
    fn to_possible_value(&self) -> Option<PossibleValue> {
        match self {
            RerunEngine::Recorded => value(
                "recorded",
                "The one the folder's manifest names (bit for bit)",
            ),
            RerunEngine::Cpu => value(
                "cpu",
                "The CPU's lane engine, whatever flew the run (a GPU campaign on a machine \
                without one: within the GPU parity bounds, not bit for bit)",
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_choice_reads_back_from_its_command_line_name() {
        for b in BackendChoice::value_variants() {
            let name = b.to_possible_value().unwrap().get_name().to_string();
            assert_eq!(BackendChoice::from_str(&name, false).unwrap(), *b);
            // The spec's (serde) spelling is the command line's.
            assert_eq!(serde_json::to_string(b).unwrap(), format!("\"{name}\""));
        }
        for v in Variant::value_variants() {
            let name = v.to_possible_value().unwrap().get_name().to_string();
            assert_eq!(serde_json::to_string(v).unwrap(), format!("\"{name}\""));
        }
        for m in StepMode::value_variants() {
            let name = m.to_possible_value().unwrap().get_name().to_string();
            assert_eq!(serde_json::to_string(m).unwrap(), format!("\"{name}\""));
        }
        assert!(RerunEngine::from_str("recorded", false).is_ok());
        assert!(BackendChoice::from_str("quantum", false).is_err());
    }
}
