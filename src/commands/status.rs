//! `ascentmc status`: which chunks of a campaign folder are done, missing, damaged or in
//! flight, per shard, and what to run to finish.

use anyhow::Result;

/// What `status` found, as its exit code says it: 0 every chunk done, 4 some chunk missing or
/// in flight (none damaged), 3 some chunk damaged (1 is an error: no campaign folder; 2 a
/// usage error, as for every command).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Found {
    Complete,
    Incomplete,
    Damaged,
}

impl Found {
    pub fn exit_code(self) -> i32 {
        match self {
            Found::Complete => 0,
            Found::Incomplete => 4,
            Found::Damaged => 3,
        }
    }
}

pub fn status(dir: &std::path::Path, shards: usize, json: bool) -> Result<Found> {
    use crate::campaign::execution::manifest::{chunk_states, ChunkState};
    anyhow::ensure!(shards >= 1, "--shards must be at least 1");
    let (m, points) = chunk_states(dir).map_err(anyhow::Error::msg)?;
    let drift = crate::campaign::execution::manifest::folder_drift(dir, &m);
    let damaged = points
        .iter()
        .any(|p| !p.foreign.is_empty() || p.counts(None).3 > 0);
    let found = if damaged {
        Found::Damaged
    } else if points.iter().all(|p| p.complete()) {
        Found::Complete
    } else {
        Found::Incomplete
    };
    if json {
        // The chunks with a file, by state; the missing ones counted (a campaign may plan
        // 10^9 chunks).
        let v: Vec<serde_json::Value> = points
            .iter()
            .map(|p| {
                let (done, missing, in_flight, damaged) = p.counts(None);
                serde_json::json!({
                    "point": p.label, "chunks": p.chunks, "done": done, "missing": missing,
                    "in_flight": in_flight, "damaged": damaged,
                    "found": p.found.iter().map(|(c, s)| {
                        let mut e = serde_json::json!({"chunk": c, "shard": c % shards});
                        if let (Some(o), serde_json::Value::Object(st)) = (e.as_object_mut(), serde_json::json!(s)) {
                            o.extend(st);
                        }
                        e
                    }).collect::<Vec<_>>(),
                    "foreign": p.foreign.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
                })
            })
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({"campaign_id": m.campaign_id, "runs": m.runs(), "chunks": m.chunks(), "shards": shards, "complete": found == Found::Complete, "points": v, "folder_drift": drift})
            )?
        );
        return Ok(found);
    }
    println!(
        "{}: campaign {} ({} runs in {} chunks of {})",
        dir.display(),
        m.fields["spec_name"].as_str().unwrap_or("?"),
        m.runs(),
        m.chunks(),
        m.chunk()
    );
    for d in &drift {
        println!("  warning: {d}");
    }
    let mut all_done = true;
    let mut unfinished: Vec<usize> = Vec::new();
    for p in &points {
        let name = if p.label.is_empty() {
            String::new()
        } else {
            format!("{} ", p.label)
        };
        for shard in 0..shards {
            let (done, missing, flight, damaged) = p.counts(Some((shard, shards)));
            let planned = done + missing + flight + damaged;
            all_done &= done == planned;
            if done < planned && !unfinished.contains(&shard) {
                unfinished.push(shard);
            }
            let which = if shards > 1 {
                format!("shard {shard}/{shards}: ")
            } else {
                String::new()
            };
            println!(
                "  {name}{which}{done} done, {missing} missing, {flight} in flight, {damaged} \
                damaged"
            );
            for (c, s) in p.found.range(..).filter(|(c, _)| *c % shards == shard) {
                if let ChunkState::Damaged { why } = s {
                    println!("    part-{c:05}: damaged ({why})");
                }
            }
        }
        for f in &p.foreign {
            println!(
                "  {name}{}: foreign (none of this campaign's {} parts: a copy, or another \
                campaign's): remove it",
                f.display(),
                p.chunks
            );
        }
    }
    if !all_done {
        let script = dir.join("slurm").join("campaign.sbatch");
        if script.exists() && shards > 1 {
            let list: Vec<String> = unfinished.iter().map(|s| s.to_string()).collect();
            println!(
                "  finish with: sbatch --array={} {} --resume, then sbatch {}",
                list.join(","),
                script.display(),
                dir.join("slurm").join("report.sbatch").display()
            );
        } else {
            println!(
                "  finish with: ascentmc campaign {} --out {} --resume [--shard I/N]",
                resume_spec(dir, m.runs()),
                dir.display()
            );
        }
    }
    Ok(found)
}

/// The spec to resume with: the folder's own copy (spec.toml) with the folder's run count (a
/// `--runs` given at the start is not in the copy), unless that names a file (its vehicle, a
/// wind table) by a path relative to where the spec was: then the spec the campaign started
/// from.
fn resume_spec(dir: &std::path::Path, runs: usize) -> String {
    let copy = dir.join("spec.toml");
    let names_file = std::fs::read_to_string(&copy)
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .map(|t| {
            t.contains_key("vehicle")
                || t.get("wind")
                    .and_then(|w| w.as_table())
                    .is_some_and(|w| w.contains_key("file"))
        });
    match names_file {
        Some(false) => format!(
            "{} --runs {runs}",
            crate::campaign::execution::slurm::shell_quote(&copy.display().to_string())
        ),
        _ => "SPEC".to_string(),
    }
}
