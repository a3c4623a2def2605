//! GPU/CPU parity of the closed loop on 1 024 dispersed runs (lavapipe in CI), both shader
//! precisions; and the WGSL twins of the Pod structs. Without an adapter the GPU tests skip,
//! except with ASCENTMC_REQUIRE_GPU=1, where they fail.

mod common;

use ascentmc::gpu::engine::{DispatchGpu, GpuEngine, Precision};
use ascentmc::guidance::{build, GainBuild, ScheduleOptions};
use ascentmc::model::constants::RE;
use ascentmc::ocp::{Problem, Reference, SolveSettings};
use ascentmc::sim::{fly_batch, RunParams, SimSettings};
use std::sync::OnceLock;

fn setup() -> &'static (Reference, GainBuild) {
    static S: OnceLock<(Reference, GainBuild)> = OnceLock::new();
    S.get_or_init(|| {
        let r = Reference::solve(&Problem::default(), &SolveSettings::default()).expect("reference");
        let g = build(&r, &ScheduleOptions::default()).expect("schedule");
        (r, g)
    })
}


/// 1 024 runs dispersed in initial state, Iyy, aerodynamics, thrust and Isp, half with the
/// alpha constraint (a fixed low-discrepancy design, so the test is deterministic).
fn dispersed(n: usize) -> Vec<RunParams> {
    let b = RunParams::default();
    let h0 = b.r0 - RE;
    (0..n)
        .map(|i| {
            let u = |k: usize| ((i as f64 + 0.5) * (2f64.sqrt() * (k + 1) as f64 + 0.1 * k as f64)).fract() * 2.0 - 1.0;
            let mut p = b;
            p.r0 = RE + h0 + 50.0 * u(0);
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

fn parity(precision: Precision) {
    let Some(ctx) = common::gpu_context() else { return };
    let (r, g) = setup();
    let eng = GpuEngine::with_precision(ctx, Some(precision)).expect("engine");
    if precision == Precision::F64 && eng.precision != Precision::F64 {
        println!("SKIPPED f64 parity: adapter has no SHADER_F64");
        return;
    }
    let params = dispersed(1024);
    let s = SimSettings::default();
    let cpu = fly_batch(&g.schedule, &r.problem.vehicle, &params, &s);
    let gpu = eng.run_batch(&g.schedule, &r.problem.vehicle, &params, &s).expect("GPU batch");
    assert_eq!(gpu.len(), cpu.len());
    let mut worst = [0.0f64; 4];
    let mut ok = 0;
    for (i, (a, b)) in cpu.iter().zip(&gpu).enumerate() {
        assert_eq!(a.status, b.status, "run {i}: cpu {:?} gpu {:?} ({:?})", a.status, b.status, params[i]);
        if a.status != ascentmc::sim::Status::Ok {
            continue;
        }
        ok += 1;
        let d = [(a.perigee_alt - b.perigee_alt).abs(), (a.apogee_alt - b.apogee_alt).abs(), (a.m_f - b.m_f).abs(), (a.t_f - b.t_f).abs()];
        for k in 0..4 {
            worst[k] = worst[k].max(d[k]);
        }
        assert!(d[0] <= 20.0 && d[1] <= 20.0 && d[2] <= 1.0 && d[3] <= 5e-3, "run {i}: d perigee {} m, d apogee {} m, d m_f {} kg, d t_f {} s", d[0], d[1], d[2], d[3]);
    }
    println!(
        "{:?} parity over {} runs ({} ok): worst |d perigee| {:.3} m, |d apogee| {:.3} m, |d m_f| {:.4} kg, |d t_f| {:.2e} s; same status for every run",
        eng.precision,
        params.len(),
        ok,
        worst[0],
        worst[1],
        worst[2],
        worst[3]
    );
    assert!(ok > 1000, "most dispersed runs should reach orbit ({ok})");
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
    let find = |m: &naga::Module, name: &str| m.types.iter().find(|(_, t)| t.name.as_deref() == Some(name)).map(|(h, t)| (h, t.clone())).expect(name);
    let (h, t) = find(&module, "Dispatch");
    let naga::TypeInner::Struct { members, span } = t.inner else { panic!("Dispatch is a struct") };
    assert_eq!(span as usize, std::mem::size_of::<DispatchGpu>());
    assert_eq!(layouter[h].size as usize, std::mem::size_of::<DispatchGpu>());
    let rust = [
        ("count", std::mem::offset_of!(DispatchGpu, count)),
        ("steps", std::mem::offset_of!(DispatchGpu, steps)),
        ("first", std::mem::offset_of!(DispatchGpu, first)),
        ("pad", std::mem::offset_of!(DispatchGpu, pad)),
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
    let naga::TypeInner::Struct { members, span } = t.inner else { panic!() };
    assert_eq!(span as usize, std::mem::size_of::<VehicleParamsGpu>());
    let offs = [
        std::mem::offset_of!(VehicleParamsGpu, cl_scale),
        std::mem::offset_of!(VehicleParamsGpu, cd_scale),
        std::mem::offset_of!(VehicleParamsGpu, cm_scale),
        std::mem::offset_of!(VehicleParamsGpu, density_scale),
        std::mem::offset_of!(VehicleParamsGpu, moment_arm),
        std::mem::offset_of!(VehicleParamsGpu, tvac_per_engine),
        std::mem::offset_of!(VehicleParamsGpu, exhaust_velocity),
        std::mem::offset_of!(VehicleParamsGpu, iyy_scale),
    ];
    for (m, off) in members.iter().zip(offs) {
        assert_eq!(m.offset as usize, off, "VehicleParams.{:?}", m.name);
    }
}

#[test]
fn both_shader_precisions_validate() {
    for p in [Precision::F64, Precision::F32Compensated] {
        let src = ascentmc::gpu::engine::shader_source(p);
        let module = naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{p:?}: {}", e.emit_to_string(&src)));
        let caps = if p == Precision::F64 { naga::valid::Capabilities::FLOAT64 } else { naga::valid::Capabilities::empty() };
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), caps).validate(&module).unwrap_or_else(|e| panic!("{p:?}: {e:?}"));
    }
}
