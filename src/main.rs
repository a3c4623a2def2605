//! The ascentmc command line (thin: the work is in the library).

use anyhow::{Context, Result};
use ascentmc::ocp::{Problem, Reference, SolveSettings};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "ascentmc", version, about = "Monte Carlo dispersion engine for booster ascent guidance with pitch dynamics")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Solve the reduced optimal ascent (the reference trajectory) from scratch.
    Reference {
        /// Output folder for summary.json and reference.parquet.
        #[arg(long, default_value = "results/reference")]
        out: PathBuf,
        /// RK4 step of the shooting arcs [s].
        #[arg(long, default_value_t = SolveSettings::default().dt)]
        dt: f64,
        /// Shooting arcs before staging.
        #[arg(long, default_value_t = SolveSettings::default().n1)]
        arcs1: usize,
        /// Shooting arcs after staging.
        #[arg(long, default_value_t = SolveSettings::default().n2)]
        arcs2: usize,
        /// Print the summary as JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Print the GPU adapter wgpu finds (or why none).
    Adapter,
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Reference { out, dt, arcs1, arcs2, json } => reference(out, dt, arcs1, arcs2, json),
        Command::Adapter => match ascentmc::gpu::GpuContext::new() {
            Ok(ctx) => {
                println!("{}", ctx.adapter_line());
                Ok(())
            }
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(2);
            }
        },
    }
}

fn reference(out: PathBuf, dt: f64, arcs1: usize, arcs2: usize, json: bool) -> Result<()> {
    anyhow::ensure!(dt > 0.0 && dt <= 5.0, "--dt must be in (0, 5] s, got {dt}");
    anyhow::ensure!(arcs1 >= 1 && arcs2 >= 1, "--arcs1 and --arcs2 must be at least 1");
    let settings = SolveSettings { dt, n1: arcs1, n2: arcs2, ..SolveSettings::default() };
    let r = Reference::solve(&Problem::default(), &settings).context("solving the reference trajectory")?;
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let s = r.summary();
    let check = r.reintegration_check();
    let mut v = serde_json::to_value(&s)?;
    v["reintegration_check"] = serde_json::json!({
        "final_dr_m": check[0], "final_dv_mps": check[1], "final_dgamma_rad": check[2], "final_dm_kg": check[3],
        "method": "dimensional reduced equations, controls interpolated (cubic Hermite), Dormand-Prince 5(4) rtol 1e-11"
    });
    v["settings"] = serde_json::to_value(settings)?;
    v["start"] = serde_json::to_value(&r.start_log)?;
    std::fs::write(out.join("summary.json"), serde_json::to_string_pretty(&v)?)?;
    r.table().write_parquet(&out.join("reference.parquet"))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    let p = ascentmc::paper::TABLE_4_1;
    println!("reference trajectory (reduced optimal ascent, indirect multiple shooting)");
    println!("  solved in {:.2} s, {} Newton iterations, |F| = {:.2e}", s.solve_seconds, s.newton_iterations, s.residual_norm);
    println!("  |H(ts-) - H(ts+)| = {:.1e}, |H(tf)| = {:.1e}, min H_theta_theta = {:.3e}", s.h_jump_at_staging, s.h_final, s.legendre_clebsch_min);
    println!("  staging at {:.4} s: h = {:.2} km, V = {:.1} m/s, gamma = {:.2} deg, alpha = {:.2} deg", s.t_stage_s, s.stage_altitude_km, s.stage_v_mps, s.stage_gamma_deg, s.stage_alpha_deg);
    println!("  max gimbal {:.3} deg at t = {:.1} s; max qbar {:.0} Pa", s.max_gimbal_deg, s.max_gimbal_t_s, s.max_qbar_pa);
    println!("  re-integration check: |dr| = {:.2e} m, |dV| = {:.2e} m/s, |dm| = {:.2e} kg", check[0], check[1], check[3]);
    println!();
    println!("  Table 4.1          paper        ours     difference");
    let row = |name: &str, paper: f64, ours: f64, fmt: &dyn Fn(f64) -> String| {
        println!("  {:<10} {:>13} {:>13} {:>12}", name, fmt(paper), fmt(ours), fmt(ours - paper));
    };
    row("a (Re)", p.a_re, s.a_re, &|x| format!("{x:.6}"));
    row("e", p.e, s.e, &|x| format!("{x:.5e}"));
    row("perigee km", p.perigee_km, s.perigee_km, &|x| format!("{x:.3}"));
    row("apogee km", p.apogee_km, s.apogee_km, &|x| format!("{x:.3}"));
    row("m_f kg", p.m_f_kg, s.m_f_kg, &|x| format!("{x:.1}"));
    row("t_f s", p.t_f_s, s.t_f_s, &|x| format!("{x:.3}"));
    println!();
    println!("  wrote {}/summary.json and {}/reference.parquet", out.display(), out.display());
    Ok(())
}
