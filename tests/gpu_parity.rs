//! GPU/CPU parity of the closed loop (lavapipe in CI), both shader precisions, over every
//! output: 1 024 dispersed runs, 32 runs that fail in different ways, and 256 with the
//! pitch-rate reference; same status everywhere, "no staging" NaN on both; and the WGSL twins
//! of the Pod structs. Without an adapter the GPU tests skip,
//! except with ASCENTMC_REQUIRE_GPU=1, where they fail.

mod common;

use ascentmc::gpu::engine::{DispatchGpu, GpuEngine, Precision};
use ascentmc::sim::separation::{AtSeparation, MAX_SEPARATIONS};
use ascentmc::sim::{fly_batch, RunParams, RunResult, SimSettings, Status};
use common::parity::{kink_tolerance, tolerance, wind_tolerance};

fn setup() -> &'static (ascentmc::ocp::Reference, ascentmc::guidance::GainBuild) {
    common::nominal()
}

/// 1 024 runs dispersed in initial state, Iyy, aerodynamics, thrust and Isp, half with the
/// alpha constraint (a fixed low-discrepancy design, so the test is deterministic).
fn dispersed(n: usize) -> Vec<RunParams> {
    dispersed_of(ascentmc::model::VehicleDef::als(), n)
}

/// `dispersed` about the nominal run of the vehicle `def`.
fn dispersed_of(def: &ascentmc::model::VehicleDef, n: usize) -> Vec<RunParams> {
    let b = RunParams::nominal(def);
    let re = def.planet.radius;
    let h0 = b.r0 - re;
    (0..n)
        .map(|i| {
            let u = |k: usize| {
                ((i as f64 + 0.5) * (2f64.sqrt() * (k + 1) as f64 + 0.1 * k as f64)).fract() * 2.0
                    - 1.0
            };
            let mut p = b;
            p.r0 = re + h0 + 50.0 * u(0);
            p.v0 *= 1.0 + 0.03 * u(1);
            p.gamma0 *= 1.0 + 0.02 * u(2);
            p.theta0 = p.gamma0 + 1f64.to_radians() * u(3);
            p.q0 = -p.v0 * p.gamma0.cos() / p.r0 + 0.1f64.to_radians() * u(4);
            p.m0 *= 1.0 + 0.005 * u(5);
            p.iyy_scale = 1.0 + 0.2 * u(6);
            p.cl_scale = 1.0 + 0.1 * u(7);
            p.cd_scale = 1.0 + 0.1 * u(8);
            p.cm_scale = 1.0 + 0.1 * u(9);
            p.thrust_scale = 1.0 + 0.02 * u(10);
            p.exhaust_velocity_scale = 1.0 + 0.01 * u(11);
            p.alpha_constraint = i % 2 == 1;
            p
        })
        .collect()
}

/// Runs that fail, each for its own reason, and runs that end before staging: the parity set
/// must hold statuses and the NaN of "no staging" too.
fn failing() -> Vec<RunParams> {
    let b = RunParams::default();
    let mut v = Vec::new();
    for k in 0..8 {
        let f = k as f64 / 8.0;
        v.push(RunParams {
            thrust_scale: 0.45 + 0.1 * f,
            ..b
        }); // falls back before staging
        v.push(RunParams {
            cm_scale: 6.0 + 4.0 * f,
            ..b
        }); // gimbal saturated
        v.push(RunParams {
            iyy_scale: 80.0 + 40.0 * f,
            alpha_constraint: true,
            ..b
        }); // tumbles: step_unresolved
        v.push(RunParams {
            exhaust_velocity_scale: 0.75 + 0.05 * f,
            ..b
        }); // out of orbit energy: time limit / crash
    }
    v
}

/// The wind profile of the parity set: a table, a jet and a gust together (model::wind).
fn windy_settings() -> SimSettings {
    let mut w = ascentmc::model::wind::WindProfile {
        table_len: 4,
        jet_peak_mps: 35.0,
        jet_alt_km: 11.0,
        jet_fwhm_km: 7.0,
        gust_amplitude_mps: 8.0,
        gust_alt_km: 9.0,
        gust_thickness_km: 1.5,
        ..Default::default()
    };
    w.table_alt_km[..4].copy_from_slice(&[0.0, 5.0, 15.0, 40.0]);
    w.table_mps[..4].copy_from_slice(&[2.0, 10.0, -6.0, 0.0]);
    SimSettings {
        wind: w,
        ..SimSettings::default()
    }
}

/// Runs of `base` with their wind dispersed: factor -1.5..1.5 (head and tail), jet and gust
/// altitude shifts of +-3 km, gust amplitude shifts of +-6 m/s.
fn with_wind(base: &[RunParams]) -> Vec<RunParams> {
    base.iter()
        .enumerate()
        .map(|(i, p)| {
            let u =
                |k: usize| ((i as f64 + 0.5) * (3f64.sqrt() + 0.37 * k as f64)).fract() * 2.0 - 1.0;
            let mut q = *p;
            q.wind = ascentmc::model::wind::WindRun {
                scale: 1.5 * u(0),
                jet_alt_shift_km: 3.0 * u(1),
                gust_amplitude_shift_mps: 6.0 * u(2),
                gust_alt_shift_km: 3.0 * u(3),
            };
            q
        })
        .collect()
}

/// The parity name of separation `k`'s (from 0) output `field`: `sep<k+1>.<field>`.
fn separation_names() -> &'static [Vec<&'static str>] {
    static NAMES: std::sync::OnceLock<Vec<Vec<&'static str>>> = std::sync::OnceLock::new();
    NAMES.get_or_init(|| {
        (0..MAX_SEPARATIONS)
            .map(|k| {
                AtSeparation::NONE
                    .named()
                    .iter()
                    .map(|(f, _)| &*Box::leak(format!("sep{}.{f}", k + 1).into_boxed_str()))
                    .collect()
            })
            .collect()
    })
}

/// Every separation's outputs of a run (SI), by parity name, the first first.
fn separation_outputs(r: &RunResult) -> Vec<(&'static str, f64)> {
    r.separations
        .iter()
        .zip(separation_names())
        .flat_map(|(at, names)| names.iter().zip(at.named()).map(|(n, (_, v))| (*n, v)))
        .collect()
}

/// The tolerance's name of a parity name: every separation's `sep<k>.<field>` is `sep.<field>`.
fn generic(name: &str) -> String {
    match name.strip_prefix("sep") {
        Some(rest) if rest.starts_with(|c: char| c.is_ascii_digit()) => {
            format!(
                "sep{}",
                rest.trim_start_matches(|c: char| c.is_ascii_digit())
            )
        }
        _ => name.to_string(),
    }
}

/// Every output of a run, by name, for the parity comparison.
fn outputs(r: &RunResult) -> Vec<(&'static str, f64)> {
    // The maxima by their registry's names (sim::peaks), the separations' by theirs
    // (sim::separation), then the rest.
    let mut out = r.peaks.named();
    out.extend(separation_outputs(r));
    out.extend([
        ("perigee_m", r.perigee_alt),
        ("apogee_m", r.apogee_alt),
        ("m_f_kg", r.m_f),
        ("t_f_s", r.t_f),
        ("a_m", r.a),
        ("e", r.e),
        ("r_f_m", r.x_f[0]),
        ("phi_f_rad", r.x_f[1]),
        ("v_f_mps", r.x_f[2]),
        ("gamma_f_rad", r.x_f[3]),
        ("theta_f_rad", r.x_f[5]),
        ("q_f_radps", r.x_f[6]),
        ("t_stage_s", r.t_stage),
        ("saturated_s", r.saturated_time),
        ("steps", r.steps as f64),
        ("rejected_steps", r.rejected_steps as f64),
        ("rhs_evaluations", r.rhs_evaluations as f64),
    ]);
    out
}

/// The worst deviation of each output over a set of runs.
type Worst<'a> = std::collections::BTreeMap<&'a str, f64>;
/// An output's parity tolerance, (f64 state, f32 deviation form).
type Tolerance = fn(&str) -> (f64, f64);

/// Both sides reached the same separations: each separation output NaN on both or on neither.
fn same_separations_reached(a: &RunResult, b: &RunResult, what: &str) {
    for ((name, x), (_, y)) in separation_outputs(a).into_iter().zip(separation_outputs(b)) {
        assert_eq!(
            x.is_nan(),
            y.is_nan(),
            "{what}: {name} {x} vs {y} ({:?})",
            a.status
        );
    }
}

fn parity(precision: Precision) {
    let Some(ctx) = common::gpu_context() else {
        return;
    };
    let (r, g) = setup();
    let eng = GpuEngine::with_precision(ctx, Some(precision)).expect("engine");
    if precision == Precision::F64 && eng.precision != Precision::F64 {
        // A GPU without 64-bit floats cannot hold the f64 parity; where CI demands a GPU,
        // that is a failure naming the missing feature, never a silent pass.
        assert!(
            !common::gpu_required(),
            "ASCENTMC_REQUIRE_GPU=1 and the adapter lacks wgpu::Features::SHADER_F64: the f64 \
             parity cannot run"
        );
        println!("SKIPPED f64 parity: the adapter lacks wgpu::Features::SHADER_F64");
        return;
    }
    let mut params = dispersed(1024);
    params.extend(failing());
    let s = SimSettings::default();
    let mut sq = s;
    sq.law.pitch_rate_reference = true;
    let sw = windy_settings();
    let windy = with_wind(&params[..256]);
    // The step control before the default changed: steps <= 0.2 s, no kink events, peaks at
    // step ends (`tolerance`).
    let mut sk = s;
    sk.dt = 0.2;
    sk.step.gimbal_kinks = false;
    sk.step.land_on_nodes = false;
    sk.step.dense_peaks = false;
    let mut worst: std::collections::BTreeMap<&str, f64> = Default::default();
    let mut worst_wind: std::collections::BTreeMap<&str, f64> = Default::default();
    let mut worst_kink: std::collections::BTreeMap<&str, f64> = Default::default();
    let mut statuses: std::collections::BTreeMap<&str, usize> = Default::default();
    // Which run of each set holds each worst deviation (printed with it).
    let mut at: std::collections::BTreeMap<(usize, &str), f64> = Default::default();
    let mut run_at: std::collections::BTreeMap<(usize, &str), usize> = Default::default();
    for (k, (settings, set)) in [
        (&s, &params[..]),
        (&sq, &params[..256]),
        (&sw, &windy[..]),
        (&sk, &params[256..512]),
    ]
    .into_iter()
    .enumerate()
    {
        let cpu = fly_batch(&g.schedule, &r.problem.vehicle, set, settings);
        let gpu = eng
            .run_batch(&g.schedule, &r.problem.vehicle, set, settings)
            .expect("GPU batch");
        assert_eq!(gpu.len(), cpu.len());
        for (i, (a, b)) in cpu.iter().zip(&gpu).enumerate() {
            assert_eq!(
                a.status, b.status,
                "run {i}: cpu {:?} gpu {:?} ({:?})",
                a.status, b.status, set[i]
            );
            *statuses.entry(a.status.name()).or_default() += 1;
            // "No staging" is NaN on both; except, in the f32 form, for a run that fails (a
            // vehicle tumbling at its gimbal limit, falling back): whether it reaches staging
            // before it ends is then decided by round-off in a flight out of control (one
            // such run of the 32 measured, cm x 8: -194 deg at staging on the CPU). In the f64
            // form too for a run that tumbles (|alpha| past 90 deg): the slow loop's rule lands
            // its steps on the schedule's nodes while sigma < step::NODE_DAMPING, and a sigma
            // swinging through that line in a flight out of control flips with round-off (Iyy
            // x 100 with the nominal's gains: -194 deg at staging on the CPU, no staging on
            // the GPU, step_unresolved on both).
            let tumbling = a.peaks.max_abs_alpha > std::f64::consts::FRAC_PI_2;
            let chaotic = a.status != Status::Ok && (eng.precision != Precision::F64 || tumbling);
            if !chaotic {
                same_separations_reached(a, b, &format!("run {i}"));
            }
            if a.status != Status::Ok {
                continue;
            }
            for ((name, x), (_, y)) in outputs(a).into_iter().zip(outputs(b)) {
                let d = (x - y).abs();
                if d > *at.entry((k, name)).or_default() {
                    at.insert((k, name), d);
                    run_at.insert((k, name), i);
                }
                let w = match k {
                    2 => &mut worst_wind,
                    3 => &mut worst_kink,
                    _ => &mut worst,
                }
                .entry(name)
                .or_default();
                *w = w.max(d);
            }
        }
    }
    println!(
        "{:?} parity over {} + 256 (pitch-rate reference) + 256 (in wind) + 256 (steps <= 0.2 s, no kink events, peaks at step ends) runs, same status for every run: {:?}",
        eng.precision,
        params.len(),
        statuses
    );
    for (k, what, worst) in [
        (0, "", &worst),
        (2, "in wind: ", &worst_wind),
        (3, "steps <= 0.2 s: ", &worst_kink),
    ] {
        for (name, w) in worst {
            let run = run_at.get(&(k, *name)).map_or(-1, |&i| i as i64);
            println!("  {what}worst |d {name}| = {w:.3e} (run {run})");
        }
    }
    assert!(
        statuses.len() >= 4,
        "the parity set must include failing runs of several kinds: {statuses:?}"
    );
    // Each set against its own tolerances (f64 state or f32 deviation form).
    let sets: [(&Worst, Tolerance, &str); 3] = [
        (&worst, kink_tolerance, ""),
        (&worst_wind, wind_tolerance, "in wind, "),
        (&worst_kink, tolerance, "steps <= 0.2 s, "),
    ];
    let mut beyond = Vec::new();
    for (worst, tolerance_of, what) in sets {
        for (name, w) in worst {
            let (t64, t32) = tolerance_of(&generic(name));
            let tol = if eng.precision == Precision::F64 {
                t64
            } else {
                t32
            };
            if *w > tol {
                beyond.push(format!("{what}{name}: worst {w} > {tol}"));
            }
        }
    }
    assert!(
        beyond.is_empty(),
        "beyond tolerance:\n{}",
        beyond.join("\n")
    );
}

#[test]
fn gpu_matches_cpu_f64_state() {
    parity(Precision::F64);
}

#[test]
fn gpu_matches_cpu_f32_deviation_form() {
    parity(Precision::F32Compensated);
}

#[test]
fn pod_structs_match_their_wgsl_twins() {
    let src = ascentmc::gpu::engine::shader_source(Precision::F64);
    let module = naga::front::wgsl::parse_str(&src).expect("closed_loop.wgsl parses");
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).expect("layout");
    let find = |m: &naga::Module, name: &str| {
        m.types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .map(|(h, t)| (h, t.clone()))
            .expect(name)
    };
    let (h, t) = find(&module, "Dispatch");
    let naga::TypeInner::Struct { members, span } = t.inner else {
        panic!("Dispatch is a struct")
    };
    assert_eq!(span as usize, std::mem::size_of::<DispatchGpu>());
    assert_eq!(
        layouter[h].size as usize,
        std::mem::size_of::<DispatchGpu>()
    );
    let rust = [
        ("count", std::mem::offset_of!(DispatchGpu, count)),
        ("steps", std::mem::offset_of!(DispatchGpu, steps)),
        ("first", std::mem::offset_of!(DispatchGpu, first)),
        ("total", std::mem::offset_of!(DispatchGpu, total)),
    ];
    assert_eq!(members.len(), rust.len());
    for (m, (name, off)) in members.iter().zip(rust) {
        assert_eq!(m.name.as_deref(), Some(name));
        assert_eq!(m.offset as usize, off, "Dispatch.{name}");
    }
    // The smoke kernel's VehicleParams.
    use ascentmc::gpu::model_points::VehicleParamsGpu;
    let src = ascentmc::gpu::prelude::with_model(include_str!("../shaders/model_points.wgsl"));
    let module = naga::front::wgsl::parse_str(&src).expect("model_points.wgsl parses");
    let (_, t) = find(&module, "VehicleParams");
    let naga::TypeInner::Struct { members, span } = t.inner else {
        panic!()
    };
    assert_eq!(span as usize, std::mem::size_of::<VehicleParamsGpu>());
    let offs = [
        std::mem::offset_of!(VehicleParamsGpu, cl_scale),
        std::mem::offset_of!(VehicleParamsGpu, cd_scale),
        std::mem::offset_of!(VehicleParamsGpu, cm_scale),
        std::mem::offset_of!(VehicleParamsGpu, density_scale),
        std::mem::offset_of!(VehicleParamsGpu, moment_arm),
        std::mem::offset_of!(VehicleParamsGpu, thrust_scale),
        std::mem::offset_of!(VehicleParamsGpu, exhaust_velocity_scale),
        std::mem::offset_of!(VehicleParamsGpu, iyy_scale),
        std::mem::offset_of!(VehicleParamsGpu, sd),
    ];
    assert_eq!(members.len(), offs.len());
    for (m, off) in members.iter().zip(offs) {
        assert_eq!(m.offset as usize, off, "VehicleParams.{:?}", m.name);
    }
}

#[test]
fn both_shader_precisions_validate() {
    for p in [Precision::F64, Precision::F32Compensated] {
        let src = ascentmc::gpu::engine::shader_source(p);
        let module = naga::front::wgsl::parse_str(&src)
            .unwrap_or_else(|e| panic!("{p:?}: {}", e.emit_to_string(&src)));
        let caps = if p == Precision::F64 {
            naga::valid::Capabilities::FLOAT64
        } else {
            naga::valid::Capabilities::empty()
        };
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), caps)
            .validate(&module)
            .unwrap_or_else(|e| panic!("{p:?}: {e:?}"));
    }
}

#[test]
fn a_shader_the_device_refuses_is_an_error_not_a_panic() {
    let Some(ctx) = common::gpu_context() else {
        return;
    };
    let e = ctx
        .compute_pipeline(
            "broken",
            "@compute @workgroup_size(1) fn main() { let x: f32 = undefined_thing; }",
            "main",
        )
        .expect_err("refused");
    let msg = e.to_string();
    assert!(msg.contains("broken") && msg.contains("refused"), "{msg}");
}

/// The closed loop takes its staging from the schedule (one source, the problem it was built
/// for), on both backends: a schedule that stages 10 t earlier and drops a mass that is not a
/// whole f32 quantum stages there, on the CPU and the GPU alike.
#[test]
fn staging_comes_from_the_schedule_on_both_backends() {
    let (r, g) = setup();
    let mut sched = g.schedule.clone();
    sched.separations[0][0] += 10_000.0;
    sched.separations[0][1] += 0.3;
    let p = vec![RunParams::default()];
    let s = SimSettings::default();
    let cpu = fly_batch(&sched, &r.problem.vehicle, &p, &s);
    let mdot = r.problem.vehicle.mass_flow(ascentmc::model::Stage::FIRST);
    let want = (p[0].m0 - sched.separations[0][0]) / mdot;
    assert!(
        (cpu[0].t_stage - want).abs() < 1e-9,
        "{} vs {want}",
        cpu[0].t_stage
    );
    assert!((cpu[0].t_stage - (p[0].m0 - g.schedule.separations[0][0]) / mdot).abs() > 1.0);
    for precision in [Precision::F64, Precision::F32Compensated] {
        let Some(ctx) = common::gpu_context() else {
            return;
        };
        let eng = GpuEngine::with_precision(ctx, Some(precision)).expect("engine");
        let gpu = eng
            .run_batch(&sched, &r.problem.vehicle, &p, &s)
            .expect("GPU batch");
        let (t1, t2) = if eng.precision == Precision::F64 {
            (0.01, 1e-5)
        } else {
            (1.2, 1e-3)
        };
        assert_eq!(gpu[0].status, cpu[0].status);
        assert!(
            (gpu[0].m_f - cpu[0].m_f).abs() < t1 && (gpu[0].t_stage - cpu[0].t_stage).abs() < t2,
            "{:?}: m_f {} vs {}",
            eng.precision,
            gpu[0].m_f,
            cpu[0].m_f
        );
    }
}

#[test]
fn the_workgroup_size_changes_no_result() {
    let Some(ctx) = common::gpu_context() else {
        return;
    };
    let (r, g) = setup();
    let params = dispersed(300);
    let s = SimSettings::default();
    let run = |wg: u32| {
        let ctx = ascentmc::gpu::GpuContext::new().expect("adapter");
        let eng = GpuEngine::with_options(ctx, None, wg).expect("engine");
        assert_eq!(eng.workgroup, wg);
        eng.run_batch(&g.schedule, &r.problem.vehicle, &params, &s)
            .expect("GPU batch")
    };
    let a = run(64);
    for wg in [128, 256] {
        let b = run(wg);
        assert_eq!(format!("{a:?}"), format!("{b:?}"), "workgroup {wg}");
    }
    // A size that is not a power of two, or beyond the range, is an error, not a panic.
    for bad in [100, 16, 2048] {
        assert!(GpuEngine::with_options(
            ascentmc::gpu::GpuContext::new().expect("adapter"),
            None,
            bad
        )
        .is_err());
    }
    drop(ctx);
    println!("300 runs: identical results at workgroups 64, 128 and 256");
}

/// Every shipped vehicle (and one whose stages differ in every number the buffers carry) flies
/// the same on the GPU as on the CPU, within the paper's vehicle's tolerances: the vehicle
/// reaches the kernel through its buffers, never through constants.
#[test]
fn every_shipped_vehicle_flies_the_same_on_gpu_and_cpu() {
    let Some(ctx) = common::gpu_context() else {
        return;
    };
    let eng = GpuEngine::with_precision(ctx, None).expect("engine");
    // The paper's vehicle with its atmosphere as a table sampled from the paper's fit every
    // 2 km: the shader's table path (C1 Hermite from the globals) under the paper's vehicle's
    // own sensitivity, so under its tolerances.
    let fit = ascentmc::model::definition::AtmosphereModel::Paper;
    let tab = common::atmosphere_table_toml(&|z| {
        let a = fit.at(z);
        (a.density, a.sound_speed)
    });
    let text = ascentmc::model::definition::ALS_TOML
        .replacen("model = \"paper\"", &tab, 1)
        .replacen("name = \"als\"", "name = \"als_atmosphere_table\"", 1);
    let tabulated = ascentmc::model::VehicleDef::intern(
        ascentmc::model::VehicleDef::parse(&text, "als_atmosphere_table.toml").expect("valid"),
    );
    // The paper's vehicle with a pitch inertia that bulges up to 30% mid-burn, as tables over
    // mass: the shader's Iyy table path (C1 Hermite from the globals).
    let inertia = ascentmc::model::VehicleDef::intern(
        ascentmc::model::VehicleDef::parse(
            &common::als_with_iyy_table("als_iyy_table", &common::curved_iyy),
            "als_iyy_table.toml",
        )
        .expect("valid"),
    );
    let mut defs = vec![common::other_vehicle(), tabulated, inertia];
    let mut beyond = Vec::new();
    for f in common::shipped_vehicles() {
        defs.push(ascentmc::model::VehicleDef::load(&f).expect("shipped vehicle"));
    }
    for def in defs {
        let r = ascentmc::ocp::Reference::solve(
            &ascentmc::ocp::Problem::of(def),
            &ascentmc::ocp::SolveSettings::default(),
        )
        .expect("reference");
        let g = ascentmc::guidance::build(&r, &ascentmc::guidance::ScheduleOptions::default())
            .expect("gains");
        // Under the step control before issue 23 (steps <= 0.2 s, no kink events, peaks at
        // step ends), whose parity is tightest: a vehicle number that missed its buffer shows
        // at once, not behind the step choices that round-off can part under the default.
        let mut s = SimSettings {
            gimbal_limit: def.gimbal_limit_deg.to_radians(),
            dt: 0.2,
            ..SimSettings::default()
        };
        s.step.gimbal_kinks = false;
        s.step.land_on_nodes = false;
        s.step.dense_peaks = false;
        let set = dispersed_of(def, 96);
        let cpu = fly_batch(&g.schedule, &r.problem.vehicle, &set, &s);
        let gpu = eng
            .run_batch(&g.schedule, &r.problem.vehicle, &set, &s)
            .expect("GPU batch");
        let mut worst: std::collections::BTreeMap<&str, f64> = Default::default();
        let mut ok = 0;
        for (i, (a, b)) in cpu.iter().zip(&gpu).enumerate() {
            assert_eq!(a.status, b.status, "{}: run {i}", def.name);
            if a.status != Status::Ok {
                continue;
            }
            same_separations_reached(a, b, &format!("{}: run {i}", def.name));
            ok += 1;
            for ((name, x), (_, y)) in outputs(a).into_iter().zip(outputs(b)) {
                let w = worst.entry(name).or_default();
                *w = w.max((x - y).abs());
            }
        }
        println!(
            "{} on {:?}: {ok} of {} runs reach orbit",
            def.name,
            eng.precision,
            set.len()
        );
        assert!(ok * 2 > set.len(), "{}: most runs reach orbit", def.name);
        let names = [
            "perigee_m",
            "apogee_m",
            "m_f_kg",
            "t_f_s",
            "t_stage_s",
            "max_abs_beta",
        ];
        for name in names
            .into_iter()
            .chain(separation_names().iter().flatten().copied())
        {
            let (t64, t32) = tolerance(&generic(name));
            let tol = if eng.precision == Precision::F64 {
                t64
            } else {
                t32
            };
            // The orbit of the other vehicles at 0.2 s steps: 9.3e-3 m (medium_two_stage);
            // their pitch rate at separation 1.7e-8 rad/s (small_two_stage).
            let tol = match generic(name).as_str() {
                "perigee_m" | "apogee_m" => tol.max(0.03),
                "sep.q" => tol.max(5e-8),
                _ => tol,
            };
            let w = worst[name];
            println!("  worst |d {name}| = {w:.3e} (tolerance {tol:.1e})");
            if w > tol {
                beyond.push(format!("{}: {name}: worst {w} > {tol}", def.name));
            }
        }
    }
    assert!(
        beyond.is_empty(),
        "beyond tolerance:\n{}",
        beyond.join("\n")
    );
}
