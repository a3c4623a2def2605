//! `ascentmc reference`: solve the reduced optimum from scratch, build the gain schedule,
//! write summary.json, reference.parquet, schedule.parquet and the figures, and print Table 4.1
//! and the inner gains beside the paper's.

use crate::guidance::inner::Variant;
use crate::guidance::{build, ScheduleOptions};
use crate::ocp::{Problem, Reference, SolveSettings};
use anyhow::{Context, Result};
use std::path::PathBuf;

/// What `ascentmc reference` solves and builds: the reference, its gain schedule and
/// summary.json's value.
pub struct Solved {
    pub reference: Reference,
    pub gains: crate::guidance::GainBuild,
    pub summary: serde_json::Value,
}

/// Solve the reduced optimum of `vehicle` (the paper's without one) from scratch with `dt`
/// and the arcs of each stage, and build the gain schedule of `variant` for `iyy_scale`.
pub fn solve(
    vehicle: Option<&std::path::Path>,
    dt: f64,
    arcs: (usize, usize),
    variant: Variant,
    iyy_scale: f64,
) -> Result<Solved> {
    let (arcs1, arcs2) = arcs;
    anyhow::ensure!(dt > 0.0 && dt <= 5.0, "--dt must be in (0, 5] s, got {dt}");
    anyhow::ensure!(
        arcs1 >= 1 && arcs2 >= 1,
        "--arcs1 and --arcs2 must be at least 1"
    );
    anyhow::ensure!(
        iyy_scale > 0.0 && iyy_scale.is_finite(),
        "--iyy-scale must be positive, got {iyy_scale}"
    );
    let settings = SolveSettings {
        dt,
        n1: arcs1,
        n2: arcs2,
        ..SolveSettings::default()
    };
    let vehicle = crate::commands::vehicle(vehicle)?;
    let r = Reference::solve(&Problem::of(vehicle), &settings).with_context(|| {
        format!(
            "solving the reference trajectory of {} ({})",
            vehicle.name, vehicle.file
        )
    })?;
    let opts = ScheduleOptions {
        variant,
        iyy_scale,
        ..ScheduleOptions::default()
    };
    let g = build(&r, &opts).context("building the gain schedule")?;
    let v = summary_json(&r, &g, &settings, variant, iyy_scale)?;
    Ok(Solved {
        reference: r,
        gains: g,
        summary: v,
    })
}

#[allow(clippy::too_many_arguments)]
pub fn reference(
    vehicle: Option<PathBuf>,
    out: PathBuf,
    dt: f64,
    arcs1: usize,
    arcs2: usize,
    variant: Variant,
    iyy_scale: f64,
    plots: bool,
    json: bool,
) -> Result<()> {
    let Solved {
        reference: r,
        gains: g,
        summary: v,
    } = solve(vehicle.as_deref(), dt, (arcs1, arcs2), variant, iyy_scale)?;
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    std::fs::write(out.join("summary.json"), serde_json::to_string_pretty(&v)?)?;
    r.table().write_parquet(&out.join("reference.parquet"))?;
    g.schedule.write_parquet(&out.join("schedule.parquet"))?;
    let figures = if plots {
        let dir = out.join("plots");
        std::fs::create_dir_all(&dir)?;
        crate::report::reference::write_figures(&dir, &r, &g).map_err(anyhow::Error::msg)?
    } else {
        vec![]
    };
    if json {
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    print_tables(&r, &g, variant);
    println!();
    println!(
        "  wrote {0}/summary.json, {0}/reference.parquet, {0}/schedule.parquet{1}",
        out.display(),
        if figures.is_empty() {
            String::new()
        } else {
            format!(" and {} figures in {}/plots", figures.len(), out.display())
        }
    );
    Ok(())
}

/// summary.json: the reference's summary, its independent re-integration, the solver's start,
/// the headline inner gains of both variants and the schedule's build.
fn summary_json(
    r: &Reference,
    g: &crate::guidance::GainBuild,
    settings: &SolveSettings,
    variant: Variant,
    iyy_scale: f64,
) -> Result<serde_json::Value> {
    let s = r.summary();
    let check = r.reintegration_check();
    let mut v = serde_json::to_value(&s)?;
    let def = r.problem.vehicle.def;
    v["vehicle"] = def.name.clone().into();
    v["vehicle_file"] = def.file.clone().into();
    v["vehicle_hash"] = def.hash().into();
    v["reintegration_check"] = serde_json::json!({
        "final_dr_m": check[0], "final_dv_mps": check[1], "final_dgamma_rad": check[2], "final_dm_kg": check[3],
        "method": "dimensional reduced equations, controls interpolated (cubic Hermite), \
            Dormand-Prince 5(4) rtol 1e-11"
    });
    v["settings"] = serde_json::to_value(*settings)?;
    v["start"] = serde_json::to_value(&r.start_log)?;
    let [pf, pb, cf, cb] = g.inner.headline();
    v["k_btheta_t0"] = pf.k_btheta.into();
    v["k_bq_t0"] = pf.k_bq.into();
    v["k_btheta_stage_bwd"] = pb.k_btheta.into();
    v["k_bq_stage_bwd"] = pb.k_bq.into();
    v["k_btheta_t0_consistent"] = cf.k_btheta.into();
    v["k_bq_t0_consistent"] = cf.k_bq.into();
    v["k_btheta_stage_bwd_consistent"] = cb.k_btheta.into();
    v["k_bq_stage_bwd_consistent"] = cb.k_bq.into();
    if s.t_stage_s.is_none() {
        // One stage: there is no staging for these gains to be at.
        for k in [
            "k_btheta_stage_bwd",
            "k_bq_stage_bwd",
            "k_btheta_stage_bwd_consistent",
            "k_bq_stage_bwd_consistent",
        ] {
            v[k] = serde_json::Value::Null;
        }
    }
    v["insertion"] = def.target.insertion.describe().into();
    v["schedule_variant"] = serde_json::to_value(variant)?;
    v["schedule_iyy_scale"] = iyy_scale.into();
    v["schedule_build_seconds"] = g.seconds.into();
    v["tau_p_s"] = g.schedule.tau_p.into();
    v["noc_limited_from_mass_kg"] = serde_json::to_value(
        g.outer
            .iter()
            .map(|o| o.limited_from.map(|i| o.mass[i]))
            .collect::<Vec<_>>(),
    )?;
    Ok(v)
}

/// Table 4.1 and the inner gains beside the paper's.
fn print_tables(r: &Reference, g: &crate::guidance::GainBuild, variant: Variant) {
    let s = r.summary();
    let check = r.reintegration_check();
    let [pf, pb, cf, cb] = g.inner.headline();
    let k = crate::paper::INNER_GAINS;
    let p = crate::paper::TABLE_4_1.values;
    println!("reference trajectory (reduced optimal ascent, indirect multiple shooting)");
    println!(
        "  solved in {:.2} s, {} Newton iterations, |F| = {:.2e}",
        s.solve_seconds, s.newton_iterations, s.residual_norm
    );
    println!(
        "  |H(ts-) - H(ts+)| = {:.1e}, |H(tf)| = {:.1e}, min H_theta_theta = {:.3e}",
        s.h_jump_at_staging, s.h_final, s.legendre_clebsch_min
    );
    match (
        s.t_stage_s,
        s.stage_altitude_km,
        s.stage_v_mps,
        s.stage_gamma_deg,
        s.stage_alpha_deg,
    ) {
        (Some(t), Some(h), Some(v), Some(g), Some(a)) => println!(
            "  staging at {t:.4} s: h = {h:.2} km, V = {v:.1} m/s, gamma = {g:.2} deg, alpha = {a:.2} deg"
        ),
        _ => println!("  one stage: no staging"),
    }
    let target = r.problem.target();
    println!(
        "  target {} x {} km{}, insertion {} (true anomaly {:.3} deg)",
        crate::output::human(target.perigee_alt.round() / 1e3),
        crate::output::human(target.apogee_alt.round() / 1e3),
        if target.e == 0.0 { " (circular)" } else { "" },
        r.problem.insertion.describe(),
        s.insertion_anomaly_deg
    );
    println!(
        "  max gimbal {:.3} deg at t = {:.1} s; max qbar {:.0} Pa",
        s.max_gimbal_deg, s.max_gimbal_t_s, s.max_qbar_pa
    );
    println!(
        "  re-integration check: |dr| = {:.2e} m, |dV| = {:.2e} m/s, |dm| = {:.2e} kg",
        check[0], check[1], check[3]
    );
    println!();
    let def = r.problem.vehicle.def;
    if def.hash() != crate::model::VehicleDef::als().hash() {
        // Another vehicle: its own numbers, nothing of the paper's beside them.
        println!(
            "  vehicle {} ({}): m_f = {:.1} kg, t_f = {:.3} s, perigee {:.3} km, apogee {:.3} km",
            def.name, def.file, s.m_f_kg, s.t_f_s, s.perigee_km, s.apogee_km
        );
        if def.initial.flight_path == crate::model::definition::FlightPath::Chosen {
            println!(
                "  hand-over flight-path angle {:.3} deg, chosen by the optimum (lambda_gamma(t0) = 0)",
                def.initial.flight_path_deg
            );
        }
        let at_staging = if s.t_stage_s.is_some() {
            format!(
                ", K_btheta(ts-) {:.4}, K_bq(ts-) {:.4}",
                pb.k_btheta, pb.k_bq
            )
        } else {
            String::new()
        };
        println!(
            "  inner gains (q scaled by tau_p = {:.3} s): K_btheta(t0) {:.4}, K_bq(t0) {:.4}\
            {at_staging} ({variant:?} variant; consistent: {:.4}, {:.4})",
            g.schedule.tau_p, pf.k_btheta, pf.k_bq, cf.k_btheta, cf.k_bq
        );
        println!(
            "  schedule built in {:.2} s from 8 re-solved Table 6.1 perturbations",
            g.seconds
        );
        return;
    }
    println!("  Table 4.1          paper        ours     difference");
    let row = |name: &str, paper: f64, ours: f64, fmt: &dyn Fn(f64) -> String| {
        println!(
            "  {:<10} {:>13} {:>13} {:>12}",
            name,
            fmt(paper),
            fmt(ours),
            fmt(ours - paper)
        );
    };
    row("a (Re)", p.a_re, s.a_re, &|x| format!("{x:.6}"));
    row("e", p.e, s.e, &|x| format!("{x:.5e}"));
    row("perigee km", p.perigee_km, s.perigee_km, &|x| {
        format!("{x:.3}")
    });
    row("apogee km", p.apogee_km, s.apogee_km, &|x| {
        format!("{x:.3}")
    });
    row("m_f kg", p.m_f_kg, s.m_f_kg, &|x| format!("{x:.1}"));
    row("t_f s", p.t_f_s, s.t_f_s, &|x| format!("{x:.3}"));
    println!();
    println!(
        "  inner gains (q scaled by tau_p = {:.3} s)   ours:paper  printed  ours:consistent",
        g.schedule.tau_p
    );
    println!(
        "  K_btheta(t0)                        {:>10.4} {:>8.4} {:>16.4}",
        pf.k_btheta, k[0], cf.k_btheta
    );
    println!(
        "  K_bq(t0)                            {:>10.4} {:>8.4} {:>16.4}",
        pf.k_bq, k[1], cf.k_bq
    );
    println!(
        "  K_btheta(ts-), backward-stable      {:>10.4} {:>8.4} {:>16.4}",
        pb.k_btheta, k[2], cb.k_btheta
    );
    println!(
        "  K_bq(ts-), backward-stable          {:>10.4} {:>8.4} {:>16.4}",
        pb.k_bq, k[3], cb.k_bq
    );
    println!(
        "  schedule ({:?} variant) built in {:.2} s from 8 re-solved Table 6.1 perturbations",
        variant, g.seconds
    );
}
