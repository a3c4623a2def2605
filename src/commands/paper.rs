//! `ascentmc paper`: Tables 4.1 and 7.1-7.4 flown again beside the printed values.

use crate::guidance::inner::Variant;
use anyhow::{Context, Result};
use std::path::PathBuf;

pub fn paper(
    vehicle: Option<&std::path::Path>,
    json: bool,
    plots: Option<PathBuf>,
    variant: Variant,
    alpha_switch_fraction: f64,
    gimbal_limit: f64,
) -> Result<()> {
    anyhow::ensure!(
        alpha_switch_fraction > 0.0 && alpha_switch_fraction < 1.0,
        "--alpha-switch-fraction must be in (0, 1)"
    );
    let def = crate::commands::vehicle(vehicle)?;
    let settings = crate::sim::SimSettings {
        alpha_switch_fraction,
        gimbal_limit,
        ..crate::sim::SimSettings::default()
    };
    let rep = crate::studies::paper_tables(&settings, variant, def)
        .context("flying the paper's cases")?;
    let other = !std::ptr::eq(def, crate::model::VehicleDef::als());
    if let Some(dir) = &plots {
        std::fs::create_dir_all(dir)?;
        let files =
            crate::report::paper_tables::write_figures(dir, &rep).map_err(anyhow::Error::msg)?;
        eprintln!("wrote {} figures to {}", files.len(), dir.display());
    }
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({"vehicle": def.name, "vehicle_hash": def.hash(), "rows": rep.rows, "dt_s": settings.dt, "variant": variant, "gimbal_limit_deg": crate::sim::gimbal_limit_json(gimbal_limit), "integrator": crate::sim::run::describe(&settings)})
            )?
        );
        return Ok(());
    }
    if other {
        println!(
            "vehicle {} ({}): the paper's cases flown with it, beside the paper's printed \
            values for the paper's vehicle",
            def.name, def.file
        );
    }
    println!(
        "paper tables, ours (RK4 steps <= {} s under step control, {:?} inner gains, alpha \
        switch at {:.1}% of the stage-1 propellant, gimbal limit {}) vs printed; d = ours - paper",
        settings.dt,
        variant,
        100.0 * alpha_switch_fraction,
        if gimbal_limit.is_finite() {
            format!("{} deg", crate::sim::gimbal_limit_text(gimbal_limit))
        } else {
            "none".into()
        }
    );
    println!(
        "{:<5} {:<32} {:>10} {:>10} {:>7} {:>9} {:>9} {:>7} {:>9} {:>9} {:>7} {:>8} {:>5}",
        "table",
        "case",
        "m_f paper",
        "m_f ours",
        "d kg",
        "hp paper",
        "hp ours",
        "d km",
        "ha paper",
        "ha ours",
        "d km",
        "t_f ours",
        "dir"
    );
    for r in &rep.rows {
        println!(
            "{:<5} {:<32} {:>10.0} {:>10.1} {:>+7.1} {:>9.3} {:>9.3} {:>+7.3} {:>9.3} {:>9.3} \
            {:>+7.3} {:>8.3} {:>5}",
            r.table,
            r.case,
            r.paper.m_f_kg,
            r.ours.m_f_kg,
            r.diff.m_f_kg,
            r.paper.perigee_km,
            r.ours.perigee_km,
            r.diff.perigee_km,
            r.paper.apogee_km,
            r.ours.apogee_km,
            r.diff.apogee_km,
            r.ours.t_f_s,
            if r.direction_matches { "ok" } else { "NO" }
        );
    }
    println!(
        "(dir: \"ok\" where our m_f moves from our point-mass optimum in the same direction \
        as the paper's moves from its own; \"NO\" where it does not.)"
    );
    println!();
    println!(
        "alpha at staging with the constraint on (paper Fig. 7.32: the smallest Iyy meets \
        alpha = 0 best):"
    );
    for r in rep.rows.iter().filter(|r| r.table == "7.4") {
        println!(
            "  {:<32} alpha(ts) = {:+.3} deg",
            r.case,
            r.alpha_at_staging_deg.unwrap_or(f64::NAN)
        );
    }
    Ok(())
}
