//! `ascentmc submit`: a campaign as a Slurm job array and its report job.

use anyhow::Result;
use std::path::PathBuf;

/// `ascentmc submit`'s options: what it asks of the cluster (`slurm::SubmitOptions`).
#[derive(Clone, Debug, Default, clap::Args)]
pub struct SubmitArgs {
    /// Array tasks (shards).
    #[arg(long)]
    pub tasks: usize,
    /// Slurm partition.
    #[arg(long)]
    pub partition: Option<String>,
    /// Time limit per task (Slurm's format, e.g. 01:00:00).
    #[arg(long)]
    pub time: Option<String>,
    /// GPUs per task (asks for --gres=gpu:K).
    #[arg(long)]
    pub gpus_per_task: Option<usize>,
    /// CPUs per task (rayon is sized from it on the node) [default: 1].
    #[arg(long)]
    pub cpus_per_task: Option<usize>,
    /// Override the spec's backend on the nodes.
    #[arg(long, value_enum)]
    pub backend: Option<crate::backend::BackendChoice>,
    /// Submit the array held (start it with `scontrol release ID`).
    #[arg(long)]
    pub hold: bool,
}

impl From<SubmitArgs> for crate::campaign::execution::slurm::SubmitOptions {
    fn from(a: SubmitArgs) -> Self {
        crate::campaign::execution::slurm::SubmitOptions {
            tasks: a.tasks,
            partition: a.partition,
            time: a.time,
            gpus_per_task: a.gpus_per_task,
            cpus_per_task: a.cpus_per_task,
            backend: a.backend,
            hold: a.hold,
        }
    }
}

/// `ascentmc submit`: validate the spec, write the array and report scripts into OUT/slurm/
/// and submit them (or print them with --dry-run).
pub fn submit(
    spec_path: &std::path::Path,
    out: Option<PathBuf>,
    o: &crate::campaign::execution::slurm::SubmitOptions,
    dry_run: bool,
) -> Result<()> {
    use crate::campaign::execution::slurm;
    let spec = crate::campaign::Spec::load(spec_path)?;
    if o.tasks == 0 {
        anyhow::bail!("--tasks must be at least 1");
    }
    let chunks = spec.runs.div_ceil(spec.chunk);
    if o.tasks > chunks {
        anyhow::bail!(
            "--tasks {}: the campaign has {chunks} chunks of {} runs, so at most {chunks} tasks \
                have work (lower --tasks or the spec's chunk)",
            o.tasks,
            spec.chunk
        );
    }
    let abs = |p: &std::path::Path| -> Result<PathBuf> {
        Ok(if p.is_absolute() {
            p.to_path_buf()
        } else {
            std::env::current_dir()?.join(p)
        })
    };
    let out = abs(&out.unwrap_or_else(|| PathBuf::from("results").join(&spec.name)))?;
    let spec_abs = abs(spec_path)?;
    let exe = std::env::current_exe()?;
    if dry_run {
        let (a, r) = slurm::scripts(&spec.name, &spec_abs, &out, &exe, o);
        println!("# {}/slurm/campaign.sbatch\n{a}", out.display());
        println!("# {}/slurm/report.sbatch\n{r}", out.display());
        println!(
            "# would run: sbatch --parsable{1} {0}/slurm/campaign.sbatch, then sbatch --parsable \
                --dependency=afterany:ID {0}/slurm/report.sbatch",
            out.display(),
            if o.hold { " --hold" } else { "" }
        );
        return Ok(());
    }
    if crate::campaign::execution::manifest::Manifest::load(&out)
        .map_err(anyhow::Error::msg)?
        .is_some()
    {
        anyhow::bail!(
            "{} already holds a campaign: resubmit its unfinished tasks with `sbatch --array=I \
                {}/slurm/campaign.sbatch --resume` (`ascentmc status {} --shards {}` lists them), \
                or choose another --out",
            out.display(),
            out.display(),
            out.display(),
            o.tasks
        );
    }
    let s = slurm::submit(&spec.name, &spec_abs, &out, &exe, o).map_err(anyhow::Error::msg)?;
    println!(
        "submitted array job {} ({} tasks{}) and report job {} (runs after every task has ended)",
        s.array_job,
        o.tasks,
        if o.hold {
            ", held: scontrol release it"
        } else {
            ""
        },
        s.report_job
    );
    println!(
        "  scripts:  {} and {}",
        s.array_script.display(),
        s.report_script.display()
    );
    println!("  watch:    squeue -j {},{}", s.array_job, s.report_job);
    println!(
        "            sacct -j {},{} --format=JobID,State,Elapsed,ExitCode",
        s.array_job, s.report_job
    );
    println!(
        "  progress: ascentmc status {} --shards {}",
        out.display(),
        o.tasks
    );
    println!(
        "  a failed task I: sbatch --array=I {} --resume, then sbatch {}",
        s.array_script.display(),
        s.report_script.display()
    );
    println!("  logs:     {}/slurm/", out.display());
    Ok(())
}
