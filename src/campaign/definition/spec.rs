//! Campaign specs (dispersions/*.toml): parsing and validation. Every error names the file,
//! the line and column, and the field.

use super::inputs::{self, INPUTS};
use crate::backend::BackendChoice;
use crate::guidance::inner::Variant;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use toml::Spanned;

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
}

impl Default for Integration {
    fn default() -> Self {
        let s = crate::sim::SimSettings::default();
        Integration {
            dt: s.dt,
            mode: s.step.mode,
            max_steps: s.step.max_steps,
        }
    }
}

/// The file as written (spans kept for validation messages).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    name: Spanned<String>,
    #[serde(default)]
    description: String,
    runs: Spanned<i64>,
    #[serde(default)]
    seed: u64,
    #[serde(default)]
    sampling: Sampling,
    #[serde(default)]
    backend: BackendChoice,
    #[serde(default)]
    alpha_constraint: bool,
    #[serde(default)]
    pitch_rate_reference: bool,
    #[serde(default)]
    variant: Variant,
    #[serde(default)]
    gimbal_limit_deg: Option<Spanned<toml::Value>>,
    #[serde(default)]
    integration: Option<Spanned<Integration>>,
    #[serde(default)]
    chunk: Option<Spanned<i64>>,
    #[serde(default)]
    success: Option<Spanned<Success>>,
    #[serde(default)]
    report: Option<Spanned<ReportSettings>>,
    #[serde(default)]
    wind: Option<Spanned<WindSpec>>,
    #[serde(default)]
    dispersions: BTreeMap<Spanned<String>, Spanned<Dist>>,
    #[serde(default)]
    sweep: Option<Spanned<Sweep>>,
    #[serde(default)]
    case: Vec<Spanned<BTreeMap<Spanned<String>, Spanned<toml::Value>>>>,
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
    pub cases: Vec<Case>,
    /// The file's text, kept for provenance.
    #[serde(skip)]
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

/// The span of `key = ...` in the table that starts at `table` (up to the next table header;
/// the table's own span when not found).
fn key_span(text: &str, table: std::ops::Range<usize>, key: &str) -> std::ops::Range<usize> {
    let body = &text[table.start.min(text.len())..];
    let mut off = 0;
    for (n, line) in body.split_inclusive('\n').enumerate() {
        let t = line.trim_start();
        if n > 0 && t.starts_with('[') {
            break;
        }
        if t.strip_prefix(key)
            .map(|r| r.trim_start().starts_with('='))
            .unwrap_or(false)
        {
            let s = table.start + off + (line.len() - t.len());
            return s..s + key.len();
        }
        off += line.len();
    }
    table
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.len() - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
    (line, col)
}

impl SpecError {
    /// "file:line:column: field: message", or "file: message" where there is no location (the
    /// file could not be read).
    fn located(&self) -> String {
        if self.line == 0 {
            format!("{}: {}", self.file, self.message)
        } else {
            format!(
                "{}:{}:{}: {}: {}",
                self.file, self.line, self.column, self.field, self.message
            )
        }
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

impl Spec {
    /// Read and validate a spec file.
    pub fn load(path: &Path) -> Result<Spec, SpecError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SpecError {
            file: file.clone(),
            line: 0,
            column: 0,
            field: "(file)".into(),
            message: e.to_string(),
        })?;
        Spec::parse(&text, &file)
    }

    /// Parse and validate spec text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Spec, SpecError> {
        let err = |span: std::ops::Range<usize>, field: &str, message: String| {
            let (line, column) = line_col(text, span.start);
            SpecError {
                file: file.to_string(),
                line,
                column,
                field: field.to_string(),
                message,
            }
        };
        let raw: RawSpec = toml::from_str(text).map_err(|e| {
            let span = e.span().unwrap_or(0..0);
            let msg = e.message().to_string();
            // Name the field: the key on the error's line, if any.
            let (line, _) = line_col(text, span.start);
            let field = text
                .lines()
                .nth(line.saturating_sub(1))
                .and_then(|l| l.split('=').next())
                .map(|k| k.trim().trim_matches(|c| c == '[' || c == ']').to_string())
                .unwrap_or_default();
            err(span, if field.is_empty() { "(spec)" } else { &field }, msg)
        })?;
        if raw.name.get_ref().trim().is_empty() {
            return Err(err(raw.name.span(), "name", "must not be empty".into()));
        }
        if !raw
            .name
            .get_ref()
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(err(
                raw.name.span(),
                "name",
                "use letters, digits, '_' and '-' only (it names the output folder)".into(),
            ));
        }
        let mut cases = Vec::new();
        for c in &raw.case {
            let mut name = None;
            let mut values = BTreeMap::new();
            for (k, v) in c.get_ref() {
                if k.get_ref() == "name" {
                    name = Some(
                        v.get_ref()
                            .as_str()
                            .ok_or_else(|| err(v.span(), "case.name", "must be a string".into()))?
                            .to_string(),
                    );
                    continue;
                }
                if inputs::index(k.get_ref()).is_none() {
                    return Err(err(
                        k.span(),
                        &format!("case.{}", k.get_ref()),
                        format!("unknown parameter; known: {}", inputs::keys()),
                    ));
                }
                let x = match v.get_ref() {
                    toml::Value::Float(f) => *f,
                    toml::Value::Integer(i) => *i as f64,
                    _ => {
                        return Err(err(
                            v.span(),
                            &format!("case.{}", k.get_ref()),
                            "must be a number".into(),
                        ))
                    }
                };
                if !x.is_finite() {
                    return Err(err(
                        v.span(),
                        &format!("case.{}", k.get_ref()),
                        "must be finite".into(),
                    ));
                }
                values.insert(k.get_ref().clone(), x);
            }
            let name =
                name.ok_or_else(|| err(c.span(), "case", "every [[case]] needs a name".into()))?;
            for (k, v) in c.get_ref() {
                if let Some(j) = inputs::index(k.get_ref()) {
                    let (dlo, dhi) = (INPUTS[j].domain)();
                    let x = values[k.get_ref()];
                    if !(dlo..=dhi).contains(&x) {
                        return Err(err(
                            v.span(),
                            &format!("case.{}", k.get_ref()),
                            format!(
                                "{x} is outside the physical domain [{dlo}, {dhi}] ({})",
                                INPUTS[j].meaning
                            ),
                        ));
                    }
                }
            }
            cases.push(Case { name, values });
        }
        let runs = *raw.runs.get_ref();
        if runs <= 0 {
            return Err(err(
                raw.runs.span(),
                "runs",
                format!("must be positive, got {runs}"),
            ));
        }
        if runs as u64 > MAX_RUNS as u64 {
            return Err(err(
                raw.runs.span(),
                "runs",
                format!("at most {MAX_RUNS}, got {runs}"),
            ));
        }
        if !cases.is_empty() && !raw.dispersions.is_empty() {
            let first = raw
                .dispersions
                .keys()
                .next()
                .map(|k| k.span())
                .unwrap_or(0..0);
            return Err(err(
                first,
                "dispersions",
                "a spec of [[case]] tables flies exactly those cases: remove [dispersions], or put \
                    them in a campaign of their own".into(),
            ));
        }
        if !cases.is_empty() && runs as usize != cases.len() {
            return Err(err(
                raw.runs.span(),
                "runs",
                format!(
                    "the spec lists {} [[case]] tables; runs must equal that",
                    cases.len()
                ),
            ));
        }
        if raw.sampling == Sampling::Sobol {
            if let Err(m) = sobol_runs(runs as usize) {
                return Err(err(raw.runs.span(), "runs", m));
            }
        }
        let chunk = match &raw.chunk {
            Some(c) if *c.get_ref() <= 0 || *c.get_ref() as u64 > MAX_CHUNK as u64 => {
                return Err(err(
                    c.span(),
                    "chunk",
                    format!("must be in 1..={MAX_CHUNK}, got {}", c.get_ref()),
                ))
            }
            Some(c) => *c.get_ref() as usize,
            None => 1000,
        };
        let success = match &raw.success {
            Some(s) => {
                let v = *s.get_ref();
                if !(v.perigee_tol_km > 0.0 && v.apogee_tol_km > 0.0) {
                    return Err(err(
                        s.span(),
                        "success",
                        "tolerances must be positive".into(),
                    ));
                }
                v
            }
            None => Success::default(),
        };
        let report = match &raw.report {
            None => ReportSettings::default(),
            Some(r) => {
                let v = *r.get_ref();
                let at = |key: &str| key_span(text, r.span(), key);
                let open01 = |x: f64| x > 0.0 && x < 1.0;
                if !open01(v.probability) {
                    return Err(err(
                        at("probability"),
                        "report.probability",
                        format!("{} is not a share in (0, 1), e.g. 0.99865", v.probability),
                    ));
                }
                if !open01(v.confidence) {
                    return Err(err(
                        at("confidence"),
                        "report.confidence",
                        format!("{} is not a confidence in (0, 1), e.g. 0.9", v.confidence),
                    ));
                }
                if v.histories > 10_000 {
                    return Err(err(
                        at("histories"),
                        "report.histories",
                        format!("{} runs with histories; at most 10000", v.histories),
                    ));
                }
                for (key, x) in [
                    ("m_f_min_kg", v.m_f_min_kg),
                    ("max_qbar_alpha_pa_deg", v.max_qbar_alpha_pa_deg),
                ] {
                    if matches!(x, Some(x) if !(x.is_finite() && x > 0.0)) {
                        return Err(err(
                            at(key),
                            &format!("report.{key}"),
                            "must be a positive number".into(),
                        ));
                    }
                }
                v
            }
        };
        let wind = match &raw.wind {
            None => crate::model::wind::WindProfile::default(),
            Some(w) => {
                let at = |key: &str| key_span(text, w.span(), key);
                wind_profile(w.get_ref(), file)
                    .map_err(|(key, why)| err(at(key), &format!("wind.{key}"), why))?
            }
        };
        let gimbal_limit = match &raw.gimbal_limit_deg {
            None => crate::sim::SimSettings::default().gimbal_limit,
            Some(v) => {
                let text = match v.get_ref() {
                    toml::Value::Float(f) => f.to_string(),
                    toml::Value::Integer(i) => i.to_string(),
                    toml::Value::String(s) => s.clone(),
                    _ => {
                        return Err(err(
                            v.span(),
                            "gimbal_limit_deg",
                            "a number of degrees or \"none\"".into(),
                        ))
                    }
                };
                crate::sim::parse_gimbal_limit_deg(&text)
                    .map_err(|m| err(v.span(), "gimbal_limit_deg", m))?
            }
        };
        let integration = match &raw.integration {
            None => Integration::default(),
            Some(i) => {
                let v = *i.get_ref();
                let at = |key: &str| key_span(text, i.span(), key);
                if let Err((what, why)) = crate::sim::step::check_request(v.dt, v.max_steps) {
                    return Err(err(at(what), &format!("integration.{what}"), why));
                }
                v
            }
        };
        let mut dispersions = BTreeMap::new();
        for (k, v) in &raw.dispersions {
            let key = k.get_ref();
            let Some(j) = inputs::index(key) else {
                return Err(err(
                    k.span(),
                    &format!("dispersions.{key}"),
                    format!("unknown parameter; known: {}", inputs::keys()),
                ));
            };
            let d = *v.get_ref();
            let field = format!("dispersions.{key}");
            let bad = |m: String| Err(err(v.span(), &field, m));
            match d {
                Dist::Normal { sigma } if !(sigma >= 0.0 && sigma.is_finite()) => {
                    return bad(format!("sigma must be >= 0, got {sigma}"))
                }
                Dist::TruncatedNormal { sigma, .. } if !(sigma > 0.0 && sigma.is_finite()) => {
                    return bad(format!("sigma must be > 0, got {sigma}"))
                }
                Dist::TruncatedNormal { lo, hi, .. } | Dist::Uniform { lo, hi } if !(lo < hi) => {
                    return bad(format!("lo must be < hi, got lo = {lo}, hi = {hi}"))
                }
                Dist::TruncatedNormal { sigma, lo, hi }
                    if libm::erfc(-hi / (sigma * 2f64.sqrt()))
                        - libm::erfc(-lo / (sigma * 2f64.sqrt()))
                        < 1e-9 =>
                {
                    return bad(format!(
                        "[lo, hi] = [{lo}, {hi}] holds almost none of a normal of sigma {sigma}"
                    ))
                }
                Dist::Fixed { value } if !value.is_finite() => {
                    return bad("value must be finite".into())
                }
                Dist::TruncatedNormal { lo, hi, .. } | Dist::Uniform { lo, hi }
                    if !(lo.is_finite() && hi.is_finite()) =>
                {
                    return bad(format!("bounds must be finite, got lo = {lo}, hi = {hi}"))
                }
                _ => {}
            }
            let (dlo, dhi) = (INPUTS[j].domain)();
            let p_out = leave_probability(&d, dlo, dhi);
            if !(p_out <= DOMAIN_TOLERANCE) {
                return bad(format!(
                    "draws leave the physical domain [{dlo}, {dhi}] of {key} with probability \
                        {p_out:.3e} (at most {DOMAIN_TOLERANCE:e} allowed; {})",
                    INPUTS[j].meaning
                ));
            }
            dispersions.insert(key.clone(), d);
        }
        let sweep = match &raw.sweep {
            Some(s) => {
                let v = s.get_ref();
                if v.iyy_scale.is_empty() || v.iyy_scale.iter().any(|x| !(*x > 0.0 && *x <= 1000.0))
                {
                    return Err(err(
                        s.span(),
                        "sweep.iyy_scale",
                        "needs one or more scales in (0, 1000]".into(),
                    ));
                }
                Some(v.clone())
            }
            None => None,
        };
        Ok(Spec {
            name: raw.name.get_ref().clone(),
            description: raw.description,
            runs: runs as usize,
            seed: raw.seed,
            sampling: raw.sampling,
            backend: raw.backend,
            alpha_constraint: raw.alpha_constraint,
            pitch_rate_reference: raw.pitch_rate_reference,
            variant: raw.variant,
            gimbal_limit,
            integration,
            chunk,
            success,
            report,
            wind,
            dispersions,
            sweep,
            cases,
            text: text.to_string(),
        })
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
            dt: self.integration.dt,
            gimbal_limit: self.gimbal_limit,
            ..Default::default()
        };
        s.step.mode = self.integration.mode;
        s.step.max_steps = self.integration.max_steps;
        s.law.pitch_rate_reference = self.pitch_rate_reference;
        s.wind = self.wind;
        s
    }
}

/// The profile of a `[wind]` table: the field at fault and why on error.
fn wind_profile(
    w: &WindSpec,
    spec_file: &str,
) -> Result<crate::model::wind::WindProfile, (&'static str, String)> {
    use crate::model::wind::{WindProfile, MAX_TABLE};
    let d = WindProfile::default();
    let (alt, spd) = match &w.file {
        Some(f) => {
            if !w.altitude_km.is_empty() || !w.speed_mps.is_empty() {
                return Err((
                    "file",
                    "give the table inline or as a file, not both".into(),
                ));
            }
            let path = Path::new(spec_file)
                .parent()
                .unwrap_or(Path::new("."))
                .join(f);
            let text = std::fs::read_to_string(&path)
                .map_err(|e| ("file", format!("{}: {e}", path.display())))?;
            let (mut a, mut s) = (Vec::new(), Vec::new());
            for (n, line) in text.lines().enumerate() {
                let l = line.split('#').next().unwrap_or("").trim();
                if l.is_empty() {
                    continue;
                }
                let cells: Vec<&str> = l.split(',').map(str::trim).collect();
                let nums: Option<Vec<f64>> = cells.iter().map(|c| c.parse().ok()).collect();
                match nums {
                    Some(v) if v.len() == 2 => {
                        a.push(v[0]);
                        s.push(v[1]);
                    }
                    _ if a.is_empty() => {} // a header
                    _ => {
                        return Err((
                            "file",
                            format!(
                                "{}:{}: want altitude_km,wind_mps, got '{l}'",
                                path.display(),
                                n + 1
                            ),
                        ))
                    }
                }
            }
            (a, s)
        }
        None => (w.altitude_km.clone(), w.speed_mps.clone()),
    };
    if alt.len() != spd.len() {
        return Err((
            "speed_mps",
            format!("{} altitudes but {} speeds", alt.len(), spd.len()),
        ));
    }
    if alt.len() > MAX_TABLE || alt.len() == 1 {
        return Err((
            "altitude_km",
            format!("a table has 2..{MAX_TABLE} points, got {}", alt.len()),
        ));
    }
    if alt.windows(2).any(|p| !(p[0] < p[1])) || alt.iter().chain(&spd).any(|x| !x.is_finite()) {
        return Err((
            "altitude_km",
            "altitudes must increase and every value be finite".into(),
        ));
    }
    if spd.iter().any(|x| x.abs() > 300.0) {
        return Err(("speed_mps", "winds beyond 300 m/s".into()));
    }
    let mut p = WindProfile {
        table_len: alt.len(),
        jet_peak_mps: w.jet_peak_mps,
        jet_alt_km: w.jet_alt_km.unwrap_or(d.jet_alt_km),
        jet_fwhm_km: w.jet_fwhm_km.unwrap_or(d.jet_fwhm_km),
        gust_amplitude_mps: w.gust_amplitude_mps,
        gust_alt_km: w.gust_alt_km.unwrap_or(d.gust_alt_km),
        gust_thickness_km: w.gust_thickness_km.unwrap_or(d.gust_thickness_km),
        ..d
    };
    p.table_alt_km[..alt.len()].copy_from_slice(&alt);
    p.table_mps[..spd.len()].copy_from_slice(&spd);
    for (key, x, lo, hi) in [
        ("jet_peak_mps", p.jet_peak_mps, -300.0, 300.0),
        ("jet_alt_km", p.jet_alt_km, 0.0, 100.0),
        ("jet_fwhm_km", p.jet_fwhm_km, 0.1, 100.0),
        ("gust_amplitude_mps", p.gust_amplitude_mps, -200.0, 200.0),
        ("gust_alt_km", p.gust_alt_km, 0.0, 150.0),
        ("gust_thickness_km", p.gust_thickness_km, 0.01, 50.0),
    ] {
        if !(lo..=hi).contains(&x) {
            return Err((key, format!("{x} is outside [{lo}, {hi}]")));
        }
    }
    Ok(p)
}
