//! Campaign specs (dispersions/*.toml): parsing and validation. Every error names the file,
//! the line and column, and the field.

use crate::backend::BackendChoice;
use crate::guidance::inner::Variant;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// A parameter's distribution (of its deviation from nominal).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "dist", rename_all = "snake_case", deny_unknown_fields)]
pub enum Dist {
    Normal {
        sigma: f64,
    },
    /// Normal, redrawn (not clamped) until inside [lo, hi].
    TruncatedNormal {
        sigma: f64,
        lo: f64,
        hi: f64,
    },
    Uniform {
        lo: f64,
        hi: f64,
    },
    Fixed {
        value: f64,
    },
}

/// Sampling design.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Sampling {
    /// Independent pseudo-random draws.
    #[default]
    Mc,
    /// Latin hypercube (stratified in every parameter; depends on `runs`).
    Lhs,
    /// Owen-scrambled Sobol (wants a power of two runs, at most 65 536).
    Sobol,
}

/// Success criteria on the terminal orbit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Success {
    /// Allowed |perigee - 148.164 km| \[km\].
    pub perigee_tol_km: f64,
    /// Allowed |apogee - 277.813 km| \[km\].
    pub apogee_tol_km: f64,
}

impl Default for Success {
    fn default() -> Self {
        Success {
            perigee_tol_km: 2.0,
            apogee_tol_km: 2.0,
        }
    }
}

/// What the report verifies and records (`[report]`): the share of cases each requirement
/// must hold for and with what confidence (Hanson & Beard, NASA/TP-2010-216447: 99.865% with
/// 90% confidence by default), optional requirements beyond the orbit tolerances of
/// `[success]`, and how many runs are flown again with time histories for the envelopes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportSettings {
    /// Share of cases a requirement must hold for, in (0, 1).
    pub probability: f64,
    /// Confidence of that statement, in (0, 1).
    pub confidence: f64,
    /// Propellant reserve: m_f at cutoff at least this \[kg\] (none when absent).
    pub m_f_min_kg: Option<f64>,
    /// Loads: max qbar |alpha| at most this \[Pa deg\] (none when absent).
    pub max_qbar_alpha_pa_deg: Option<f64>,
    /// Runs (the first of the campaign) flown again on the CPU with time histories for the
    /// dispersed envelopes, 0..=10 000 (0: no envelopes).
    pub histories: usize,
}

impl Default for ReportSettings {
    fn default() -> Self {
        ReportSettings {
            probability: 0.99865,
            confidence: 0.90,
            m_f_min_kg: None,
            max_qbar_alpha_pa_deg: None,
            histories: 200,
        }
    }
}

/// The wind the dispersed runs fly through (`[wind]`, model::wind): a table (inline arrays
/// or a CSV file of altitude_km,wind_mps beside the spec), a jet, a gust; any may be absent.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindSpec {
    pub altitude_km: Vec<f64>,
    pub speed_mps: Vec<f64>,
    /// A CSV file (altitude_km,wind_mps per line, '#' comments, a header allowed), relative
    /// to the spec's folder.
    pub file: Option<String>,
    pub jet_peak_mps: f64,
    pub jet_alt_km: Option<f64>,
    pub jet_fwhm_km: Option<f64>,
    pub gust_amplitude_mps: f64,
    pub gust_alt_km: Option<f64>,
    pub gust_thickness_km: Option<f64>,
}

/// A sweep over the true vehicle's pitch inertia (epsilon ~ sqrt(Iyy)); the inner gains are
/// rebuilt for each point, as in the paper's Table 7.4.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    pub iyy_scale: Vec<f64>,
}

/// An epsilon study (`[study]`, paper 7.5): the singular perturbation parameter as the
/// campaign's axis, in units of the vehicle's own eps_b. Each point reaches its epsilon
/// through the pitch inertia (Iyy scales as eps^2: `sweep.iyy_scale`, which the study
/// generates), the inner gains rebuilt for it, the same dispersed draws flown at every point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Study {
    pub epsilon: EpsilonAxis,
    /// The order fits use the points at or below this epsilon (in eps_b), and at least the
    /// lowest MIN_FIT_POINTS.
    #[serde(default = "default_fit_below")]
    pub fit_below: f64,
    /// The collapse check: this many of each point's runs (at most the spec's) flown again
    /// with epsilon reached through the thrust moment arm; 0 for none.
    #[serde(default = "default_collapse_runs")]
    pub collapse_runs: usize,
}

fn default_collapse_runs() -> usize {
    200
}

fn default_fit_below() -> f64 {
    1.0
}

/// The points of a study's epsilon axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpsilonAxis {
    pub from: f64,
    pub to: f64,
    pub points: usize,
    #[serde(default)]
    pub spacing: Spacing,
}

/// How a study's points lie between its ends.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Spacing {
    #[default]
    Log,
    Linear,
}

/// The fewest points an order fit takes (its parameters and one degree of freedom).
pub const MIN_FIT_POINTS: usize = crate::report::order_fit::PARAMETERS + 1;

impl Study {
    /// The Iyy scales of the points, in increasing epsilon: eps^2, rounded to 6 significant
    /// digits so that a point's folder reads as it is written (iyy_0.01, not
    /// iyy_0.010000000000000002). Each point's epsilon is the square root of its scale.
    pub fn iyy_scales(&self) -> Vec<f64> {
        let a = self.epsilon;
        let n = a.points.max(2);
        (0..n)
            .map(|k| {
                let w = k as f64 / (n - 1) as f64;
                let eps = match a.spacing {
                    Spacing::Log => 10f64.powf(a.from.log10() + w * (a.to / a.from).log10()),
                    Spacing::Linear => a.from + w * (a.to - a.from),
                };
                let k2 = eps * eps;
                format!("{k2:.5e}").parse().unwrap_or(k2)
            })
            .collect()
    }
}

/// How the closed loop is integrated (`[integration]`; sim::StepControl has the rest).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Integration {
    /// Largest RK4 step \[s\], 0.001..2.
    pub dt: f64,
    /// "adaptive" (default) or "fixed".
    pub mode: crate::sim::StepMode,
    /// Step budget of a run (past it: status step_unresolved), 1..50 000 000.
    pub max_steps: u32,
    /// Under "adaptive", steps end on the schedule's nodes (sim::StepControl::land_on_nodes).
    pub land_on_nodes: bool,
    /// Under "adaptive", steps end where the gimbal command crosses its limit
    /// (sim::StepControl::gimbal_kinks).
    pub gimbal_kinks: bool,
    /// Peaks located between samples (sim::StepControl::dense_peaks).
    pub dense_peaks: bool,
}

impl Default for Integration {
    fn default() -> Self {
        let s = crate::sim::SimSettings::default();
        Integration {
            dt: s.dt,
            mode: s.step.mode,
            max_steps: s.step.max_steps,
            land_on_nodes: s.step.land_on_nodes,
            gimbal_kinks: s.step.gimbal_kinks,
            dense_peaks: s.step.dense_peaks,
        }
    }
}

impl Integration {
    /// `s` integrated as the table says (its largest step, mode, budget and rules).
    pub fn apply(&self, s: &mut crate::sim::SimSettings) {
        s.dt = self.dt;
        s.step.mode = self.mode;
        s.step.max_steps = self.max_steps;
        s.step.land_on_nodes = self.land_on_nodes;
        s.step.gimbal_kinks = self.gimbal_kinks;
        s.step.dense_peaks = self.dense_peaks;
    }
}

/// A fixed case: a name and parameter deviations.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Case {
    pub name: String,
    pub values: BTreeMap<String, f64>,
}

/// A validated spec.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Spec {
    pub name: String,
    pub description: String,
    pub runs: usize,
    pub seed: u64,
    pub sampling: Sampling,
    pub backend: BackendChoice,
    pub alpha_constraint: bool,
    pub pitch_rate_reference: bool,
    /// The paper's law: the attitude term not limited to the gimbal's travel.
    pub unlimited_attitude: bool,
    pub variant: Variant,
    /// Gimbal limit \[rad\] (docs/model.md R9; infinity for `"none"`).
    pub gimbal_limit: f64,
    pub integration: Integration,
    pub chunk: usize,
    pub success: Success,
    pub report: ReportSettings,
    /// The wind profile (still air without `[wind]`).
    pub wind: crate::model::wind::WindProfile,
    pub dispersions: BTreeMap<String, Dist>,
    pub sweep: Option<Sweep>,
    /// An epsilon study: its points are `sweep`'s Iyy scales.
    pub study: Option<Study>,
    pub cases: Vec<Case>,
    /// The vehicle the campaign flies (`vehicle = "FILE"`, relative to the spec; the paper's
    /// vehicles/als.toml without one).
    #[serde(skip)]
    pub vehicle: &'static crate::model::VehicleDef,
    /// The file's text, kept for provenance.
    #[serde(skip)]
    pub text: String,
    /// Where `description = ...` has its value in `text` (for the parts' copy).
    #[serde(skip)]
    pub description_span: Option<std::ops::Range<usize>>,
    /// The files the spec names besides the vehicle, by the key that names them
    /// (`wind.file`), as they were read.
    #[serde(skip)]
    pub files: BTreeMap<String, NamedFile>,
}

/// A file a spec names (besides its vehicle) as it was read: its name as the spec writes it
/// and its text. A campaign keeps each in its folder (`inputs/`) and in its parts, so that it
/// re-flies and reports from any folder and any working directory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NamedFile {
    pub name: String,
    pub text: String,
}

/// A spec that could not be used: where and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", self.located())]
pub struct SpecError {
    pub file: String,
    pub line: usize,
    pub column: usize,
    pub field: String,
    pub message: String,
}

impl SpecError {
    /// "file:line:column: field: message", or "file: message" where there is no location (the
    /// file could not be read).
    fn located(&self) -> String {
        crate::located::located(
            &self.file,
            self.line,
            self.column,
            &self.field,
            &self.message,
        )
    }
}

/// Most runs a campaign may ask for (run ids stay exact in f64 columns; memory is O(chunk)).
pub(crate) const MAX_RUNS: usize = 1_000_000_000_000;
/// Most runs in one chunk (one Parquet part, held in memory while it is flown).
pub(crate) const MAX_CHUNK: usize = 1_000_000;
/// A distribution may leave its parameter's physical domain with at most this probability;
/// a draw that still leaves it is not flown (status invalid_input).
pub(crate) const DOMAIN_TOLERANCE: f64 = 1e-6;

/// Probability that a draw of `d` leaves [lo, hi].
pub(crate) fn leave_probability(d: &Dist, lo: f64, hi: f64) -> f64 {
    use super::normal::norm_cdf as phi;
    // Mass of N(0, sigma) on [a, b], accurate in either tail.
    let mass = |sigma: f64, a: f64, b: f64| {
        if b <= a {
            0.0
        } else if a >= 0.0 {
            phi(-a / sigma) - phi(-b / sigma)
        } else {
            phi(b / sigma) - phi(a / sigma)
        }
    };
    match *d {
        Dist::Fixed { value } => f64::from(!(lo..=hi).contains(&value)),
        Dist::Uniform { lo: a, hi: b } => {
            ((lo - a).max(0.0) + (b - hi).max(0.0)).min(b - a) / (b - a)
        }
        Dist::Normal { sigma: 0.0 } => f64::from(!(lo..=hi).contains(&0.0)),
        Dist::Normal { sigma } => phi(lo / sigma) + phi(-hi / sigma),
        Dist::TruncatedNormal {
            sigma,
            lo: a,
            hi: b,
        } => {
            let all = mass(sigma, a, b);
            (mass(sigma, a, b.min(lo)) + mass(sigma, a.max(hi), b)) / all
        }
    }
}

/// Descriptions longer than this are not copied into every part (the folder's spec.toml has it).
pub const PART_DESCRIPTION_MAX: usize = 1024;

impl Spec {
    /// The spec text each part carries: the file's text, but for a description longer than
    /// PART_DESCRIPTION_MAX bytes, which is replaced by a line saying where it is (the folder's
    /// spec.toml and the manifest keep it whole; the runs do not depend on it).
    pub fn text_for_parts(&self) -> std::borrow::Cow<'_, str> {
        match &self.description_span {
            Some(span) if self.description.len() > PART_DESCRIPTION_MAX => {
                let mut t = String::with_capacity(self.text.len() - span.len() + 80);
                t.push_str(&self.text[..span.start]);
                t.push_str(&format!(
                    "\"(a description of {} bytes: see the campaign folder's spec.toml)\"",
                    self.description.len()
                ));
                t.push_str(&self.text[span.end..]);
                std::borrow::Cow::Owned(t)
            }
            _ => std::borrow::Cow::Borrowed(&self.text),
        }
    }
}

impl Spec {
    /// Read and validate a spec file.
    pub fn load(path: &Path) -> Result<Spec, SpecError> {
        let file = path.display().to_string();
        let text = crate::located::read_user_file(path).map_err(|e| SpecError {
            file: file.clone(),
            line: 0,
            column: 0,
            field: "(file)".into(),
            message: e.to_string(),
        })?;
        Spec::parse(&text, &file)
    }
}

/// Sobol designs: a power of two runs, at most 65 536 (the balance of the design holds for
/// powers of two only).
pub(crate) fn sobol_runs(runs: usize) -> Result<(), String> {
    if runs > 65_536 {
        return Err(format!(
            "Sobol sampling supports at most 65 536 runs, got {runs}"
        ));
    }
    if !runs.is_power_of_two() {
        return Err(format!(
            "Sobol sampling wants a power of two runs, got {runs} ({} would do)",
            runs.next_power_of_two()
        ));
    }
    Ok(())
}

impl Spec {
    /// Override the number of runs (the command line's --runs), with the spec's own checks.
    pub(crate) fn set_runs(&mut self, runs: usize) -> Result<(), String> {
        if runs == 0 || runs > MAX_RUNS {
            return Err(format!("runs must be in 1..={MAX_RUNS}"));
        }
        if self.sampling == Sampling::Sobol {
            sobol_runs(runs)?;
        }
        self.runs = runs;
        Ok(())
    }

    /// The closed loop's settings for this spec's runs.
    pub fn sim_settings(&self) -> crate::sim::SimSettings {
        let mut s = crate::sim::SimSettings {
            gimbal_limit: self.gimbal_limit,
            ..Default::default()
        };
        self.integration.apply(&mut s);
        s.law.pitch_rate_reference = self.pitch_rate_reference;
        s.law.unlimited_attitude = self.unlimited_attitude;
        s.alpha_switch_fraction = self.vehicle.alpha_switch_fraction;
        s.saturation_allowance = self.vehicle.saturation_allowance_s;
        s.wind = self.wind;
        s
    }
}
