//! Scale-out on Slurm: one campaign as a job array (one array task = one shard of the shared
//! output folder) and a report job that runs after every task has ended. `ascentmc submit`
//! writes both batch scripts into `OUT/slurm/` and submits them with `sbatch --parsable`;
//! `ascentmc campaign SPEC --shard slurm` reads its shard from the array's environment.

use std::path::{Path, PathBuf};

/// A shard from Slurm's array variables: I = SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN of
/// N = SLURM_ARRAY_TASK_COUNT (or MAX - MIN + 1). `env` looks a variable up.
pub fn shard_from_env(env: &dyn Fn(&str) -> Option<String>) -> Result<(usize, usize), String> {
    let num = |k: &str| -> Result<Option<usize>, String> {
        match env(k) {
            None => Ok(None),
            Some(v) => v
                .trim()
                .parse()
                .map(Some)
                .map_err(|_| format!("{k}={v} is not a number")),
        }
    };
    let id = num("SLURM_ARRAY_TASK_ID")?.ok_or(
        "--shard slurm: SLURM_ARRAY_TASK_ID is not set (not inside a Slurm job array; use --shard \
            I/N)",
    )?;
    let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
    let count = match num("SLURM_ARRAY_TASK_COUNT")? {
        Some(c) => c,
        None => {
            let max = num("SLURM_ARRAY_TASK_MAX")?.ok_or(
                "--shard slurm: neither SLURM_ARRAY_TASK_COUNT nor SLURM_ARRAY_TASK_MAX is set",
            )?;
            max.checked_sub(min).ok_or("SLURM_ARRAY_TASK_MAX < MIN")? + 1
        }
    };
    let i = id
        .checked_sub(min)
        .ok_or("SLURM_ARRAY_TASK_ID < SLURM_ARRAY_TASK_MIN")?;
    if count == 0 || i >= count {
        return Err(format!(
            "--shard slurm: task {id} of an array {min}..{} is not one of {count} shards (an array \
                with gaps? use --shard I/N)",
            min + count.saturating_sub(1)
        ));
    }
    Ok((i, count))
}

/// Size rayon's pool from SLURM_CPUS_PER_TASK inside a Slurm job (unless RAYON_NUM_THREADS
/// says otherwise), so that a task uses the CPUs it was given and no more.
pub fn size_rayon_from_env() {
    if std::env::var_os("RAYON_NUM_THREADS").is_some() {
        return;
    }
    if let Some(n) = std::env::var("SLURM_CPUS_PER_TASK")
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok())
        .filter(|n| *n > 0)
    {
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global();
    }
}

/// What `ascentmc submit` asks of the cluster (its command-line options).
#[derive(Clone, Debug, Default)]
pub struct SubmitOptions {
    /// Array tasks (shards).
    pub tasks: usize,
    /// Slurm partition.
    pub partition: Option<String>,
    /// Time limit per task (Slurm's format, e.g. 01:00:00).
    pub time: Option<String>,
    /// GPUs per task (asks for --gres=gpu:K).
    pub gpus_per_task: Option<usize>,
    /// CPUs per task (rayon is sized from it on the node) [default: 1].
    pub cpus_per_task: Option<usize>,
    /// Override the spec's backend on the nodes.
    pub backend: Option<crate::backend::BackendChoice>,
    /// Submit the array held (start it with `scontrol release ID`).
    pub hold: bool,
}

/// A word for a POSIX shell, single-quoted.
pub(crate) fn shell_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// The two batch scripts: the array (one task per shard) and the report.
pub fn scripts(
    name: &str,
    spec: &Path,
    out: &Path,
    exe: &Path,
    o: &SubmitOptions,
) -> (String, String) {
    let q = |p: &Path| shell_quote(&p.display().to_string());
    let logs = out.join("slurm");
    let mut head = String::new();
    if let Some(p) = &o.partition {
        head += &format!("#SBATCH --partition={p}\n");
    }
    if let Some(t) = &o.time {
        head += &format!("#SBATCH --time={t}\n");
    }
    let cpus = o.cpus_per_task.unwrap_or(1);
    // The choice as `campaign --backend` spells it.
    let backend = o
        .backend
        .map(|b| format!(" --backend {}", b.name()))
        .unwrap_or_default();
    let gres = o
        .gpus_per_task
        .map(|k| format!("#SBATCH --gres=gpu:{k}\n"))
        .unwrap_or_default();
    let n = o.tasks;
    let array = format!(
        "#!/bin/bash\n#SBATCH --job-name=ascentmc-{name}\n#SBATCH --array=0-{last}\n#SBATCH \
            --cpus-per-task={cpus}\n{gres}{head}#SBATCH --output={logs}/task-%A_%a.log\n# Written \
            by `ascentmc submit`: array task I flies shard I/{n} of the campaign into the \
            shared\n# folder (rayon sized from SLURM_CPUS_PER_TASK). Resubmit one failed task \
            with\n#   sbatch --array=I {me} --resume\nset -euo pipefail\nexec {exe} campaign \
            {spec} --out {outq} --shard \"${{SLURM_ARRAY_TASK_ID}}/{n}\" --no-report{backend} \
            \"$@\"\n",
        last = n.saturating_sub(1),
        logs = q(&logs),
        me = q(&logs.join("campaign.sbatch")),
        exe = q(exe),
        spec = q(spec),
        outq = q(out),
    );
    let report = format!(
        "#!/bin/bash\n#SBATCH --job-name=ascentmc-{name}-report\n#SBATCH \
            --cpus-per-task={cpus}\n{head}#SBATCH --output={logs}/report-%j.log\n# Written by \
            `ascentmc submit`: runs after every array task has ended (afterany): the\n# \
            campaign's status, then its report (which refuses an unfinished campaign, naming what \
            is\n# missing and how to finish it).\nset -uo pipefail\n{exe} status {outq} --shards \
            {n}\nexec {exe} report {outq}\n",
        logs = q(&logs),
        exe = q(exe),
        outq = q(out),
    );
    (array, report)
}

/// What was submitted.
#[derive(Clone, Debug)]
pub struct Submitted {
    pub array_job: String,
    pub report_job: String,
    pub array_script: PathBuf,
    pub report_script: PathBuf,
}

fn sbatch(args: &[String]) -> Result<String, String> {
    let o = std::process::Command::new("sbatch")
        .args(args)
        .output()
        .map_err(|e| format!("cannot run sbatch ({e}): is this a Slurm login node?"))?;
    if !o.status.success() {
        return Err(format!(
            "sbatch {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&o.stderr).trim()
        ));
    }
    // --parsable prints "ID" or "ID;cluster".
    let s = String::from_utf8_lossy(&o.stdout);
    Ok(s.trim().split(';').next().unwrap_or("").to_string())
}

/// Write the scripts into `out/slurm/` and submit them: the array, then the report with
/// `--dependency=afterany:ARRAY`.
pub fn submit(
    name: &str,
    spec: &Path,
    out: &Path,
    exe: &Path,
    o: &SubmitOptions,
) -> Result<Submitted, String> {
    let dir = out.join("slurm");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let (a, r) = scripts(name, spec, out, exe, o);
    let (pa, pr) = (dir.join("campaign.sbatch"), dir.join("report.sbatch"));
    for (p, text) in [(&pa, &a), (&pr, &r)] {
        crate::output::write_atomic(p, text.as_bytes()).map_err(|e| e.to_string())?;
    }
    let mut args = vec!["--parsable".to_string()];
    if o.hold {
        args.push("--hold".into());
    }
    args.push(pa.display().to_string());
    let array_job = sbatch(&args)?;
    let report_job = sbatch(&[
        "--parsable".into(),
        format!("--dependency=afterany:{array_job}"),
        pr.display().to_string(),
    ])?;
    Ok(Submitted {
        array_job,
        report_job,
        array_script: pa,
        report_script: pr,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| {
            vars.iter()
                .find(|(a, _)| *a == k)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn the_shard_comes_from_the_array_variables() {
        let e = env(&[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert_eq!(shard_from_env(&e), Ok((2, 4)));
        // A 1-based array 1..8 without COUNT: MIN and MAX.
        let e = env(&[
            ("SLURM_ARRAY_TASK_ID", "8"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "8"),
        ]);
        assert_eq!(shard_from_env(&e), Ok((7, 8)));
        let e = env(&[]);
        assert!(shard_from_env(&e)
            .unwrap_err()
            .contains("not inside a Slurm job array"));
        let e = env(&[
            ("SLURM_ARRAY_TASK_ID", "x"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert!(shard_from_env(&e).unwrap_err().contains("not a number"));
        let e = env(&[
            ("SLURM_ARRAY_TASK_ID", "9"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert!(shard_from_env(&e).unwrap_err().contains("with gaps"));
    }

    #[test]
    fn scripts_ask_for_what_was_asked_and_quote_paths() {
        let o = SubmitOptions {
            tasks: 4,
            partition: Some("gpu".into()),
            time: Some("01:00:00".into()),
            gpus_per_task: Some(1),
            cpus_per_task: Some(8),
            backend: Some(crate::backend::BackendChoice::Gpu),
            ..Default::default()
        };
        let (a, r) = scripts(
            "base",
            Path::new("/s/my spec.toml"),
            Path::new("/o/out"),
            Path::new("/bin/ascentmc"),
            &o,
        );
        for l in [
            "#SBATCH --array=0-3",
            "#SBATCH --gres=gpu:1",
            "#SBATCH --cpus-per-task=8",
            "#SBATCH --partition=gpu",
            "#SBATCH --time=01:00:00",
            "'/s/my spec.toml'",
            "--shard \"${SLURM_ARRAY_TASK_ID}/4\" --no-report --backend gpu",
        ] {
            assert!(a.contains(l), "{l} not in\n{a}");
        }
        assert!(
            r.contains("status /o/out --shards 4")
                && r.contains("exec /bin/ascentmc report /o/out")
        );
        assert!(!r.contains("--gres"), "the report needs no GPU");
        assert_eq!(shell_quote("it's"), "'it'\\''s'");
    }
}
