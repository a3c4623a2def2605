//! The lane engine (sim::lanes, the default CPU backend) against the scalar reference path
//! (sim::fly): every run of dispersed campaigns (the baseline, winds, stiff vehicles under step
//! control, runs that fail) within 1 mm in perigee and apogee and 1 g in m_f with the same
//! status; and its results independent of lane width, thread count and batching, bit for bit.

mod common;

use ascentmc::campaign::definition::{sampling, spec::Spec};
use ascentmc::sim::lanes::{fly_batch_lanes, LaneWidth};
use ascentmc::sim::{fly_batch, RunParams, RunResult, SimSettings, Status};
use std::path::Path;

/// The first `n` runs of a spec in the repository, and its settings.
fn spec_runs(name: &str, n: usize) -> (Vec<RunParams>, SimSettings) {
    let sp = Spec::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join(name)).expect("spec");
    let runs = (0..n).map(|i| sampling::run(&sp, i).1).collect();
    (runs, sp.sim_settings())
}

/// Runs that fail in different ways and stiff runs whose pitch-mode bound shortens the step
/// (Iyy x 0.1, x 0.05), mixed among nominal ones, so lanes in one register take different
/// steps, stage at different times and end at different steps.
fn mixed() -> Vec<RunParams> {
    let b = RunParams::default();
    let mut v = Vec::new();
    for k in 0..6 {
        let f = k as f64 / 6.0;
        v.push(b);
        v.push(RunParams {
            iyy_scale: 0.05 + 0.05 * f,
            ..b
        });
        v.push(RunParams {
            thrust_scale: 0.45 + 0.1 * f,
            ..b
        });
        v.push(RunParams {
            cm_scale: 6.0 + 4.0 * f,
            ..b
        });
        v.push(RunParams {
            iyy_scale: 80.0 + 40.0 * f,
            alpha_constraint: true,
            ..b
        });
        v.push(RunParams {
            exhaust_velocity_scale: 0.75 + 0.05 * f,
            alpha_constraint: k % 2 == 0,
            ..b
        });
    }
    v
}

/// Every field of a result as bits (NaN-exact equality).
fn bits(r: &RunResult) -> String {
    serde_json::to_value(r)
        .expect("json")
        .to_string()
        .replace("null", "NaN")
        + &format!(
            "{:?}",
            [
                r.t_f,
                r.m_f,
                r.perigee_alt,
                r.apogee_alt,
                r.peaks.max_qbar,
                r.max_error_norm
            ]
            .map(f64::to_bits)
        )
}

/// Worst |lane - scalar| in perigee, apogee [m] and m_f [kg] over runs that reached orbit;
/// statuses must match everywhere.
fn compare(what: &str, lanes: &[RunResult], scalar: &[RunResult]) -> (f64, f64, usize) {
    assert_eq!(lanes.len(), scalar.len());
    let (mut dp, mut dm, mut ok) = (0.0f64, 0.0f64, 0);
    for (i, (a, b)) in lanes.iter().zip(scalar).enumerate() {
        assert_eq!(a.status, b.status, "{what} run {i}: status");
        if a.status == Status::Ok {
            ok += 1;
            dp = dp
                .max((a.perigee_alt - b.perigee_alt).abs())
                .max((a.apogee_alt - b.apogee_alt).abs());
            dm = dm.max((a.m_f - b.m_f).abs());
        }
    }
    println!(
        "{what}: {} runs, {ok} reached orbit; lane vs scalar worst perigee/apogee {:.3e} m, \
         m_f {:.3e} kg",
        lanes.len(),
        dp,
        dm
    );
    (dp, dm, ok)
}

#[test]
fn the_lane_engine_agrees_with_the_scalar_path_run_by_run() {
    let (r, g) = common::nominal();
    let nominal = r.problem.vehicle;
    let w = LaneWidth::detect();
    let (base, s_base) = spec_runs("dispersions/baseline.toml", 1500);
    let (wind, s_wind) = spec_runs("dispersions/winds.toml", 500);
    let mut stiff_settings = SimSettings::default();
    stiff_settings.step.max_steps = 60_000;
    for (what, runs, s) in [
        ("baseline", &base, &s_base),
        ("winds", &wind, &s_wind),
        ("mixed (stiff, failing)", &mixed(), &stiff_settings),
    ] {
        let lanes = fly_batch_lanes(&g.schedule, &nominal, runs, s, w);
        let scalar = fly_batch(&g.schedule, &nominal, runs, s);
        let (dp, dm, ok) = compare(what, &lanes, &scalar);
        assert!(ok > 0, "{what}: no run reached orbit");
        // The lane kernels' polynomial exp/sin/cos/atan against libm. Measured (AVX-512, 8
        // lanes) 4.1e-8 m and 6.4e-10 kg with steps landed on the schedule's nodes; with the
        // nodes crossed (issue 23's second part: more steps retried where the estimate sits
        // near 1, each amplifying the last bits) 3.0e-7 m (baseline) and 2.3e-8 kg (the
        // mixed set), AVX2, 4 lanes; held at about 3x that.
        assert!(dp <= 1e-6, "{what}: perigee/apogee differ by {dp} m");
        assert!(dm <= 6e-8, "{what}: m_f differs by {dm} kg");
    }
}

#[test]
fn lane_results_do_not_depend_on_width_threads_or_batching() {
    let (r, g) = common::nominal();
    let nominal = r.problem.vehicle;
    let (mut runs, s) = spec_runs("dispersions/baseline.toml", 200);
    runs.extend(mixed());
    let best = LaneWidth::detect();
    let reference: Vec<String> = fly_batch_lanes(&g.schedule, &nominal, &runs, &s, best)
        .iter()
        .map(bits)
        .collect();
    let mut widths = vec![LaneWidth::X2];
    if best.lanes() >= 4 {
        widths.push(LaneWidth::X4);
    }
    for w in widths {
        let got: Vec<String> = fly_batch_lanes(&g.schedule, &nominal, &runs, &s, w)
            .iter()
            .map(bits)
            .collect();
        assert!(
            got == reference,
            "{} lanes differ from {}",
            w.lanes(),
            best.lanes()
        );
    }
    // One thread, and the runs in reverse order in batches of 7 (other lanes, neighbours and
    // tasks for every run).
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut reversed = runs.clone();
    reversed.reverse();
    let got: Vec<String> = one.install(|| {
        reversed
            .chunks(7)
            .flat_map(|c| fly_batch_lanes(&g.schedule, &nominal, c, &s, best))
            .map(|r| bits(&r))
            .collect()
    });
    let mut want = reference.clone();
    want.reverse();
    assert!(got == want, "results depend on thread count or batching");
    println!(
        "{} runs: identical at {} lanes, every narrower width, one thread, reversed batches of 7",
        runs.len(),
        best.lanes()
    );
}
