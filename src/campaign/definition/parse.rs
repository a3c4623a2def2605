//! Parsing and validating a campaign spec: the TOML as written (spans kept), then each part
//! checked on its own, every error located (file:line:column, the field) by `Src`.

use super::inputs::{self, INPUTS};
use super::spec::{
    leave_probability, sobol_runs, Case, Dist, Integration, ReportSettings, Sampling, Spec,
    SpecError, Study, Success, Sweep, WindSpec, DOMAIN_TOLERANCE, MAX_CHUNK, MAX_RUNS,
};
use crate::backend::BackendChoice;
use crate::guidance::inner::Variant;
use serde::Deserialize;
use std::collections::BTreeMap;
use toml::Spanned;

/// The file as written (spans kept for validation messages).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSpec {
    name: Spanned<String>,
    #[serde(default)]
    description: Option<Spanned<String>>,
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
    unlimited_attitude: bool,
    #[serde(default)]
    variant: Variant,
    #[serde(default)]
    vehicle: Option<Spanned<String>>,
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
    study: Option<Spanned<Study>>,
    #[serde(default)]
    case: Vec<Spanned<BTreeMap<Spanned<String>, Spanned<toml::Value>>>>,
}

/// A table or case of the spec as written: its keys with their spans.
type RawTable = BTreeMap<Spanned<String>, Spanned<toml::Value>>;

/// The spec's text and file name, to locate errors.
pub(super) struct Src<'a> {
    pub text: &'a str,
    pub file: &'a str,
}

impl Src<'_> {
    /// An error at byte span `span` in field `field`.
    pub fn err(&self, span: std::ops::Range<usize>, field: &str, message: String) -> SpecError {
        let (line, column) = line_col(self.text, span.start);
        SpecError {
            file: self.file.to_string(),
            line,
            column,
            field: field.to_string(),
            message,
        }
    }

    /// The span of `key = ...` in the table spanning `table`.
    pub fn key(&self, table: std::ops::Range<usize>, key: &str) -> std::ops::Range<usize> {
        key_span(self.text, table, key)
    }
}

impl Spec {
    /// Parse and validate spec text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Spec, SpecError> {
        parse(text, file, None, None)
    }

    /// Parse spec text whose vehicle is `vehicle`, already read (a campaign's parts carry the
    /// vehicle file's text: the report reads the vehicle the runs flew).
    pub fn parse_with_vehicle(
        text: &str,
        file: &str,
        vehicle: &'static crate::model::VehicleDef,
    ) -> Result<Spec, SpecError> {
        parse(text, file, Some(vehicle), None)
    }

    /// Parse spec text as a campaign recorded it: its vehicle (the paper's where None, as
    /// parts written before vehicle files) and the files it names, read from `files` (key ->
    /// file) instead of the disk.
    pub fn parse_recorded(
        text: &str,
        file: &str,
        vehicle: Option<&'static crate::model::VehicleDef>,
        files: &BTreeMap<String, super::spec::NamedFile>,
    ) -> Result<Spec, SpecError> {
        let vehicle = vehicle.unwrap_or_else(crate::model::VehicleDef::als);
        parse(text, file, Some(vehicle), Some(files))
    }
}

/// `Spec::parse`: the raw TOML, then each part checked and located.
fn parse(
    text: &str,
    file: &str,
    given: Option<&'static crate::model::VehicleDef>,
    recorded: Option<&BTreeMap<String, super::spec::NamedFile>>,
) -> Result<Spec, SpecError> {
    let src = Src { text, file };
    let raw = parse_raw(&src)?;
    check_name(&src, &raw.name)?;
    let vehicle = match given {
        Some(v) => v,
        None => parse_vehicle(&src, &raw.vehicle)?,
    };
    let cases = parse_cases(&src, &raw.case, vehicle)?;
    let runs = check_runs(&src, &raw, &cases)?;
    let (wind, wind_file) = parse_wind(&src, &raw.wind, recorded)?;
    let files = wind_file
        .map(|f| ("wind.file".to_string(), f))
        .into_iter()
        .collect();
    Ok(Spec {
        files,
        chunk: parse_chunk(&src, &raw.chunk)?,
        success: parse_success(&src, &raw.success)?,
        report: parse_report(&src, &raw.report)?,
        wind,
        gimbal_limit: parse_gimbal_limit(&src, &raw.gimbal_limit_deg, vehicle)?,
        vehicle,
        integration: parse_integration(&src, &raw.integration)?,
        dispersions: parse_dispersions(&src, &raw.dispersions, vehicle)?,
        sweep: match &raw.study {
            Some(st) => Some(study_sweep(&src, st, &raw.sweep)?),
            None => parse_sweep(&src, &raw.sweep)?,
        },
        study: raw.study.as_ref().map(|s| s.get_ref().clone()),
        name: raw.name.get_ref().clone(),
        description_span: raw.description.as_ref().map(|d| d.span()),
        description: raw.description.map(|d| d.into_inner()).unwrap_or_default(),
        runs,
        seed: raw.seed,
        sampling: raw.sampling,
        backend: raw.backend,
        alpha_constraint: raw.alpha_constraint,
        pitch_rate_reference: raw.pitch_rate_reference,
        unlimited_attitude: raw.unlimited_attitude,
        variant: raw.variant,
        cases,
        text: text.to_string(),
    })
}

/// The TOML as written; a syntax or type error names the key on its line.
fn parse_raw(src: &Src) -> Result<RawSpec, SpecError> {
    toml::from_str(src.text).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        if let Some(m) = crate::located::missing_key(src.text, span.clone(), e.message()) {
            let mut err = src.err(span, &m.key, m.message);
            if m.top {
                err.line = 0;
            }
            return err;
        }
        let raw = e.message().to_string();
        let msg = crate::located::plain_message(&raw);
        // Name the field in full: its table, its key, the inline table's key.
        let field = crate::located::key_path_at(src.text, span.start, &raw, "(spec)");
        src.err(span, &field, msg)
    })
}

/// The campaign's name: it names the output folder.
fn check_name(src: &Src, name: &Spanned<String>) -> Result<(), SpecError> {
    if name.get_ref().trim().is_empty() {
        return Err(src.err(name.span(), "name", "must not be empty".into()));
    }
    // It names a folder, and a comparison's folder holds two of them: a filesystem takes
    // 255 bytes a name.
    if name.get_ref().len() > MAX_NAME_BYTES {
        return Err(src.err(
            name.span(),
            "name",
            format!(
                "at most {MAX_NAME_BYTES} characters (it names the output folder), got {}",
                name.get_ref().len()
            ),
        ));
    }
    if !name
        .get_ref()
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        return Err(src.err(
            name.span(),
            "name",
            "use letters, digits, '_' and '-' only (it names the output folder)".into(),
        ));
    }
    Ok(())
}

/// The longest campaign name: `compare-A-vs-B` must stay within a filesystem's 255 bytes.
const MAX_NAME_BYTES: usize = 120;

/// The `[[case]]` tables: a name and in-domain deviations each.
fn parse_cases(
    src: &Src,
    raw_cases: &[Spanned<RawTable>],
    vehicle: &crate::model::VehicleDef,
) -> Result<Vec<Case>, SpecError> {
    let mut cases = Vec::new();
    for c in raw_cases {
        let mut name = None;
        let mut values = BTreeMap::new();
        for (k, v) in c.get_ref() {
            if k.get_ref() == "name" {
                name = Some(
                    v.get_ref()
                        .as_str()
                        .ok_or_else(|| src.err(v.span(), "case.name", "must be a string".into()))?
                        .to_string(),
                );
                continue;
            }
            if inputs::index(k.get_ref()).is_none() {
                return Err(src.err(
                    k.span(),
                    &format!("case.{}", k.get_ref()),
                    format!("unknown parameter; known: {}", inputs::keys()),
                ));
            }
            let x = match v.get_ref() {
                toml::Value::Float(f) => *f,
                toml::Value::Integer(i) => *i as f64,
                _ => {
                    return Err(src.err(
                        v.span(),
                        &format!("case.{}", k.get_ref()),
                        "must be a number".into(),
                    ))
                }
            };
            if !x.is_finite() {
                return Err(src.err(
                    v.span(),
                    &format!("case.{}", k.get_ref()),
                    "must be finite".into(),
                ));
            }
            values.insert(k.get_ref().clone(), x);
        }
        let name =
            name.ok_or_else(|| src.err(c.span(), "case", "every [[case]] needs a name".into()))?;
        for (k, v) in c.get_ref() {
            if let Some(j) = inputs::index(k.get_ref()) {
                let (dlo, dhi) = (INPUTS[j].domain)(vehicle);
                let x = values[k.get_ref()];
                if !(dlo..=dhi).contains(&x) {
                    return Err(src.err(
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
    Ok(cases)
}

/// The number of runs against its bounds, the cases and the sampling design.
fn check_runs(src: &Src, raw: &RawSpec, cases: &[Case]) -> Result<usize, SpecError> {
    let runs = *raw.runs.get_ref();
    if runs <= 0 {
        return Err(src.err(
            raw.runs.span(),
            "runs",
            format!("must be positive, got {runs}"),
        ));
    }
    if runs as u64 > MAX_RUNS as u64 {
        return Err(src.err(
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
        return Err(src.err(
            first,
            "dispersions",
            "a spec of [[case]] tables flies exactly those cases: remove [dispersions], or put \
                them in a campaign of their own"
                .into(),
        ));
    }
    if !cases.is_empty() && runs as usize != cases.len() {
        return Err(src.err(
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
            return Err(src.err(raw.runs.span(), "runs", m));
        }
    }
    Ok(runs as usize)
}

/// Runs per chunk (one Parquet part each).
fn parse_chunk(src: &Src, chunk: &Option<Spanned<i64>>) -> Result<usize, SpecError> {
    Ok(match chunk {
        Some(c) if *c.get_ref() <= 0 || *c.get_ref() as u64 > MAX_CHUNK as u64 => {
            return Err(src.err(
                c.span(),
                "chunk",
                format!("must be in 1..={MAX_CHUNK}, got {}", c.get_ref()),
            ))
        }
        Some(c) => *c.get_ref() as usize,
        None => 1000,
    })
}

/// The orbit tolerances a successful run meets.
fn parse_success(src: &Src, success: &Option<Spanned<Success>>) -> Result<Success, SpecError> {
    Ok(match success {
        Some(s) => {
            let v = *s.get_ref();
            if !(v.perigee_tol_km > 0.0 && v.apogee_tol_km > 0.0) {
                return Err(src.err(s.span(), "success", "tolerances must be positive".into()));
            }
            v
        }
        None => Success::default(),
    })
}

/// What the report verifies and records.
fn parse_report(
    src: &Src,
    report: &Option<Spanned<ReportSettings>>,
) -> Result<ReportSettings, SpecError> {
    Ok(match report {
        None => ReportSettings::default(),
        Some(r) => {
            let v = *r.get_ref();
            let at = |key: &str| src.key(r.span(), key);
            let open01 = |x: f64| x > 0.0 && x < 1.0;
            if !open01(v.probability) {
                return Err(src.err(
                    at("probability"),
                    "report.probability",
                    format!("{} is not a share in (0, 1), e.g. 0.99865", v.probability),
                ));
            }
            if !open01(v.confidence) {
                return Err(src.err(
                    at("confidence"),
                    "report.confidence",
                    format!("{} is not a confidence in (0, 1), e.g. 0.9", v.confidence),
                ));
            }
            if v.histories > 10_000 {
                return Err(src.err(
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
                    return Err(src.err(
                        at(key),
                        &format!("report.{key}"),
                        "must be a positive number".into(),
                    ));
                }
            }
            v
        }
    })
}

/// The `[wind]` profile (still air without it) and the CSV file it read, if any: from
/// `recorded` where given (a campaign's own copy), else beside the spec.
fn parse_wind(
    src: &Src,
    wind: &Option<Spanned<WindSpec>>,
    recorded: Option<&BTreeMap<String, super::spec::NamedFile>>,
) -> Result<
    (
        crate::model::wind::WindProfile,
        Option<super::spec::NamedFile>,
    ),
    SpecError,
> {
    Ok(match wind {
        None => (crate::model::wind::WindProfile::default(), None),
        Some(w) => {
            let at = |key: &str| src.key(w.span(), key);
            let from = match recorded {
                Some(files) => super::wind::CsvSource::Recorded(files.get("wind.file")),
                None => super::wind::CsvSource::BesideSpec(src.file),
            };
            super::wind::wind_profile(w.get_ref(), from)
                .map_err(|(key, why)| src.err(at(key), &format!("wind.{key}"), why))?
        }
    })
}

/// The gimbal limit: degrees, or "none".
/// `vehicle = "FILE"`: the vehicle file, relative to the spec's folder, read and checked (its
/// own errors keep their file:line:column, after the spec's line that named it).
fn parse_vehicle(
    src: &Src,
    v: &Option<Spanned<String>>,
) -> Result<&'static crate::model::VehicleDef, SpecError> {
    let Some(v) = v else {
        return Ok(crate::model::VehicleDef::als());
    };
    let base = std::path::Path::new(src.file)
        .parent()
        .unwrap_or(std::path::Path::new("."));
    let path = base.join(v.get_ref());
    let def = crate::model::VehicleDef::load(&path)
        .map_err(|e| src.err(v.span(), "vehicle", e.to_string()))?;
    crate::ocp::hand_over::choose_named(def).map_err(|e| src.err(v.span(), "vehicle", e))
}

fn parse_gimbal_limit(
    src: &Src,
    limit: &Option<Spanned<toml::Value>>,
    vehicle: &crate::model::VehicleDef,
) -> Result<f64, SpecError> {
    Ok(match limit {
        None => vehicle.gimbal_limit_deg.to_radians(),
        Some(v) => {
            let text = match v.get_ref() {
                toml::Value::Float(f) => f.to_string(),
                toml::Value::Integer(i) => i.to_string(),
                toml::Value::String(s) => s.clone(),
                _ => {
                    return Err(src.err(
                        v.span(),
                        "gimbal_limit_deg",
                        "a number of degrees or \"none\"".into(),
                    ))
                }
            };
            crate::sim::parse_gimbal_limit_deg(&text)
                .map_err(|m| src.err(v.span(), "gimbal_limit_deg", m))?
        }
    })
}

/// `[integration]`: the largest step, the step mode and the budget.
fn parse_integration(
    src: &Src,
    integration: &Option<Spanned<Integration>>,
) -> Result<Integration, SpecError> {
    Ok(match integration {
        None => Integration::default(),
        Some(i) => {
            let v = *i.get_ref();
            let at = |key: &str| src.key(i.span(), key);
            if let Err((what, why)) = crate::sim::step::check_request(v.dt, v.max_steps) {
                return Err(src.err(at(what), &format!("integration.{what}"), why));
            }
            v
        }
    })
}

/// `[dispersions]`: known inputs, well-formed distributions that stay in their domains.
fn parse_dispersions(
    src: &Src,
    raw: &BTreeMap<Spanned<String>, Spanned<Dist>>,
    vehicle: &crate::model::VehicleDef,
) -> Result<BTreeMap<String, Dist>, SpecError> {
    let mut dispersions = BTreeMap::new();
    for (k, v) in raw {
        let key = k.get_ref();
        let Some(j) = inputs::index(key) else {
            return Err(src.err(
                k.span(),
                &format!("dispersions.{key}"),
                format!("unknown parameter; known: {}", inputs::keys()),
            ));
        };
        let d = *v.get_ref();
        let field = format!("dispersions.{key}");
        // The error names the distribution's own key in full (dispersions.h0_m.sigma).
        let bad = |sub: &str, m: String| {
            let at = if sub.is_empty() {
                field.clone()
            } else {
                format!("{field}.{sub}")
            };
            Err(src.err(v.span(), &at, m))
        };
        match d {
            Dist::Normal { sigma } if !(sigma >= 0.0 && sigma.is_finite()) => {
                return bad("sigma", format!("sigma must be >= 0, got {sigma}"))
            }
            Dist::TruncatedNormal { sigma, .. } if !(sigma > 0.0 && sigma.is_finite()) => {
                return bad("sigma", format!("sigma must be > 0, got {sigma}"))
            }
            Dist::TruncatedNormal { lo, hi, .. } | Dist::Uniform { lo, hi } if !(lo < hi) => {
                return bad("lo", format!("lo must be < hi, got lo = {lo}, hi = {hi}"))
            }
            Dist::TruncatedNormal { sigma, lo, hi }
                if libm::erfc(-hi / (sigma * 2f64.sqrt()))
                    - libm::erfc(-lo / (sigma * 2f64.sqrt()))
                    < 1e-9 =>
            {
                return bad(
                    "lo",
                    format!(
                        "[lo, hi] = [{lo}, {hi}] holds almost none of a normal of sigma {sigma}"
                    ),
                )
            }
            Dist::Fixed { value } if !value.is_finite() => {
                return bad("value", "value must be finite".into())
            }
            Dist::TruncatedNormal { lo, hi, .. } | Dist::Uniform { lo, hi }
                if !(lo.is_finite() && hi.is_finite()) =>
            {
                return bad(
                    "lo",
                    format!("bounds must be finite, got lo = {lo}, hi = {hi}"),
                )
            }
            _ => {}
        }
        let (dlo, dhi) = (INPUTS[j].domain)(vehicle);
        let p_out = leave_probability(&d, dlo, dhi);
        if p_out.is_nan() {
            // hi - lo beyond what f64 holds (a "huge" uniform): say which bound, not "NaN".
            return bad(
                "",
                format!(
                    "draws leave the physical domain [{dlo}, {dhi}] of {key}: the interval \
                    given is too wide to measure in f64 (hi - lo overflows); bound it within \
                    the domain ({})",
                    INPUTS[j].meaning
                ),
            );
        }
        if !(p_out <= DOMAIN_TOLERANCE) {
            return bad(
                "",
                format!(
                    "draws leave the physical domain [{dlo}, {dhi}] of {key} with probability \
                    {p_out:.3e} (at most {DOMAIN_TOLERANCE:e} allowed; {})",
                    INPUTS[j].meaning
                ),
            );
        }
        dispersions.insert(key.clone(), d);
    }
    Ok(dispersions)
}

/// `[sweep]`: the Iyy scales of an epsilon study.
fn parse_sweep(src: &Src, sweep: &Option<Spanned<Sweep>>) -> Result<Option<Sweep>, SpecError> {
    Ok(match sweep {
        Some(s) => {
            let v = s.get_ref();
            if v.iyy_scale.is_empty() || v.iyy_scale.iter().any(|x| !(*x > 0.0 && *x <= 1000.0)) {
                return Err(src.err(
                    s.span(),
                    "sweep.iyy_scale",
                    "needs one or more scales in (0, 1000]".into(),
                ));
            }
            Some(v.clone())
        }
        None => None,
    })
}

/// The most runs a study point's collapse check flies (on the scalar path, beside the study).
const MAX_COLLAPSE_RUNS: usize = 100_000;

/// `[study]`: its epsilon axis checked, as the sweep of Iyy scales it flies.
fn study_sweep(
    src: &Src,
    study: &Spanned<Study>,
    sweep: &Option<Spanned<Sweep>>,
) -> Result<Sweep, SpecError> {
    if let Some(s) = sweep {
        return Err(src.err(
            s.span(),
            "sweep",
            "a spec with [study] has no [sweep]: the study's epsilon axis gives its points".into(),
        ));
    }
    let st = study.get_ref();
    let a = st.epsilon;
    let at = |key: &str| src.key(study.span(), key);
    // Iyy x eps^2 stays within the sweep's (0, 1000].
    const EPS_MAX: f64 = 31.6;
    const EPS_MIN: f64 = 0.01;
    if !(a.from >= EPS_MIN && a.to <= EPS_MAX && a.from < a.to) {
        return Err(src.err(
            at("epsilon"),
            "study.epsilon",
            format!(
                "from = {} and to = {} must satisfy {EPS_MIN} <= from < to <= {EPS_MAX} (in units                 of the vehicle's own eps_b; Iyy scales as eps^2)",
                crate::output::human(a.from),
                crate::output::human(a.to)
            ),
        ));
    }
    if !(super::spec::MIN_FIT_POINTS..=64).contains(&a.points) {
        return Err(src.err(
            at("epsilon"),
            "study.epsilon.points",
            format!(
                "{} points: a study takes {} to 64 (the order fits need {})",
                a.points,
                super::spec::MIN_FIT_POINTS,
                super::spec::MIN_FIT_POINTS
            ),
        ));
    }
    if !(st.fit_below > 0.0 && st.fit_below.is_finite()) {
        return Err(src.err(
            at("fit_below"),
            "study.fit_below",
            format!(
                "{} is not a positive epsilon",
                crate::output::human(st.fit_below)
            ),
        ));
    }
    if st.collapse_runs > MAX_COLLAPSE_RUNS {
        return Err(src.err(
            at("collapse_runs"),
            "study.collapse_runs",
            format!(
                "{} runs: the collapse check flies at most {MAX_COLLAPSE_RUNS} a point (0 for none)",
                st.collapse_runs
            ),
        ));
    }
    let iyy_scale = st.iyy_scales();
    if iyy_scale.windows(2).any(|w| w[0] >= w[1]) {
        return Err(src.err(
            at("epsilon"),
            "study.epsilon",
            "two points fall on the same epsilon (to 6 digits of Iyy): fewer points, or a             wider range"
                .into(),
        ));
    }
    Ok(Sweep { iyy_scale })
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

use crate::located::line_col;
