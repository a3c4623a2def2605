//! The binary's error paths: bad inputs refused at once with a message naming the option, and
//! exit code 1, before any solving starts.

use std::process::Command;

fn ascentmc(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_ascentmc"))
        .args(args)
        .output()
        .expect("run ascentmc");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn simulate_refuses_a_step_no_run_could_finish_with() {
    let (code, out, err) = ascentmc(&["simulate", "--dt", "1e-9"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("--dt must be in [0.001, 2] s"), "{err}");
    assert!(out.is_empty(), "refused before any flight printed: {out}");
    let (code, _, err) = ascentmc(&["simulate", "--max-steps", "0"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("--max-steps"), "{err}");
}

#[test]
fn simulate_names_the_gains_iyy_scale_outside_its_domain() {
    for bad in ["1e308", "0", "-1", "2000", "nan"] {
        let (code, out, err) = ascentmc(&["simulate", "--gains-iyy-scale", bad]);
        assert_eq!(code, 1, "{bad}: {err}");
        assert!(
            err.contains("--gains-iyy-scale must be a factor within 1e-6 to 1000"),
            "{bad}: {err}"
        );
        assert!(out.is_empty(), "{bad}: refused before any flight: {out}");
    }
}

#[test]
fn simulate_takes_a_gimbal_limit_in_degrees_or_none_and_nothing_else() {
    for bad in ["0", "-3", "91", "wide"] {
        let (code, _, err) = ascentmc(&["simulate", "--gimbal-limit-deg", bad]);
        assert_eq!(code, 2, "{bad}: clap usage error expected: {err}");
        assert!(err.contains("gimbal limit"), "{bad}: {err}");
    }
}

#[test]
fn simulate_takes_negative_values_in_their_own_argument() {
    // The default q0 is negative: a user must be able to type one.
    let (code, out, err) = ascentmc(&["simulate", "--json", "--q0-degps", "-0.069"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("\"status\""));
}

#[test]
fn simulate_json_reports_the_gimbal_limit_the_integrator_and_the_step_counts() {
    let (code, out, err) = ascentmc(&["simulate", "--json", "--gimbal-limit-deg", "none"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(v["gimbal_limit_deg"], "none");
    assert_eq!(v["status"], "ok");
    // Steps of one or two seconds where the error allows, shorter where it asks and before
    // staging: about 490 (a 0.2 s cap would take 2 400).
    let steps = v["steps"].as_u64().unwrap();
    assert!((350..800).contains(&steps), "{steps}");
    assert!(v["integrator"]
        .as_str()
        .unwrap()
        .contains("pitch-mode bound"));
    assert!(v["max_abs_beta_cmd_deg"].as_f64().unwrap() >= v["max_abs_beta_deg"].as_f64().unwrap());
}

/// The paper's vehicle peaks in axial acceleration at cutoff, in vacuum with the gimbal near
/// 0: the three stage-2 engines' vacuum thrust (3 x 2 585 880 N) over the mass at cutoff and
/// the planet's g0 (vehicles/als.toml: 9.807 m/s^2), to the cosine of the gimbal and the
/// pressure at 150 km.
#[test]
fn the_largest_axial_acceleration_is_the_thrust_over_the_mass_at_cutoff() {
    let (code, out, err) = ascentmc(&["simulate", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    let f = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k}: {}", v[k]));
    let want = 3.0 * 2_585_880.0 / (f("m_f_kg") * 9.807);
    let got = f("max_axial_accel_g");
    assert!((got / want - 1.0).abs() < 1e-4, "{got} g against {want} g");
    assert!((f("max_axial_accel_t_s") - f("t_f_s")).abs() < 1e-9);
}

fn tmpdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("ascentmc-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn every_command_exits_as_documented() {
    // Usage errors are clap's: exit 2.
    assert_eq!(ascentmc(&["no-such-command"]).0, 2);
    assert_eq!(ascentmc(&["simulate", "--no-such-flag"]).0, 2);
    // Refused inputs: exit 1 and a message naming the input.
    let (code, _, err) = ascentmc(&["reference", "--dt", "0"]);
    assert_eq!(code, 1);
    assert!(err.contains("--dt must be in (0, 5]"), "{err}");
    let (code, _, err) = ascentmc(&["bench", "--runs", "0"]);
    assert_eq!(code, 1);
    assert!(err.contains("--runs must be positive"), "{err}");
    let (code, _, err) = ascentmc(&["bench", "--runs", "4", "--fixed-dt", "5"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("--fixed-dt must be in [0.001, 2] s, got 5"),
        "{err}"
    );
    let (code, _, err) = ascentmc(&[
        "bench",
        "--runs",
        "4",
        "--fixed-dt",
        "0.2",
        "--compare-step-modes",
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("--fixed-dt and --compare-step-modes"), "{err}");
    assert_eq!(
        ascentmc(&["bench", "--accuracy", "--compare-step-modes"]).0,
        2,
        "clap refuses the pair"
    );
    let (code, _, err) = ascentmc(&["paper", "--alpha-switch-fraction", "1.5"]);
    assert_eq!(code, 1);
    assert!(err.contains("--alpha-switch-fraction"), "{err}");
    let nothing = tmpdir("nothing");
    std::fs::create_dir_all(&nothing).unwrap();
    let (code, _, err) = ascentmc(&["report", nothing.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(err.contains("not a campaign folder"), "{err}");
    // A negative run count is said in words, not taken for a flag (clap's tip).
    let (code, _, err) = ascentmc(&["campaign", "dispersions/baseline.toml", "--runs", "-1"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("a campaign needs at least one run, got -1") && !err.contains("tip:"),
        "{err}"
    );
    let (code, _, err) = ascentmc(&["campaign", "/no/such/spec.toml"]);
    assert_eq!(code, 1);
    assert!(err.contains("/no/such/spec.toml"), "{err}");
    // adapter: 0 with an adapter line naming the backend and the f64 feature, 2 without one
    // (a failure where CI demands a GPU).
    let (code, out, err) = ascentmc(&["adapter"]);
    let required = std::env::var("ASCENTMC_REQUIRE_GPU").is_ok_and(|v| v == "1");
    match code {
        0 => assert!(
            out.contains(", backend ") && out.contains("shader_f64 "),
            "adapter line: {out}"
        ),
        2 => assert!(!required && !err.is_empty(), "{err}"),
        _ => panic!("adapter: exit {code}: {out} {err}"),
    }
}

#[test]
fn the_json_contracts_hold() {
    let out = tmpdir("reference");
    let (code, text, err) = ascentmc(&[
        "reference",
        "--json",
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&text).expect("reference --json");
    for k in [
        "m_f_kg",
        "t_f_s",
        "k_btheta_t0",
        "k_bq_t0",
        "k_btheta_t0_consistent",
        "tau_p_s",
        "reintegration_check",
    ] {
        assert!(!v[k].is_null(), "reference --json lacks {k}");
    }
    for f in ["summary.json", "reference.parquet", "schedule.parquet"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let (code, text, err) = ascentmc(&["paper", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&text).expect("paper --json");
    assert_eq!(v["rows"].as_array().map(|r| r.len()), Some(10));
    assert_eq!(v["gimbal_limit_deg"], 10.0);
    let (code, text, err) = ascentmc(&["bench", "--backend", "cpu", "--runs", "16", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&text).expect("bench --json");
    assert!(v["trajectories_per_second"].as_f64().unwrap() > 0.0);
    // Four right-hand sides per step attempt and a few more at events: about 2 200 a run.
    let rhs = v["rhs_evaluations_per_run"].as_f64().expect("rhs per run");
    assert!((1500.0..3000.0).contains(&rhs), "{rhs}");
    assert_eq!(v["step_mode"], "adaptive");
    assert_eq!(v["backend"], "cpu");
    // The adapter as the parts' `adapter` column names it.
    assert_eq!(v["adapter"], "rayon");
    // The engine it names: the lane engine with its width and instruction set, or the scalar
    // path, with the thread count it also reports.
    let threads = v["threads"].as_u64().expect("threads");
    let precision = v["precision"].as_str().expect("precision");
    let engines = [
        format!("f64 lane engine, 8 lanes (avx512), rayon on {threads} threads"),
        format!("f64 lane engine, 4 lanes (avx2), rayon on {threads} threads"),
        format!("f64 scalar path, rayon on {threads} threads"),
    ];
    assert!(engines.iter().any(|e| e == precision), "{precision}");
    assert!(
        err.lines()
            .any(|l| l == format!("backend: cpu ({precision})")),
        "the backend line on stderr names the same engine: {err}"
    );
}

#[test]
fn compare_refuses_folders_that_are_not_campaigns() {
    let dir = std::env::temp_dir().join(format!("ascentmc-cli-compare-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("a")).unwrap();
    let a = dir.join("a").display().to_string();
    let (code, _, err) = ascentmc(&[
        "compare",
        &a,
        &a,
        "--out",
        &dir.join("o").display().to_string(),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("not a campaign folder"), "{err}");
    assert!(
        !dir.join("o").exists(),
        "nothing written for a refused comparison"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Too few runs to demonstrate a requirement (fewer than 1 705 for 99.865% at 90%) is "not
/// demonstrated" with the runs it would take, never "not met" with an infinite bound.
#[test]
fn a_campaign_too_small_to_demonstrate_says_so() {
    let dir = tmpdir("small");
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("small.toml");
    std::fs::write(
        &spec,
        "name = \"small\"\nruns = 32\nbackend = \"cpu\"\n[report]\nhistories = 0\n\
         [dispersions]\nv0_mps = { dist = \"normal\", sigma = 1.0 }\n",
    )
    .unwrap();
    let out = dir.join("out");
    let (code, text, err) = ascentmc(&[
        "campaign",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let verdict: Vec<&str> = md
        .lines()
        .filter(|l| l.starts_with("| perigee miss") || l.starts_with("| reached orbit"))
        .collect();
    assert_eq!(verdict.len(), 2, "{md}");
    for row in verdict.iter().chain(
        text.lines()
            .filter(|l| l.contains("| perigee miss"))
            .collect::<Vec<_>>()
            .iter(),
    ) {
        assert!(row.contains("**not demonstrated**"), "{row}");
        assert!(row.contains("1705 without failure"), "{row}");
        assert!(!row.contains("not met") && !row.contains("inf"), "{row}");
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["verdict.perigee_miss.verdict"], "not demonstrated");
    assert_eq!(v["verdict.perigee_miss.met"], false);
    // The manifest says when it was written as an RFC 3339 UTC timestamp.
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    let written = m["provenance"]["written"].as_str().expect("written");
    let b = written.as_bytes();
    assert!(
        b.len() == 20
            && [4, 7].iter().all(|&i| b[i] == b'-')
            && b[10] == b'T'
            && [13, 16].iter().all(|&i| b[i] == b':')
            && b[19] == b'Z'
            && written[..4].parse::<u32>().is_ok_and(|y| y >= 2024),
        "{written}"
    );
}

/// Progress on a stderr that is not a terminal (a Slurm log, a pipe): lines with the runs done,
/// the rate and the time left, stamped RFC 3339, and a last line; `bench` says what it is doing.
#[test]
fn progress_goes_to_a_non_terminal_stderr_as_lines() {
    let dir = tmpdir("progress");
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("lines.toml");
    std::fs::write(
        &spec,
        "name = \"lines\"\nruns = 48\nchunk = 16\nbackend = \"cpu\"\n[report]\nhistories = 0\n\
         [dispersions]\nv0_mps = { dist = \"normal\", sigma = 1.0 }\n",
    )
    .unwrap();
    let campaign = |every: &str, out: &str| {
        let o = Command::new(env!("CARGO_BIN_EXE_ascentmc"))
            .args(["campaign", spec.to_str().unwrap(), "--out"])
            .arg(dir.join(out))
            .env("ASCENTMC_PROGRESS_EVERY_S", every)
            .output()
            .expect("run ascentmc");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let err = campaign("0", "every_chunk");
    let lines: Vec<&str> = err.lines().filter(|l| l.contains(" lines: ")).collect();
    assert_eq!(
        lines.len(),
        3,
        "two lines on the way, one at the end: {err}"
    );
    for (l, done) in lines[..2]
        .iter()
        .zip(["16/48 runs (33.3%)", "32/48 runs (66.7%)"])
    {
        let b = l.as_bytes();
        assert!(
            b[4] == b'-' && b[10] == b'T' && b[19] == b'Z',
            "RFC 3339: {l}"
        );
        assert!(l.contains(done) && l.contains(" runs/s, ETA "), "{l}");
    }
    assert!(
        lines[2].contains("lines: 48/48 runs, 48 flown in"),
        "{}",
        lines[2]
    );
    // The default interval (10 s) leaves only the last line on a campaign this short; an
    // unreadable interval is said, and the default used.
    let err = campaign("soon", "default");
    assert!(
        err.contains("ASCENTMC_PROGRESS_EVERY_S=\"soon\" is not a number of seconds"),
        "{err}"
    );
    assert_eq!(
        err.lines().filter(|l| l.contains(" lines: ")).count(),
        1,
        "{err}"
    );
    let (code, out, err) = ascentmc(&["bench", "--runs", "16", "--backend", "cpu", "--json"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.trim_start().starts_with('{'),
        "stdout stays JSON: {out}"
    );
    assert!(
        err.contains("bench: solving the reference and gains of als")
            && err.contains("bench: flying 16 runs on cpu"),
        "{err}"
    );
}

#[test]
fn simulate_is_one_run_of_a_spec() {
    use ascentmc::output::Column;
    // Runs of the winds spec, flown by the scalar path (simulate's), then each flown again by
    // simulate from its row: the row's inputs as flags (the columns' names and units) and the
    // spec's [wind] as the wind flags. --json names every quantity as the columns do.
    let d = tmpdir("one-run");
    let out = d.join("winds");
    let root = env!("CARGO_MANIFEST_DIR");
    let (code, _, err) = ascentmc(&[
        "campaign",
        &format!("{root}/dispersions/winds.toml"),
        "--runs",
        "4",
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu-scalar",
        "--no-report",
    ]);
    assert_eq!(code, 0, "{err}");
    let t = ascentmc::campaign::analysis::report::read_runs(&out).unwrap();
    let wind = [
        "--jet-peak-mps",
        "40",
        "--jet-alt-km",
        "12",
        "--jet-fwhm-km",
        "8",
        "--gust-alt-km",
        "10",
        "--gust-thickness-km",
        "1",
    ];
    for i in 0..4 {
        let mut args: Vec<String> = ["simulate", "--json", "--alpha-constraint"]
            .iter()
            .chain(&wind)
            .map(|s| s.to_string())
            .collect();
        for input in ascentmc::campaign::definition::inputs::INPUTS.iter() {
            let v = t.f64(input.column).unwrap()[i];
            args.push(format!("--{}={v:?}", input.flag()));
        }
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, json, err) = ascentmc(&a);
        let v: serde_json::Value = serde_json::from_str(&json).expect("simulate --json");
        let ok = v["status"] == "ok";
        assert_eq!(code, if ok { 0 } else { 5 }, "run {i}: {err}");
        for (name, c) in &t.columns {
            if ["run_id", "campaign", "sweep_iyy_scale", "adapter"].contains(&name.as_str()) {
                continue;
            }
            let got = &v[name.as_str()];
            assert!(
                !got.is_null() || matches!(c, Column::F64(x) if !x[i].is_finite()),
                "run {i}: simulate --json has no {name}"
            );
            match c {
                Column::F64(x) if x[i].is_finite() => {
                    let g = got.as_f64().unwrap();
                    assert!(
                        (g - x[i]).abs() <= 1e-9 * x[i].abs().max(1.0),
                        "run {i}: {name} {g} flown again, {} in the row",
                        x[i]
                    );
                }
                Column::F64(_) => {}
                Column::I64(x) => assert_eq!(got.as_i64(), Some(x[i]), "run {i}: {name}"),
                Column::Str(x) => assert_eq!(got.as_str(), Some(x[i].as_str()), "run {i}: {name}"),
                Column::Bool(x) => assert_eq!(got.as_bool(), Some(x[i]), "run {i}: {name}"),
            }
        }
    }
    // The same run without the wind flags is another run.
    let (_, json, _) = ascentmc(&[
        "simulate",
        "--json",
        "--alpha-constraint",
        "--jet-peak-mps",
        "40",
    ]);
    let (_, still, _) = ascentmc(&["simulate", "--json", "--alpha-constraint"]);
    let m = |s: &str| serde_json::from_str::<serde_json::Value>(s).unwrap()["m_f_kg"].as_f64();
    assert_ne!(m(&json), m(&still), "the jet is flown");
    // A run that flies but is not "ok" exits 5, its status said.
    let (code, out, _) = ascentmc(&["simulate", "--iyy-scale", "100"]);
    assert_eq!(code, 5, "{out}");
    assert!(out.contains("gimbal_saturated"), "{out}");
    // The physical domain of each input, as a campaign's: the flag and the value named.
    for (flag, value) in [
        ("--h0-m", "-1"),
        ("--v0-mps", "-10"),
        ("--gamma0-deg", "-5"),
        ("--iyy-scale", "0"),
    ] {
        let (code, _, err) = ascentmc(&["simulate", flag, value]);
        assert_eq!(code, 1, "{flag} {value}: {err}");
        assert!(
            err.contains(&format!("{flag} {value}: outside the physical domain")),
            "{flag} {value}: {err}"
        );
    }
    // The wind flags are checked as the spec's [wind] keys.
    let (code, _, err) = ascentmc(&["simulate", "--jet-fwhm-km", "-3"]);
    assert_eq!(code, 1);
    assert!(err.contains("--jet-fwhm-km: -3 is outside"), "{err}");
}

#[test]
fn the_docs_hold_the_input_table_of_the_registry() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/inputs.md"))
        .expect("docs/inputs.md");
    let table = ascentmc::campaign::definition::inputs::markdown_table();
    assert!(
        doc.contains(&table),
        "docs/inputs.md's table differs from the registry's; it should read:\n{table}"
    );
}

#[test]
fn bench_flies_fixed_steps_and_measures_accuracy_against_the_converged_answer() {
    let (code, text, err) = ascentmc(&[
        "bench",
        "--backend",
        "cpu",
        "--runs",
        "8",
        "--fixed-dt",
        "0.05",
        "--accuracy",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&text).expect("bench --accuracy --json");
    assert_eq!(v["flown"], "fixed 0.05 s steps");
    // Fixed 0.05 s steps: 4 per step over ~477 s, and the converged answer took finer ones.
    let rhs = v["rhs_evaluations_per_run"].as_f64().unwrap();
    assert!((35_000.0..45_000.0).contains(&rhs), "{rhs}");
    assert!(v["converged_agreed"].as_bool().unwrap());
    assert!(v["converged_dt_s"].as_f64().unwrap() < 0.05);
    let c = &v["against_converged"];
    assert_eq!(c["runs"], 8);
    assert_eq!(c["status_differs"].as_array().map(|a| a.len()), Some(0));
    let worst = c["worst"].as_array().expect("worst");
    assert_eq!(worst.len(), 9, "every quantity");
    let m_f = worst.iter().find(|w| w["quantity"] == "m_f_kg").unwrap();
    assert!(
        m_f["max_abs_diff"].as_f64().unwrap() > 0.0,
        "0.05 s is not converged"
    );
    let (code, text, err) = ascentmc(&["simulate", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&text).expect("simulate --json");
    let (steps, rejected) = (
        v["steps"].as_i64().unwrap(),
        v["rejected_steps"].as_i64().unwrap(),
    );
    let rhs = v["rhs_evaluations"].as_i64().expect("rhs_evaluations");
    assert!(
        rhs > 4 * (steps + rejected) && rhs < 4 * (steps + rejected) + 200,
        "{rhs}"
    );
}
