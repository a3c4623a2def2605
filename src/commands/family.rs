//! `ascentmc family`: make a seeded family of generated vehicles (src/family.rs) and fly each
//! through the whole chain: reference and gains from its file alone (timed, from an empty
//! cache), the nominal closed loop, and a campaign with the baseline's relative dispersions.
//! One row per vehicle in `family.jsonl` and `family.md`; a vehicle that cannot be flown is
//! a row with its refusal.

use crate::backend::BackendChoice;
use crate::campaign::execution::cache::reference_and_schedule;
use crate::campaign::{run as run_campaign, CampaignOptions};
use crate::family::{size, Generated};
use crate::guidance::inner::Variant;
use crate::model::VehicleDef;
use crate::output::human;
use anyhow::{Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What `ascentmc family` is asked for.
pub struct FamilyArgs {
    pub seed: u64,
    pub count: u64,
    pub first: u64,
    pub out: PathBuf,
    /// Runs in each vehicle's campaign (0: no campaign).
    pub runs: usize,
}

/// One vehicle's row.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FamilyRow {
    pub index: u64,
    pub name: String,
    pub stages: usize,
    pub lift_off_t: f64,
    pub payload_t: f64,
    pub perigee_km: f64,
    pub apogee_km: f64,
    pub atmosphere: &'static str,
    pub aerodynamics: &'static str,
    pub gimbal_limit_deg: f64,
    pub hand_over: &'static str,
    pub margin_drawn: f64,
    pub margin_sized: Option<f64>,
    /// Reference plus gains from an empty cache \[s\] (None where refused).
    pub solve_s: Option<f64>,
    /// The refusal, where the chain refused the vehicle.
    pub refused: Option<String>,
    /// Whether the refusal names a physical reason (not a bare solver message).
    pub refusal_physical: Option<bool>,
    pub nominal_status: Option<String>,
    pub runs: Option<u64>,
    pub ok: Option<u64>,
    /// Every status that is not ok, with its count.
    pub failures: Vec<(String, u64)>,
}

impl FamilyRow {
    /// The share of the campaign's runs that reached orbit.
    pub fn ok_fraction(&self) -> Option<f64> {
        match (self.ok, self.runs) {
            (Some(ok), Some(n)) if n > 0 => Some(ok as f64 / n as f64),
            _ => None,
        }
    }
}

/// A refusal names a physical reason when it is one of the chain's physical refusals
/// (propellant, delta-v, thrust-to-weight, a table left, a file's domain), not a solver's bare
/// failure.
fn is_physical(message: &str) -> bool {
    const PHYSICAL: [&str; 6] = [
        "has not the propellant",
        "delta-v",
        "thrust-to-weight",
        "leaves stage",
        "is not on the target orbit",
        "inside the atmosphere",
    ];
    PHYSICAL.iter().any(|p| message.contains(p))
}

/// The dispersions of dispersions/baseline.toml, relative where relative: the initial mass's
/// sigma is 0.1% of the hand-over mass, as the baseline's 1 500 kg of 1 569 t.
pub fn spec_text(name: &str, vehicle_file: &str, mass_kg: f64, runs: usize) -> String {
    format!(
        "# The baseline's dispersion budget (dispersions/baseline.toml) on a generated vehicle.\n\
        name = \"{name}\"\n\
        description = \"baseline dispersions of the generated vehicle {name}\"\n\
        vehicle = \"{vehicle_file}\"\n\
        runs = {runs}\nseed = 20261224\nsampling = \"mc\"\nbackend = \"cpu\"\n\
        alpha_constraint = true\nchunk = 500\n\n\
        [success]\nperigee_tol_km = 2.0\napogee_tol_km = 2.0\n\n\
        [dispersions]\n\
        h0_m = {{ dist = \"normal\", sigma = 20.0 }}\n\
        v0_mps = {{ dist = \"normal\", sigma = 1.0 }}\n\
        gamma0_deg = {{ dist = \"normal\", sigma = 0.1 }}\n\
        theta0_deg = {{ dist = \"normal\", sigma = 0.1 }}\n\
        q0_degps = {{ dist = \"normal\", sigma = 0.05 }}\n\
        m0_kg = {{ dist = \"normal\", sigma = {} }}\n\
        iyy_scale = {{ dist = \"truncated_normal\", sigma = 0.05, lo = -0.15, hi = 0.15 }}\n\
        cl_scale = {{ dist = \"normal\", sigma = 0.05 }}\n\
        cd_scale = {{ dist = \"normal\", sigma = 0.05 }}\n\
        cm_scale = {{ dist = \"truncated_normal\", sigma = 0.10, lo = -0.3, hi = 0.3 }}\n\
        aero_scale = {{ dist = \"normal\", sigma = 0.03 }}\n\
        density_scale = {{ dist = \"normal\", sigma = 0.02 }}\n\
        thrust_scale = {{ dist = \"normal\", sigma = 0.005 }}\n\
        exhaust_velocity_scale = {{ dist = \"normal\", sigma = 0.002 }}\n",
        human((mass_kg * 1e-3).round().max(1.0))
    )
}

/// Fly vehicle `g` through the chain in `dir` (its file, spec, cache and campaign there).
pub fn fly_one(g: &Generated, dir: &Path, runs: usize) -> Result<FamilyRow> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let vfile = dir.join(format!("{}.toml", g.name));
    std::fs::write(&vfile, &g.toml).with_context(|| format!("writing {}", vfile.display()))?;
    let d = &g.draw;
    let mut row = FamilyRow {
        index: d.index,
        name: g.name.clone(),
        stages: d.stages,
        lift_off_t: d.lift_off_kg / 1e3,
        payload_t: g.payload_kg / 1e3,
        perigee_km: d.perigee_km,
        apogee_km: f64::NAN,
        atmosphere: if d.us76 { "us1976" } else { "paper" },
        aerodynamics: if d.table_aero { "table" } else { "appendix_a" },
        gimbal_limit_deg: d.gimbal_limit_deg,
        hand_over: match (d.upper_stage_alone, d.optimal_flight_path) {
            (true, false) => "high",
            (true, true) => "high, optimal angle",
            (false, false) => "ground",
            (false, true) => "ground, optimal angle",
        },
        margin_drawn: d.margin,
        margin_sized: g.sized_margin,
        solve_s: None,
        refused: None,
        refusal_physical: None,
        nominal_status: None,
        runs: None,
        ok: None,
        failures: vec![],
    };
    let def = match VehicleDef::load(&vfile) {
        Ok(def) => def,
        Err(e) => {
            let m = e.to_string();
            row.refusal_physical = Some(is_physical(&m));
            row.refused = Some(m);
            return Ok(row);
        }
    };
    row.apogee_km = def.target.apogee_alt / 1e3;
    let cache = dir.join(".cache");
    std::fs::remove_dir_all(&cache).ok();
    let t0 = Instant::now();
    let def = match crate::ocp::hand_over::choose_named(def) {
        Ok(def) => def,
        Err(m) => {
            row.refusal_physical = Some(is_physical(&m));
            row.refused = Some(m);
            return Ok(row);
        }
    };
    if let Err(e) = reference_and_schedule(&cache, def, Variant::Paper, 1.0) {
        let m = crate::commands::error_chain(&anyhow::Error::new(e));
        row.refusal_physical = Some(is_physical(&m));
        row.refused = Some(m);
        return Ok(row);
    }
    row.solve_s = Some(t0.elapsed().as_secs_f64());
    if runs == 0 {
        return Ok(row);
    }
    let spec = dir.join(format!("{}_spec.toml", g.name));
    std::fs::write(
        &spec,
        spec_text(&g.name, &format!("{}.toml", g.name), def.initial.mass, runs),
    )?;
    let out = dir.join("campaign");
    std::fs::remove_dir_all(&out).ok();
    let opts = CampaignOptions {
        backend: Some(BackendChoice::Cpu),
        runs: Some(runs),
        out: Some(out.clone()),
        cache: Some(cache),
        skip_report: true,
        ..CampaignOptions::default()
    };
    run_campaign(&spec, &opts).map_err(|e| anyhow::anyhow!("{e}"))?;
    let campaign: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("campaign.json"))?)?;
    row.nominal_status = campaign["nominal_closed_loop"]["status"]
        .as_str()
        .map(String::from);
    let statuses = statuses(&out)?;
    row.runs = Some(statuses.iter().map(|s| s.1).sum());
    row.ok = Some(
        statuses
            .iter()
            .find(|s| s.0 == "ok")
            .map(|s| s.1)
            .unwrap_or(0),
    );
    row.failures = statuses.into_iter().filter(|s| s.0 != "ok").collect();
    Ok(row)
}

/// Each status of a campaign's runs with its count, most common first.
fn statuses(dir: &Path) -> Result<Vec<(String, u64)>> {
    let t = crate::campaign::analysis::report::read_runs(dir).map_err(anyhow::Error::msg)?;
    let mut counts: Vec<(String, u64)> = Vec::new();
    if let Some(crate::output::Column::Str(v)) = t.get("status") {
        for s in v {
            match counts.iter_mut().find(|c| &c.0 == s) {
                Some(c) => c.1 += 1,
                None => counts.push((s.clone(), 1)),
            }
        }
    }
    counts.sort_by_key(|c| std::cmp::Reverse(c.1));
    Ok(counts)
}

/// `ascentmc family`.
pub fn family(a: &FamilyArgs) -> Result<Vec<FamilyRow>> {
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let jsonl = a.out.join("family.jsonl");
    let mut log =
        std::fs::File::create(&jsonl).with_context(|| format!("writing {}", jsonl.display()))?;
    let mut rows = Vec::new();
    for i in a.first..a.first + a.count {
        let t0 = Instant::now();
        let g = size(a.seed, i);
        let dir = a.out.join(&g.name);
        let row = fly_one(&g, &dir, a.runs)?;
        // The campaign's parts are the bulk; the row keeps what they said.
        std::fs::remove_dir_all(dir.join("campaign")).ok();
        std::fs::remove_dir_all(dir.join(".cache")).ok();
        eprintln!(
            "{} ({} stage{}, {} t, {} x {} km): {} [{:.1} s]",
            row.name,
            row.stages,
            if row.stages == 1 { "" } else { "s" },
            human(row.lift_off_t.round()),
            human(row.perigee_km.round()),
            human(row.apogee_km.round()),
            describe(&row),
            t0.elapsed().as_secs_f64()
        );
        writeln!(log, "{}", serde_json::to_string(&row)?)?;
        rows.push(row);
    }
    std::fs::write(a.out.join("family.md"), table(&rows))?;
    Ok(rows)
}

/// The outcome of a row in words.
fn describe(r: &FamilyRow) -> String {
    if let Some(why) = &r.refused {
        return format!("refused: {why}");
    }
    match (r.ok, r.runs) {
        (Some(ok), Some(n)) => format!(
            "solved in {:.2} s, nominal {}, {ok} of {n} ok{}",
            r.solve_s.unwrap_or(f64::NAN),
            r.nominal_status.as_deref().unwrap_or("-"),
            if r.failures.is_empty() {
                String::new()
            } else {
                format!(
                    " ({})",
                    r.failures
                        .iter()
                        .map(|(s, n)| format!("{n} {s}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            }
        ),
        _ => format!("solved in {:.2} s", r.solve_s.unwrap_or(f64::NAN)),
    }
}

/// The family's table (Markdown): the totals first, then a row per vehicle.
pub fn table(rows: &[FamilyRow]) -> String {
    let n = rows.len();
    let solved: Vec<&FamilyRow> = rows.iter().filter(|r| r.refused.is_none()).collect();
    let flown: Vec<&FamilyRow> = solved
        .iter()
        .copied()
        .filter(|r| r.runs.is_some())
        .collect();
    let at_99 = flown
        .iter()
        .filter(|r| r.ok_fraction().is_some_and(|f| f >= 0.99))
        .count();
    let physical = rows
        .iter()
        .filter(|r| r.refusal_physical == Some(true))
        .count();
    let mut times: Vec<f64> = solved.iter().filter_map(|r| r.solve_s).collect();
    times.sort_by(f64::total_cmp);
    let median = times.get(times.len() / 2).copied();
    let mut s = format!(
        "{n} vehicles: {} solve ({}), {} refused ({} of them naming a physical reason); of {} \
        flown, {at_99} at 99% ok or better ({}); reference plus gains median {} s, worst {} s.\n\n",
        solved.len(),
        pct(solved.len(), n),
        n - solved.len(),
        physical,
        flown.len(),
        pct(at_99, flown.len()),
        median.map(|t| format!("{t:.2}")).unwrap_or("-".into()),
        times
            .last()
            .map(|t| format!("{t:.2}"))
            .unwrap_or("-".into()),
    );
    s += "| vehicle | stages | lift-off t | payload t | target km | atmosphere | aero | gimbal deg | hand-over | solve s | nominal | ok | failures or refusal |\n";
    s += "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for r in rows {
        s += &format!(
            "| {} | {} | {} | {} | {} x {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            r.name,
            r.stages,
            human((r.lift_off_t * 10.0).round() / 10.0),
            human((r.payload_t * 100.0).round() / 100.0),
            human(r.perigee_km.round()),
            human(r.apogee_km.round()),
            r.atmosphere,
            r.aerodynamics,
            human(r.gimbal_limit_deg),
            r.hand_over,
            r.solve_s.map(|t| format!("{t:.2}")).unwrap_or("-".into()),
            r.nominal_status.as_deref().unwrap_or("-"),
            r.ok_fraction()
                .map(|f| format!("{:.1}%", 100.0 * f))
                .unwrap_or("-".into()),
            match &r.refused {
                Some(why) => why.replace('|', "\\|"),
                None => r
                    .failures
                    .iter()
                    .map(|(s, n)| format!("{n} {s}"))
                    .collect::<Vec<_>>()
                    .join(", "),
            }
        );
    }
    s
}

fn pct(k: usize, n: usize) -> String {
    if n == 0 {
        "-".into()
    } else {
        format!("{:.1}%", 100.0 * k as f64 / n as f64)
    }
}
