//! `ascentmc rerun DIR RUN_ID`: one run of a campaign folder flown again and checked against
//! its recorded row; its time history written where asked.

use crate::campaign::execution::rerun::{rerun as fly_again, RerunEngine};
use anyhow::{Context, Result};
use std::path::Path;

/// Fly run `run_id` of `dir` again and print the check (JSON where `json`); the history into
/// `history`. True where every column is bit for bit the recorded one.
pub fn rerun(
    dir: &Path,
    run_id: usize,
    engine: RerunEngine,
    history: Option<&Path>,
    json: bool,
) -> Result<bool> {
    let r = fly_again(dir, run_id, engine, history.is_some()).map_err(anyhow::Error::msg)?;
    if let (Some(path), Some(h)) = (history, &r.history) {
        h.write_parquet(path)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    for d in &r.drift {
        eprintln!("warning: {d}");
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&r.json())?);
        return Ok(r.differences.is_empty());
    }
    let v = r.json();
    let row = &v["row"];
    println!(
        "run {} of {} ({}), flown again on {}:",
        r.run_id,
        r.folder.display(),
        r.part.display(),
        r.engine
    );
    println!(
        "  status {}, m_f {} kg, perigee {} km, apogee {} km, t_f {} s, alpha at staging {} deg",
        row["status"],
        row["m_f_kg"],
        row["perigee_km"],
        row["apogee_km"],
        row["t_f_s"],
        row["alpha_at_staging_deg"]
    );
    if r.differences.is_empty() {
        println!(
            "  bit for bit the recorded row ({} columns)",
            r.row.columns.len()
        );
    } else {
        println!(
            "  differs from the recorded row in {} of {} columns:",
            r.differences.len(),
            r.row.columns.len()
        );
        for (k, a, b) in &r.differences {
            println!("    {k}: {a} recorded, {b} now");
        }
    }
    if let (Some(path), Some(h), Some((dm, dp))) = (history, &r.history, r.history_offset) {
        println!(
            "  history: {} ({} rows; the scalar path's flight of the same inputs, m_f {dm:+.2e} \
            kg and perigee {dp:+.2e} m from the row)",
            path.display(),
            h.rows()
        );
    }
    Ok(r.differences.is_empty())
}
