//! `ascentmc campaign`: run a dispersion campaign and print what it did, with the verdict.

use anyhow::Result;
use std::path::Path;

/// Run the campaign of `spec` with `opts` and print its outcome (and its verdict table when it
/// completed and wrote the report).
pub fn campaign(spec: &Path, opts: crate::campaign::CampaignOptions) -> Result<()> {
    let (shard, skip_report) = (opts.shard, opts.skip_report);
    let o = crate::campaign::run(spec, &opts)?;
    println!(
        "campaign {}: {} chunks run ({} of them damaged parts run again), {} already there, on {} \
            in {:.1} s{}",
        o.out.display(),
        o.chunks_run,
        o.chunks_repaired,
        o.chunks_skipped,
        o.backend,
        o.seconds,
        match (o.complete, skip_report, shard) {
            (true, false, _) => format!(
                "; report: {0}/report.html and {0}/report.md",
                o.out.display()
            ),
            (true, true, _) => format!(
                "; complete, the report is left to `ascentmc report {}`",
                o.out.display()
            ),
            (false, _, Some((i, n))) => format!(
                " (shard {i}/{n} done; the campaign is complete when every shard is: `ascentmc \
                    status {} --shards {n}`)",
                o.out.display()
            ),
            (false, _, None) => " (incomplete: --resume to finish)".to_string(),
        }
    );
    if o.complete && !skip_report {
        // The verdict table and the success line.
        if let Ok(md) = std::fs::read_to_string(o.out.join("report.md")) {
            let lines: Vec<&str> = md.lines().collect();
            let from = lines.iter().position(|l| l.starts_with("| requirement"));
            let to = lines.iter().position(|l| l.starts_with("## Orbit"));
            if let (Some(a), Some(b)) = (from, to) {
                for l in &lines[a..b] {
                    if !l.is_empty() {
                        println!("  {l}");
                    }
                }
            }
        }
    }
    Ok(())
}
