//! The fuzz harness (src/fuzz, `ascentmc fuzz`) on CI's budget: 3 000 seeded mutants of the
//! shipped vehicle files, specs and a wind table, each answered within 10 s, with no panic and
//! no accepted input whose change was ignored; and the regression files of tests/data/fuzz,
//! each refused where it is read. (The long mode's 100 000 inputs: docs/reliability.md.)

mod common;

#[test]
fn three_thousand_mutants_are_answered_without_a_panic_a_hang_or_an_ignored_change() {
    let out = common::tmp_dir("fuzz", "ci");
    let out_s = out.display().to_string();
    let (code, stdout, stderr) =
        common::ascentmc(&["fuzz", "--inputs", "3000", "--json", "--out", &out_s]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    let r: serde_json::Value = serde_json::from_str(&stdout).expect("JSON");
    assert_eq!(r["inputs"], 3000);
    for k in ["panics", "hangs", "ignored"] {
        assert_eq!(r[k], 0, "{k}: {}", r["findings"]);
    }
    // The mutants reach both sides of every reader and the chain behind it: the test fails if
    // the mutator stops making inputs that are read, or inputs that are refused.
    for kind in ["vehicle", "spec", "wind"] {
        let c = &r[kind];
        for field in ["refused", "accepted", "flown"] {
            assert!(c[field].as_u64().unwrap() > 0, "{kind}: {c}");
        }
    }
    println!(
        "{} inputs in {:.0} s, slowest answer {:.2} s (input {}): vehicle {}, spec {}, wind {}",
        r["inputs"],
        r["seconds"].as_f64().unwrap(),
        r["slowest_s"].as_f64().unwrap(),
        r["slowest_input"],
        r["vehicle"],
        r["spec"],
        r["wind"]
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn every_regression_file_is_refused_where_it_is_read() {
    let out = common::tmp_dir("fuzz", "replay");
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz");
    let (code, stdout, stderr) = common::ascentmc(&[
        "fuzz",
        "--replay",
        &data.display().to_string(),
        "--json",
        "--out",
        &out.display().to_string(),
    ]);
    assert_eq!(code, 0, "{stdout}{stderr}");
    let rows: Vec<serde_json::Value> = serde_json::from_str(&stdout).expect("JSON");
    assert!(rows.len() >= 16, "{} files", rows.len());
    for r in &rows {
        assert_eq!(r["verdict"], "refused", "{r}");
        assert!(!r["message"].as_str().unwrap().is_empty(), "{r}");
        println!("{}: {}", r["file"], r["message"]);
    }
    let _ = std::fs::remove_dir_all(&out);
}
