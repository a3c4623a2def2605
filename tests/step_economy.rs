//! Step economy (issue 23, docs/performance.md "Step economy"): the default step control
//! against the step-converged answer (`ascentmc bench --accuracy`: fixed steps from 0.02 s
//! halved until two agree within a tenth of every bound) on a sample of the baseline and the
//! winds specs. Every run keeps its status, and every quantity is within its bound: m_f
//! 0.01 kg, perigee and apogee 1 m, t_f 1 ms, alpha at staging 1e-4 deg, max qbar,
//! max qbar |alpha|, max |alpha| and max |q| 0.05%. The whole 10 000 baseline runs are checked by the command in
//! docs/performance.md.

mod common;

use common::ascentmc;

/// `bench --accuracy --json` of the first `runs` runs of `spec` on the CPU, checked: same
/// statuses, every quantity within its bound; the worst ratios printed.
fn within_bounds(spec: &str, runs: usize) {
    let n = runs.to_string();
    let (code, text, err) = ascentmc(&[
        "bench",
        "--backend",
        "cpu",
        "--spec",
        spec,
        "--runs",
        &n,
        "--accuracy",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&text).expect("bench --accuracy --json");
    assert!(
        v["flown"].as_str().unwrap().starts_with("step control"),
        "the default step control: {}",
        v["flown"]
    );
    assert!(v["converged_agreed"].as_bool().unwrap(), "converged: {v}");
    let c = &v["against_converged"];
    assert_eq!(c["runs"].as_u64(), Some(runs as u64));
    assert_eq!(
        c["status_differs"].as_array().map(|a| a.len()),
        Some(0),
        "{spec}: statuses"
    );
    let worst = c["worst"].as_array().expect("worst");
    assert_eq!(worst.len(), 9, "every quantity");
    println!(
        "{spec}, {runs} runs: {:.0} right-hand sides per run ({:.1} steps, {:.1} rejected)",
        v["rhs_evaluations_per_run"].as_f64().unwrap(),
        v["steps_per_run"].as_f64().unwrap(),
        v["rejected_steps_per_run"].as_f64().unwrap()
    );
    for w in worst {
        let ratio = w["max_ratio"].as_f64().unwrap();
        println!(
            "  {:<24} {ratio:.3} of its bound",
            w["quantity"].as_str().unwrap()
        );
        assert!(
            ratio <= 1.0,
            "{spec}: {} is {ratio} of its bound (run {})",
            w["quantity"],
            w["run"]
        );
    }
    assert_eq!(v["within_bounds"], true);
}

#[test]
fn the_default_steps_meet_the_bounds_on_300_baseline_runs() {
    within_bounds("dispersions/baseline.toml", 300);
}

#[test]
fn the_default_steps_resolve_the_gust_on_200_winds_runs() {
    within_bounds("dispersions/winds.toml", 200);
}
