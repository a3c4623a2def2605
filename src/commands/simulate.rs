//! `ascentmc simulate`: one closed-loop 7-state run from the command line's inputs.

use crate::campaign::definition::inputs::{self, INPUTS};
use crate::campaign::definition::spec::Spec;
use crate::campaign::execution::parts::{part_table, Provenance};
use crate::guidance::inner::Variant;
use crate::guidance::{build, ScheduleOptions};
use crate::ocp::{Problem, Reference, SolveSettings};
use anyhow::{Context, Result};
use std::path::PathBuf;

/// A gimbal limit in degrees (0 < limit <= 90) or "none"; returns radians (infinity for none).
pub fn parse_gimbal_limit(s: &str) -> std::result::Result<f64, String> {
    crate::sim::parse_gimbal_limit_deg(s)
}

/// The run's inputs, one flag per entry of the registry (campaign::definition::inputs), named
/// after its Parquet column and taking the value flown in the column's unit: the initial state
/// as absolute values, the scales as factors (1 = nominal). Absent inputs fly the paper's
/// nominal run (the initial pitch rate follows V0, gamma0 and r0 unless given).
#[derive(Clone, Debug, Default)]
pub struct InputFlags {
    /// (registry index, value flown) of each flag given.
    pub values: Vec<(usize, f64)>,
}

impl clap::FromArgMatches for InputFlags {
    fn from_arg_matches(m: &clap::ArgMatches) -> Result<Self, clap::Error> {
        let mut f = InputFlags::default();
        f.update_from_arg_matches(m)?;
        Ok(f)
    }
    fn update_from_arg_matches(&mut self, m: &clap::ArgMatches) -> Result<(), clap::Error> {
        for (j, input) in INPUTS.iter().enumerate() {
            if let Some(v) = m.get_one::<f64>(input.column) {
                self.values.retain(|(k, _)| *k != j);
                self.values.push((j, *v));
            }
        }
        Ok(())
    }
}

impl clap::Args for InputFlags {
    fn augment_args(cmd: clap::Command) -> clap::Command {
        INPUTS.iter().fold(cmd, |c, input| {
            c.arg(
                clap::Arg::new(input.column)
                    .long(input.flag())
                    .value_name(input.column_unit.to_uppercase())
                    .value_parser(clap::value_parser!(f64))
                    .allow_negative_numbers(true)
                    .help(if input.unit == "-" {
                        format!(
                            "{} [{}] (a campaign's {}: the factor less 1)",
                            input.column_meaning, input.column_unit, input.key
                        )
                    } else {
                        format!(
                            "{} [{}] (a campaign's {}: the deviation from nominal in {})",
                            input.column_meaning, input.column_unit, input.key, input.unit
                        )
                    })
                    .help_heading("Inputs (the value flown, as in a campaign's columns)"),
            )
        })
    }
    fn augment_args_for_update(cmd: clap::Command) -> clap::Command {
        Self::augment_args(cmd)
    }
}

/// The wind flown through, as a spec's `[wind]` gives it (its keys as flags; still air without
/// any): a table from a CSV file, a jet, a 1-cosine gust (docs/model.md, model::wind).
#[derive(clap::Args, Clone, Debug, Default)]
#[command(next_help_heading = "Wind (a spec's [wind] keys)")]
pub struct WindFlags {
    /// Wind table: a CSV file of altitude_km,wind_mps lines ('#' comments, a header allowed).
    #[arg(long, value_name = "CSV")]
    pub wind_file: Option<String>,
    /// Jet stream peak along-track wind [m/s] (positive: a tail wind).
    #[arg(long, value_name = "M/S", allow_negative_numbers = true)]
    pub jet_peak_mps: Option<f64>,
    /// Altitude of the jet's peak [km] (default: the model's).
    #[arg(long, value_name = "KM")]
    pub jet_alt_km: Option<f64>,
    /// Full width at half maximum of the jet [km] (default: the model's).
    #[arg(long, value_name = "KM")]
    pub jet_fwhm_km: Option<f64>,
    /// 1-cosine gust amplitude [m/s].
    #[arg(long, value_name = "M/S", allow_negative_numbers = true)]
    pub gust_amplitude_mps: Option<f64>,
    /// Altitude where the gust starts [km] (default: the model's).
    #[arg(long, value_name = "KM")]
    pub gust_alt_km: Option<f64>,
    /// Thickness of the gust layer [km] (default: the model's).
    #[arg(long, value_name = "KM")]
    pub gust_thickness_km: Option<f64>,
}

impl WindFlags {
    /// The profile, checked as a spec's `[wind]` is (an error names the flag).
    pub fn profile(&self) -> Result<crate::model::wind::WindProfile> {
        let w = crate::campaign::definition::spec::WindSpec {
            file: self.wind_file.clone(),
            jet_peak_mps: self.jet_peak_mps.unwrap_or(0.0),
            jet_alt_km: self.jet_alt_km,
            jet_fwhm_km: self.jet_fwhm_km,
            gust_amplitude_mps: self.gust_amplitude_mps.unwrap_or(0.0),
            gust_alt_km: self.gust_alt_km,
            gust_thickness_km: self.gust_thickness_km,
            ..Default::default()
        };
        w.profile("./simulate").map_err(|(key, why)| {
            let flag = if key == "file" { "wind_file" } else { key };
            anyhow::anyhow!("--{}: {why}", flag.replace('_', "-"))
        })
    }
}

#[derive(clap::Args)]
pub struct SimulateArgs {
    /// The vehicle and mission file (docs/vehicle.md; default: the paper's, vehicles/als.toml).
    #[arg(long)]
    pub vehicle: Option<PathBuf>,
    #[command(flatten)]
    pub inputs: InputFlags,
    #[command(flatten)]
    pub wind: WindFlags,
    /// Rebuild the inner gains for this Iyy scale (epsilon studies; default: the nominal's).
    #[arg(long, default_value_t = 1.0)]
    pub gains_iyy_scale: f64,
    /// Switch the commanded pitch to gamma at 95% of the stage-1 burn (alpha = 0 at staging).
    #[arg(long)]
    pub alpha_constraint: bool,
    /// Track the reference's pitch rate instead of q_ref = 0 (beyond the paper).
    #[arg(long)]
    pub pitch_rate_reference: bool,
    /// Diagnostic: fly without the neighboring-optimal (outer-loop) corrections.
    #[arg(long)]
    pub no_outer_loop: bool,
    /// The paper's law: the attitude term not limited to the gimbal's travel (a command step
    /// beyond it saturates the gimbal instead of being flown as a slew).
    #[arg(long)]
    pub unlimited_attitude: bool,
    /// Fraction of the stage-1 propellant burnt at the alpha switch (default: the vehicle
    /// file's; the paper's 0.95).
    #[arg(long)]
    pub alpha_switch_fraction: Option<f64>,
    /// Largest RK4 step [s] (the step control takes shorter ones where needed), 1e-3..2.
    #[arg(long, default_value_t = crate::sim::SimSettings::default().dt)]
    pub dt: f64,
    /// Step control: adaptive (pitch-mode bound and error check) or fixed (exactly --dt).
    #[arg(long, value_enum, default_value_t = crate::sim::StepMode::Adaptive)]
    pub step_mode: crate::sim::StepMode,
    /// Step budget of the run: past it the run ends with status step_unresolved.
    #[arg(long, default_value_t = crate::sim::StepControl::default().max_steps)]
    pub max_steps: u32,
    /// Gimbal limit |beta| [deg], or "none" (default: the vehicle file's; the paper's vehicle
    /// 10, docs/model.md R9: the paper states none).
    #[arg(long, value_parser = parse_gimbal_limit)]
    pub gimbal_limit_deg: Option<f64>,
    /// Inner-gain variant (docs/model.md R6): paper (printed B_beta) or consistent.
    #[arg(long, value_enum, default_value_t = Variant::Paper)]
    pub variant: Variant,
    /// Write the time history to this Parquet file.
    #[arg(long)]
    pub history: Option<PathBuf>,
    /// Print the terminal summary as JSON.
    #[arg(long)]
    pub json: bool,
}

impl Default for SimulateArgs {
    /// The command line's defaults (its attributes above, the one place they are stated): the
    /// paper's nominal run on the default vehicle.
    fn default() -> Self {
        use clap::{Args, FromArgMatches};
        let cmd = SimulateArgs::augment_args(clap::Command::new("simulate"));
        SimulateArgs::from_arg_matches(&cmd.get_matches_from(["simulate"]))
            .expect("the command line's defaults parse")
    }
}

/// One run flown: the summary `simulate --json` prints, the result, the settings it flew with,
/// the point-mass optimum's final mass and, where asked, the time history.
pub struct Simulated {
    pub json: serde_json::Value,
    pub result: crate::sim::RunResult,
    pub settings: crate::sim::SimSettings,
    pub m_f_point_mass: f64,
    pub history: Option<crate::output::Table>,
    pub vehicle: &'static crate::model::VehicleDef,
}

/// Fly the run `a` describes (its `history` and `json` fields aside): the reference solved,
/// the schedule built and the closed loop flown; the time history kept where `history`.
pub fn fly_one(a: &SimulateArgs, history: bool) -> Result<Simulated> {
    use crate::sim::{fly, SimSettings};
    let vehicle = crate::commands::vehicle(a.vehicle.as_deref())?;
    let re = vehicle.planet.radius;
    if let Err((what, why)) = crate::sim::step::check_request(a.dt, a.max_steps) {
        let hint = if what == "dt" {
            " (the step control shortens steps where the dynamics ask; a smaller --dt only \
                multiplies the work)"
        } else {
            ""
        };
        anyhow::bail!("--{} {why}{hint}", what.replace('_', "-"));
    }
    // The gains' pitch inertia within the true one's domain (a campaign's iyy_scale).
    let k = a.gains_iyy_scale;
    anyhow::ensure!(
        (1e-6..=1000.0).contains(&k),
        "--gains-iyy-scale must be a factor within 1e-6 to 1000 (the pitch inertia's domain, as \
         iyy_scale's), got {}",
        if k.is_finite() {
            crate::output::human(k)
        } else {
            k.to_string()
        }
    );
    let (dev, p) = inputs::from_flown(vehicle, &a.inputs.values, a.alpha_constraint)
        .map_err(anyhow::Error::msg)?;
    let mut s = SimSettings {
        dt: a.dt,
        gimbal_limit: a
            .gimbal_limit_deg
            .unwrap_or(vehicle.gimbal_limit_deg.to_radians()),
        saturation_allowance: vehicle.saturation_allowance_s,
        ..SimSettings::default()
    };
    s.step.mode = a.step_mode;
    s.step.max_steps = a.max_steps;
    s.law.pitch_rate_reference = a.pitch_rate_reference;
    s.law.no_outer_loop = a.no_outer_loop;
    s.law.unlimited_attitude = a.unlimited_attitude;
    let switch = a
        .alpha_switch_fraction
        .unwrap_or(vehicle.alpha_switch_fraction);
    anyhow::ensure!(
        switch > 0.0 && switch < 1.0,
        "--alpha-switch-fraction must be in (0, 1)"
    );
    s.alpha_switch_fraction = switch;
    s.wind = a.wind.profile()?;
    let r =
        Reference::solve(&Problem::of(vehicle), &SolveSettings::default()).with_context(|| {
            format!(
                "solving the reference trajectory of {} ({})",
                vehicle.name, vehicle.file
            )
        })?;
    let g = build(
        &r,
        &ScheduleOptions {
            variant: a.variant,
            iyy_scale: a.gains_iyy_scale,
            ..ScheduleOptions::default()
        },
    )
    .with_context(|| {
        if a.gains_iyy_scale == 1.0 {
            "building the gain schedule".to_string()
        } else {
            format!(
                "building the gain schedule for --gains-iyy-scale {}",
                crate::output::human(a.gains_iyy_scale)
            )
        }
    })?;
    let mut hist = Vec::new();
    let res = fly(
        &g.schedule,
        &r.problem.vehicle,
        &p,
        &s,
        history.then_some(&mut hist),
    );
    let history = history.then(|| crate::sim::history::history_table(&hist, &p, &s, re));
    // The run as a campaign's part holds it: one row of the same columns (a spec of one run
    // with this run's settings and the default [success] tolerances).
    let mut spec = Spec::parse_with_vehicle("name = \"simulate\"\nruns = 1\n", "simulate", vehicle)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    spec.alpha_constraint = a.alpha_constraint;
    let row = part_table(
        &spec,
        0,
        &[dev],
        std::slice::from_ref(&res),
        1.0,
        &Provenance {
            campaign: "simulate",
            backend: "cpu",
            adapter: "scalar",
        },
    );
    let mut v = serde_json::Value::Object(row.row_json(0));
    for k in ["run_id", "campaign", "sweep_iyy_scale"] {
        v.as_object_mut().map(|o| o.remove(k));
    }
    v["vehicle"] = vehicle.name.clone().into();
    v["vehicle_hash"] = vehicle.hash().into();
    v["point_mass_m_f_kg"] = r.last().m.into();
    v["gimbal_limit_deg"] = crate::sim::gimbal_limit_json(s.gimbal_limit);
    v["integrator"] = crate::sim::run::describe(&s).into();
    Ok(Simulated {
        json: v,
        result: res,
        settings: s,
        m_f_point_mass: r.last().m,
        history,
        vehicle,
    })
}

/// The exit code of a run that flew but is not "ok" (its status printed, or in `--json`).
pub const NOT_OK_EXIT: i32 = 5;

/// `ascentmc simulate`: fly, print, write the history; whether the run is "ok" (the binary
/// exits NOT_OK_EXIT when it is not).
pub fn simulate(a: SimulateArgs) -> Result<bool> {
    let Simulated {
        json: v,
        result: res,
        settings: s,
        m_f_point_mass,
        history,
        vehicle,
    } = fly_one(&a, a.history.is_some())?;
    let rows = history.as_ref().map(|t| t.rows()).unwrap_or(0);
    if let (Some(path), Some(t)) = (&a.history, &history) {
        t.write_parquet(path)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    let re = vehicle.planet.radius;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!(
            "closed-loop run: {} (RK4, {} steps of at most {} s, {} rejected, {:?} inner \
            gains{}{}{})",
            res.status.name(),
            res.steps,
            a.dt,
            res.rejected_steps,
            a.variant,
            if a.alpha_constraint {
                ", alpha constraint"
            } else {
                ""
            },
            if a.pitch_rate_reference {
                ", pitch-rate reference"
            } else {
                ""
            },
            if a.unlimited_attitude {
                ", attitude term unlimited"
            } else {
                ""
            }
        );
        println!(
            "  t_f = {:.3} s, m_f = {:.1} kg (point-mass optimum {:.1} kg)",
            res.t_f, res.m_f, m_f_point_mass
        );
        println!(
            "  orbit: a = {:.6} Re, e = {:.5e}, perigee {:.3} km, apogee {:.3} km",
            res.a / re,
            res.e,
            res.perigee_alt / 1e3,
            res.apogee_alt / 1e3
        );
        let reached: Vec<_> = res.separations.iter().filter(|s| s.t.is_finite()).collect();
        for (k, at) in reached.iter().enumerate() {
            println!(
                "  separation {} at {:.3} s: h = {:.3} km, V = {:.1} m/s, qbar = {:.0} Pa, \
                alpha = {:.3} deg, q = {:.4} deg/s",
                k + 1,
                at.t,
                at.h / 1e3,
                at.v,
                at.qbar,
                at.alpha.to_degrees(),
                at.q.to_degrees()
            );
        }
        if reached.is_empty() {
            if vehicle.stages.len() == 1 {
                println!("  one stage: no staging");
            } else {
                println!("  no staging: the run ended before its first separation");
            }
        }
        println!(
            "  max qbar {:.0} Pa, max |alpha| {:.2} deg, max |beta| {:.2} deg (commanded \
            {:.2} deg; limit {}), max |q| {:.3} deg/s",
            res.peaks.max_qbar,
            res.peaks.max_abs_alpha.to_degrees(),
            res.peaks.max_abs_beta.to_degrees(),
            res.peaks.max_abs_beta_cmd.to_degrees(),
            crate::sim::gimbal_limit_text(s.gimbal_limit),
            res.peaks.max_abs_q.to_degrees()
        );
        println!(
            "  gimbal at its limit for {:.3} s (allowed {:.1} s)",
            res.saturated_time, s.saturation_allowance
        );
        if let Some(path) = &a.history {
            println!("  history: {} ({rows} rows)", path.display());
        }
    }
    Ok(res.status == crate::sim::Status::Ok)
}
