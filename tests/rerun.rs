//! `ascentmc rerun DIR RUN_ID`: a run of a campaign folder flown again from what the folder
//! records, bit for bit equal to its row (the baseline and the winds spec, the worst runs of the
//! report among them), with a time history of the same columns as `simulate --history`; and
//! its error paths.

mod common;

use std::path::Path;

use common::ascentmc;

fn spec(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("dispersions")
        .join(name)
        .display()
        .to_string()
}

/// 20 runs of a campaign of `runs` runs flown again: the worst runs its report names and
/// others spread over the chunks, each bit for bit.
fn twenty_bit_for_bit(name: &str, runs: usize) {
    let d = common::tmp_dir("rerun", name);
    let out = d.join("out");
    let out_s = out.display().to_string();
    let (code, _, err) = ascentmc(&[
        "campaign",
        &spec(&format!("{name}.toml")),
        "--runs",
        &runs.to_string(),
        "--out",
        &out_s,
        "--backend",
        "cpu",
    ]);
    assert_eq!(code, 0, "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let mut ids: Vec<usize> = [
        "perigee_km",
        "apogee_km",
        "m_f_kg",
        "max_qbar_alpha_pa_deg",
        "alpha_at_staging_deg",
    ]
    .iter()
    .filter_map(|q| summary[format!("{q}.worst_run")].as_u64())
    .map(|x| x as usize)
    .fold(Vec::new(), |mut v, id| {
        if !v.contains(&id) {
            v.push(id);
        }
        v
    });
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains(&format!("`ascentmc rerun {out_s} {} --history", ids[0])),
        "the report gives the rerun command beside the worst run"
    );
    // Each worst run's history was recorded with the report, and it is the history rerun
    // gives: the columns of simulate --history, every value equal.
    let recorded = out.join(format!("histories/run-{}.parquet", ids[0]));
    assert!(
        md.contains(&format!("history in `histories/run-{}.parquet`", ids[0])),
        "the report names the recorded history"
    );
    let rec = ascentmc::output::Table::read_parquet(&recorded).expect("the worst run's history");
    let again = d.join(format!("again-{}.parquet", ids[0]));
    let (code, _, err) = ascentmc(&[
        "rerun",
        &out_s,
        &ids[0].to_string(),
        "--history",
        again.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    common::tables_equal(
        &rec,
        &ascentmc::output::Table::read_parquet(&again).unwrap(),
    );
    let (code, _, err) = ascentmc(&[
        "simulate",
        "--history",
        d.join("sim.parquet").to_str().unwrap(),
    ]);
    assert!(code == 0 || code == 5, "{err}");
    let names = |t: &ascentmc::output::Table| -> Vec<String> {
        t.columns.iter().map(|(n, _)| n.clone()).collect()
    };
    let sim = ascentmc::output::Table::read_parquet(&d.join("sim.parquet")).unwrap();
    assert_eq!(
        names(&rec),
        names(&sim),
        "rerun's and simulate's history columns"
    );
    // The campaign's histories (its first runs, on a 1 s grid): run_id, then the same columns.
    let h = ascentmc::output::Table::read_parquet(&out.join("histories.parquet")).unwrap();
    assert_eq!(names(&h)[0], "run_id");
    assert_eq!(
        names(&h)[1..],
        names(&sim)[..],
        "histories.parquet's columns"
    );
    let mut k = 0;
    while ids.len() < 20 {
        let id = (k * 997 + 13) % runs;
        if !ids.contains(&id) {
            ids.push(id);
        }
        k += 1;
    }
    for id in &ids {
        let (code, json, err) = ascentmc(&["rerun", &out_s, &id.to_string(), "--json"]);
        assert_eq!(code, 0, "run {id}: {err}{json}");
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(v["bit_for_bit"], true, "run {id}: {}", v["differences"]);
        assert_eq!(v["row"]["run_id"], *id as u64);
    }
    println!("{name}: runs {ids:?} flown again, each bit for bit its row");
}

#[test]
fn twenty_baseline_runs_fly_again_bit_for_bit() {
    twenty_bit_for_bit("baseline", 2000);
}

#[test]
fn twenty_wind_runs_fly_again_bit_for_bit() {
    twenty_bit_for_bit("winds", 1000);
}

/// A Latin hypercube and a Sobol design flown with `--runs` other than their file's: a Latin
/// hypercube's run i depends on the design's size (a Sobol point does not, today; it is held
/// too), which the spec text the parts carry does not hold; rerun and the report's worst-run
/// histories take it from the manifest, bit for bit (before, rerun flew other inputs).
#[test]
fn designs_flown_with_another_number_of_runs_fly_again_bit_for_bit() {
    for (sampling, runs) in [("lhs", 24), ("sobol", 16)] {
        let d = common::tmp_dir("rerun", &format!("{sampling}_runs"));
        let out = d.join("out");
        let out_s = out.display().to_string();
        let spec_file = d.join("design.toml");
        std::fs::write(
            &spec_file,
            format!(
                "name = \"design\"\nruns = 64\nseed = 5\nchunk = 8\nbackend = \"cpu\"\n\
                sampling = \"{sampling}\"\n[report]\nhistories = 0\n[dispersions]\n\
                v0_mps = {{ dist = \"normal\", sigma = 1.0 }}\n\
                cd_scale = {{ dist = \"normal\", sigma = 0.05 }}\n"
            ),
        )
        .unwrap();
        let (code, _, err) = ascentmc(&[
            "campaign",
            &spec_file.display().to_string(),
            "--runs",
            &runs.to_string(),
            "--out",
            &out_s,
        ]);
        assert_eq!(code, 0, "{sampling}: {err}");
        for id in [0, 7, runs - 1] {
            let (code, json, err) = ascentmc(&["rerun", &out_s, &id.to_string(), "--json"]);
            assert_eq!(code, 0, "{sampling} run {id}: {err}{json}");
            let v: serde_json::Value = serde_json::from_str(&json).unwrap();
            assert_eq!(
                v["bit_for_bit"], true,
                "{sampling} run {id}: {}",
                v["differences"]
            );
        }
        // The report's history of its worst perigee is the one rerun gives.
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        let worst = summary["perigee_km.worst_run"].as_u64().unwrap();
        let again = d.join("again.parquet");
        let (code, _, err) = ascentmc(&[
            "rerun",
            &out_s,
            &worst.to_string(),
            "--history",
            again.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        let recorded = out.join(format!("histories/run-{worst}.parquet"));
        common::tables_equal(
            &ascentmc::output::Table::read_parquet(&recorded).unwrap(),
            &ascentmc::output::Table::read_parquet(&again).unwrap(),
        );
    }
}

#[test]
fn a_rerun_writes_the_history_simulate_writes_and_refuses_what_it_cannot_fly() {
    let d = common::tmp_dir("rerun", "history");
    let out = d.join("out");
    let out_s = out.display().to_string();
    let spec_file = d.join("small.toml");
    std::fs::write(
        &spec_file,
        "name = \"small\"\nruns = 40\nseed = 3\nchunk = 16\nbackend = \"cpu\"\n\
        [dispersions]\nv0_mps = { dist = \"normal\", sigma = 1.0 }\n",
    )
    .unwrap();
    let (code, _, err) = ascentmc(&[
        "campaign",
        &spec_file.display().to_string(),
        "--out",
        &out_s,
    ]);
    assert_eq!(code, 0, "{err}");
    let h = d.join("run-17.parquet");
    let (code, text, err) =
        ascentmc(&["rerun", &out_s, "17", "--history", &h.display().to_string()]);
    assert_eq!(code, 0, "{err}");
    assert!(text.contains("bit for bit the recorded row"), "{text}");
    let sim = d.join("sim.parquet");
    let (code, _, err) = ascentmc(&["simulate", "--history", &sim.display().to_string()]);
    assert_eq!(code, 0, "{err}");
    let (a, b) = (
        ascentmc::output::Table::read_parquet(&h).unwrap(),
        ascentmc::output::Table::read_parquet(&sim).unwrap(),
    );
    let names = |t: &ascentmc::output::Table| -> Vec<String> {
        t.columns.iter().map(|(n, _)| n.clone()).collect()
    };
    assert_eq!(
        names(&a),
        names(&b),
        "the two history files have the same columns"
    );
    assert!(a.rows() > 100);
    // A run the campaign does not have; a part not there yet; not a campaign folder.
    let (code, _, err) = ascentmc(&["rerun", &out_s, "40"]);
    assert_eq!(code, 1);
    assert!(
        err.contains("run 40:") && err.contains("has runs 0 to 39 (40 runs)"),
        "{err}"
    );
    std::fs::remove_file(out.join("runs").join("part-00001.parquet")).unwrap();
    let (code, _, err) = ascentmc(&["rerun", &out_s, "20"]);
    assert_eq!(code, 1);
    assert!(err.contains("chunk 1") && err.contains("--resume"), "{err}");
    let (code, _, err) = ascentmc(&["rerun", &d.display().to_string(), "1"]);
    assert_eq!(code, 1);
    assert!(err.contains("not a campaign folder"), "{err}");
    // A changed row is found, named, and the exit code says so.
    let part = out.join("runs").join("part-00000.parquet");
    let mut t = ascentmc::output::Table::read_parquet(&part).unwrap();
    if let Some((_, ascentmc::output::Column::F64(v))) =
        t.columns.iter_mut().find(|(n, _)| n == "m_f_kg")
    {
        v[5] += 1e-9;
    }
    t.write_parquet(&d.join("changed.parquet")).unwrap();
    // Written in place of the part, the content hash no longer matches: refused as damaged.
    std::fs::copy(d.join("changed.parquet"), &part).unwrap();
    let (code, _, err) = ascentmc(&["rerun", &out_s, "5"]);
    assert_eq!(code, 1);
    assert!(err.contains("part-00000.parquet"), "{err}");
    // Flown by the scalar path: the recorded engine again is bit for bit; the lane engine is
    // not, and the rerun says where (exit code 4).
    let scalar = d.join("scalar");
    let scalar_s = scalar.display().to_string();
    let spec_s = spec_file.display().to_string();
    let (code, _, err) = ascentmc(&[
        "campaign",
        &spec_s,
        "--out",
        &scalar_s,
        "--backend",
        "cpu-scalar",
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, json, err) = ascentmc(&["rerun", &scalar_s, "3", "--json"]);
    assert_eq!(code, 0, "{err}");
    assert!(json.contains("f64 scalar path"), "{json}");
    let (code, text, _) = ascentmc(&["rerun", &scalar_s, "3", "--backend", "cpu"]);
    assert_eq!(code, 4, "{text}");
    assert!(
        text.contains("differs from the recorded row in") && text.contains("recorded,"),
        "{text}"
    );
}
