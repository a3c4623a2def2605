//! Vehicle files (docs/vehicle.md): the paper's file holds the paper's numbers bit for bit; a
//! bad file is refused with file:line:column and the key; the file's numbers reach the
//! reduced problem, the closed loop on both CPU engines and the campaign's spec.

mod common;

use ascentmc::guidance::{build, ScheduleOptions};
use ascentmc::model::definition::{PitchInertia, ALS_TOML};
use ascentmc::model::{Stage, Vehicle, VehicleDef};
use ascentmc::ocp::{Problem, Reference, SolveSettings};
use ascentmc::sim::{fly, RunParams, SimSettings};
use common::paper::*;

#[test]
fn the_paper_vehicle_file_holds_the_papers_numbers_bit_for_bit() {
    let v = VehicleDef::als();
    assert_eq!(v.name, "als");
    assert_eq!(v.planet.radius.to_bits(), RE.to_bits());
    assert_eq!(v.planet.g0.to_bits(), G0.to_bits());
    assert_eq!(v.planet.mu.to_bits(), MU.to_bits());
    assert_eq!(v.stages.len(), 2);
    let (s1, s2) = (v.stage(0), v.stage(1));
    for (s, engines) in [(s1, ENGINES_STAGE1), (s2, ENGINES_STAGE2)] {
        assert_eq!(s.engines, engines);
        assert_eq!(s.tvac, TVAC_PER_ENGINE);
        assert_eq!(s.exhaust_velocity, EXHAUST_VELOCITY);
        assert_eq!(s.exit_area, EXIT_AREA_PER_ENGINE);
        assert_eq!(s.moment_arm, MOMENT_ARM);
        assert_eq!(s.s_ref, S_REF);
        assert_eq!(s.cbar, CBAR);
        assert_eq!(s.pitch_inertia, PitchInertia::Linear { a: IYY_A, b: IYY_B });
    }
    assert_eq!((s1.drag_factor, s2.drag_factor), (1.0, 0.5));
    assert_eq!(s1.ignition_mass, M0);
    assert_eq!(s1.burnout_mass, Some(M_STAGE_MINUS));
    assert_eq!(s1.dropped_mass, M_DROPPED_AT_STAGING);
    assert_eq!(s2.ignition_mass, M_STAGE_MINUS - M_DROPPED_AT_STAGING);
    assert_eq!(s2.burnout_mass, None);
    assert_eq!(v.normalising_mass, M_T);
    assert_eq!(v.alpha_switch_fraction, ALPHA_SWITCH_FRACTION);
    assert_eq!(v.gimbal_limit_deg, 10.0);
    let g0 = GAMMA0_DEG.to_radians();
    let want = [R0, 0.0, V0, g0, M0, g0, -V0 * g0.cos() / R0];
    assert_eq!(
        v.initial_state().map(f64::to_bits),
        want.map(f64::to_bits),
        "hand-over state"
    );
    let t = v.target_orbit();
    let (a, e) = target_a_e();
    assert_eq!((t.a.to_bits(), t.e.to_bits()), (a.to_bits(), e.to_bits()));
    // The content hash ignores comments and layout, and changes with any number.
    let relaid = ALS_TOML.replace("# ", "#  ").replace(" = ", "   =   ");
    let same = VehicleDef::parse(&relaid, "relaid.toml").unwrap();
    assert_eq!(same.hash(), v.hash());
    assert_ne!(common::other_vehicle().hash(), v.hash());
}

/// A batch on the lane engine at this machine's width.
fn lanes(
    sched: &ascentmc::Schedule,
    nominal: &Vehicle,
    runs: &[RunParams],
    s: &SimSettings,
) -> Vec<ascentmc::RunResult> {
    let width = ascentmc::sim::lanes::LaneWidth::detect();
    ascentmc::sim::lanes::fly_batch_lanes(sched, nominal, runs, s, width)
}

/// The ALS file with `from` replaced by `to` (which must occur), parsed.
fn edited(from: &str, to: &str) -> Result<VehicleDef, String> {
    assert!(ALS_TOML.contains(from), "{from}");
    VehicleDef::parse(&ALS_TOML.replacen(from, to, 1), "v.toml").map_err(|e| e.to_string())
}

#[test]
fn bad_vehicle_files_are_refused_with_their_location_and_key() {
    // (edit, the message's start: file:line:column: key, then words of the reason)
    let cases: [(&str, &str, &str, &[&str]); 15] = [
        (
            "radius_m = 6377940.0",
            "",
            "v.toml:10:1",
            &["missing field `radius_m`"],
        ),
        (
            "drag_factor = 1.0",
            "drag_factor = 1.0\nthrust_vector = 3",
            "v.toml:",
            &["unknown field `thrust_vector`"],
        ),
        (
            "speed_mps = 118.63",
            "speed_mps = nan",
            "v.toml:22:13: initial.speed_mps",
            &["finite"],
        ),
        (
            "radius_m = 6377940.0",
            "radius_m = inf",
            "v.toml:11:12: planet.radius_m",
            &["finite"],
        ),
        (
            "thrust_moment_arm_m = 34.2 ",
            "thrust_moment_arm_m = -34.2 ",
            "v.toml:43:23: stage.1.thrust_moment_arm_m",
            &["positive", "-34.2"],
        ),
        (
            "vacuum_thrust_per_engine_n = 2585880.0   #",
            "vacuum_thrust_per_engine_n = 1e5   #",
            "v.toml:37:30: stage.1.vacuum_thrust_per_engine_n",
            &["thrust-to-weight", "must exceed 1"],
        ),
        (
            "burnout_mass_kg = 936518.0",
            "burnout_mass_kg = 1600000.0",
            "v.toml:41:19: stage.1.burnout_mass_kg",
            &["below the ignition mass"],
        ),
        (
            "apogee_altitude_m = 277813.0",
            "apogee_altitude_m = 140000.0",
            "v.toml:27:22: target.perigee_altitude_m",
            &["above the apogee"],
        ),
        (
            "perigee_altitude_m = 148164.0",
            "perigee_altitude_m = 90000.0",
            "v.toml:27:22: target.perigee_altitude_m",
            &["inside the atmosphere"],
        ),
        (
            "ignition_mass_kg = 837936.0",
            "ignition_mass_kg = 837000.0",
            "v.toml:54:20: stage.2.ignition_mass_kg",
            &["837936 kg expected"],
        ),
        (
            "model = \"paper\"",
            "model = \"us1962\"",
            "v.toml:15:9: atmosphere.model",
            &["unknown model \"us1962\""],
        ),
        (
            "engines = 10",
            "engines = 10.5",
            "v.toml:36:11: stage.1.engines",
            &["whole number"],
        ),
        (
            "exhaust_velocity_mps = 4217.0\nnozzle",
            "exhaust_velocity_mps = 4217.0\nvacuum_isp_s = 430.0\nnozzle",
            "v.toml:",
            &[
                "stage.1",
                "exactly one of exhaust_velocity_mps and vacuum_isp_s",
            ],
        ),
        (
            "alpha_switch_fraction = 0.95",
            "alpha_switch_fraction = 1.5",
            "v.toml:32:25: guidance.alpha_switch_fraction",
            &["(0, 1]"],
        ),
        (
            "gimbal_limit_deg = 10.0",
            "gimbal_limit_deg = \"ten\"",
            "v.toml:31:20",
            &["a number"],
        ),
    ];
    for (from, to, at, words) in cases {
        let e = edited(from, to).expect_err(to);
        assert!(e.starts_with(at), "{to}: {e}");
        for w in words {
            assert!(e.contains(w), "{to}: {e}");
        }
    }
    // Tabulated atmospheres: the columns belong together, the altitudes increase.
    let table = |h: &str, rho: &str, a: &str| {
        edited(
            "model = \"paper\"",
            &format!(
                "model = \"table\"\naltitude_km = [{h}]\ndensity_kgpm3 = [{rho}]\nsound_speed_mps = [{a}]"
            ),
        )
    };
    assert!(table("0, 50, 150", "1.2, 1e-3, 2e-9", "340, 330, 300").is_ok());
    let e = table("0, 50, 50", "1.2, 1e-3, 2e-9", "340, 330, 300").unwrap_err();
    assert!(
        e.starts_with("v.toml:16:23: atmosphere.altitude_km[2]")
            && e.contains("strictly increasing"),
        "{e}"
    );
    let e = table("0, 50, 150", "1.2, -1e-3, 2e-9", "340, 330, 300").unwrap_err();
    assert!(
        e.contains("atmosphere.density_kgpm3[1]: must be positive"),
        "{e}"
    );
    let e = table("0, 50, 150", "1.2, 1e-3", "340, 330, 300").unwrap_err();
    assert!(e.contains("as many densities"), "{e}");
    let e = edited("model = \"paper\"", "model = \"table\"").unwrap_err();
    assert!(e.contains("atmosphere.altitude_km: missing"), "{e}");
    let e = edited(
        "model = \"paper\"",
        "model = \"us1976\"\naltitude_km = [0, 1]",
    )
    .unwrap_err();
    assert!(e.contains("belong to model = \"table\""), "{e}");
    // Four stages: said in words, located at the first [[stage]].
    let last = &ALS_TOML[ALS_TOML.rfind("[[stage]]").unwrap()..];
    let four = format!("{ALS_TOML}\n{last}\n{last}");
    let e = VehicleDef::parse(&four, "v.toml").unwrap_err().to_string();
    assert!(e.contains("1 to 3 stages; this file has 4"), "{e}");
    // A file that is not there.
    let e = VehicleDef::read(std::path::Path::new("/nonexistent/v.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("/nonexistent/v.toml: cannot read"), "{e}");
    // Derived forms: vacuum Isp for the exhaust velocity, propellant for the burnout mass.
    let d = edited(
        "exhaust_velocity_mps = 4217.0\nnozzle",
        "vacuum_isp_s = 430.0\nnozzle",
    )
    .unwrap();
    assert_eq!(d.stage(0).exhaust_velocity, 430.0 * 9.80665);
    let d = edited(
        "burnout_mass_kg = 936518.0",
        "propellant_mass_kg = 632822.69",
    )
    .unwrap();
    assert!((d.stage(0).burnout_mass.unwrap() - M_STAGE_MINUS).abs() < 1e-6);
}

/// The paper's file with every engine's vacuum thrust written as 2 585 880 x 1.02.
fn more_thrust() -> &'static VehicleDef {
    let t = format!("{:?}", TVAC_PER_ENGINE * 1.02);
    let text = ALS_TOML.replace(
        "vacuum_thrust_per_engine_n = 2585880.0",
        &format!("vacuum_thrust_per_engine_n = {t}"),
    );
    VehicleDef::intern(VehicleDef::parse(&text, "more_thrust.toml").unwrap())
}

#[test]
fn a_vehicle_file_flies_as_its_numbers_say_through_the_whole_chain() {
    // The file's thrust against the same thrust as a dispersion of the paper's vehicle: every
    // derived number is the same arithmetic, so the optimum, the gains and the closed loop on
    // both CPU engines agree bit for bit. The file's numbers reach every stage of the chain.
    let def = more_thrust();
    let scaled = Vehicle {
        thrust_scale: 1.02,
        ..Vehicle::default()
    };
    let x = [RE + 20e3, 0.0, 900.0, 0.6, 1.2e6, 0.62, 1e-3];
    for st in [Stage::FIRST, Stage::at(1)] {
        let a = ascentmc::dynamics::full_rhs(&Vehicle::of(def), st, &x, 0.01);
        let b = ascentmc::dynamics::full_rhs(&scaled, st, &x, 0.01);
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{st:?}");
    }
    let settings = SolveSettings::default();
    let from_file = Reference::solve(&Problem::of(def), &settings).expect("file's optimum");
    let p = Problem {
        vehicle: scaled,
        ..Problem::default()
    };
    let from_scale = Reference::solve(&p, &settings).expect("scaled optimum");
    assert_eq!(
        from_file.last().m.to_bits(),
        from_scale.last().m.to_bits(),
        "optimum m_f {} vs {}",
        from_file.last().m,
        from_scale.last().m
    );
    assert!(
        from_file.last().m
            > Reference::solve(&Problem::default(), &settings)
                .unwrap()
                .last()
                .m,
        "more thrust, less gravity loss, more mass in orbit"
    );
    let g = build(&from_file, &ScheduleOptions::default()).expect("gains");
    let s = SimSettings::default();
    let runs: Vec<RunParams> = (0..6)
        .map(|i| {
            let mut r = RunParams::nominal(def);
            r.cd_scale = 1.0 + 0.02 * i as f64;
            r.alpha_constraint = i % 2 == 1;
            r
        })
        .collect();
    let file_nominal = Vehicle::of(def);
    let lanes = lanes(&g.schedule, &file_nominal, &runs, &s);
    for (k, r) in runs.iter().enumerate() {
        let a = fly(&g.schedule, &file_nominal, r, &s, None);
        let b = fly(&g.schedule, &scaled, r, &s, None);
        assert_eq!(a.status, ascentmc::sim::Status::Ok, "run {k}");
        assert_eq!(
            (a.m_f.to_bits(), a.perigee_alt.to_bits(), a.t_f.to_bits()),
            (b.m_f.to_bits(), b.perigee_alt.to_bits(), b.t_f.to_bits()),
            "run {k}: file vs scale"
        );
        // The lane engine flies the file's vehicle too (its kernels agree to within rounding).
        assert_eq!(lanes[k].status, a.status, "run {k}");
        assert!((lanes[k].m_f - a.m_f).abs() < 1e-3, "run {k} lanes m_f");
    }
}

#[test]
fn a_spec_names_its_vehicle_relative_to_itself() {
    let dir = std::env::temp_dir().join(format!("ascentmc-vehicle-spec-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("vehicles")).unwrap();
    let text = ALS_TOML.replace("name = \"als\"", "name = \"als_copy\"");
    std::fs::write(dir.join("vehicles/copy.toml"), &text).unwrap();
    let spec = "name = \"v\"\nruns = 8\nvehicle = \"vehicles/copy.toml\"\n";
    std::fs::write(dir.join("s.toml"), spec).unwrap();
    let s = ascentmc::campaign::Spec::load(&dir.join("s.toml")).expect("spec with its vehicle");
    assert_eq!(s.vehicle.name, "als_copy");
    assert_eq!(
        s.gimbal_limit,
        10f64.to_radians(),
        "the vehicle's gimbal limit"
    );
    // A bad vehicle: the spec's line that names it, then the vehicle file's own location.
    std::fs::write(
        dir.join("vehicles/bad.toml"),
        text.replace("speed_mps = 118.63", "speed_mps = -1.0"),
    )
    .unwrap();
    std::fs::write(dir.join("s.toml"), spec.replace("copy.toml", "bad.toml")).unwrap();
    let e = ascentmc::campaign::Spec::load(&dir.join("s.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("s.toml:3:11: vehicle: "), "{e}");
    assert!(
        e.contains("bad.toml:22:13: initial.speed_mps: must be positive"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_campaign_records_its_vehicle_and_refuses_to_resume_with_another() {
    let dir = common::tmp_dir("vehicle", "resume");
    let veh = dir.join("mine.toml");
    let text = ALS_TOML.replace("name = \"als\"", "name = \"mine\"");
    std::fs::write(&veh, &text).unwrap();
    let spec = common::write_spec(
        &dir,
        "name = \"mine\"\nruns = 8\nbackend = \"cpu\"\nvehicle = \"mine.toml\"\n\
         [dispersions]\ncd_scale = { dist = \"normal\", sigma = 0.02 }\n",
    );
    let out = dir.join("out");
    let opts = common::campaign_options(&out);
    ascentmc::campaign::run(&spec, &opts).expect("campaign of the file's vehicle");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    let hash = VehicleDef::load(&veh).unwrap().hash();
    assert_eq!(m["fields"]["vehicle"], "mine");
    assert_eq!(m["fields"]["vehicle_hash"], hash.as_str());
    // The same vehicle resumes; an edited one is refused, naming the vehicle's hash.
    let resume = ascentmc::campaign::CampaignOptions {
        resume: true,
        ..common::campaign_options(&out)
    };
    ascentmc::campaign::run(&spec, &resume).expect("the same vehicle resumes");
    std::fs::write(
        &veh,
        text.replace("drag_factor = 0.5", "drag_factor = 0.55"),
    )
    .unwrap();
    let e = ascentmc::campaign::run(&spec, &resume)
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("vehicle_hash"), "{e}");
}

#[test]
fn the_lane_engine_flies_a_vehicle_whose_stages_differ_as_the_scalar_path_does() {
    // Lanes in stage 1 and stage 2 side by side: each lane must read its own stage's areas,
    // exit area and Iyy fit (the paper's two stages share them, so only another vehicle shows
    // a lane reading its neighbour's stage).
    let def = common::other_vehicle();
    let r = Reference::solve(&Problem::of(def), &SolveSettings::default()).expect("optimum");
    let g = build(&r, &ScheduleOptions::default()).expect("gains");
    let s = SimSettings::default();
    let runs: Vec<RunParams> = (0..24)
        .map(|i| {
            let mut p = RunParams::nominal(def);
            // Staging from 0.8 to 1.2 of the nominal time: stage 1 and 2 lanes overlap.
            p.thrust_scale = 0.8 + 0.4 * ((i as f64 * 0.618).fract());
            p.cd_scale = 1.0 + 0.1 * ((i as f64 * 0.414).fract() - 0.5);
            p.alpha_constraint = i % 3 == 0;
            p
        })
        .collect();
    let nominal = Vehicle::of(def);
    let lanes = lanes(&g.schedule, &nominal, &runs, &s);
    let scalar = ascentmc::sim::fly_batch(&g.schedule, &nominal, &runs, &s);
    let mut ok = 0;
    for (k, (a, b)) in lanes.iter().zip(&scalar).enumerate() {
        assert_eq!(a.status, b.status, "run {k}");
        ok += usize::from(b.status == ascentmc::sim::Status::Ok);
        if b.status == ascentmc::sim::Status::Ok {
            assert!(
                (a.m_f - b.m_f).abs() < 1e-3,
                "run {k}: m_f {} vs {}",
                a.m_f,
                b.m_f
            );
            assert!(
                (a.perigee_alt - b.perigee_alt).abs() < 1e-2,
                "run {k}: perigee"
            );
        }
    }
    assert!(ok >= 12, "most of these runs reach orbit ({ok} of 24)");
}

#[test]
fn every_shipped_vehicle_reaches_orbit_in_its_2000_run_campaign() {
    // dispersions/<vehicle>.toml: relative dispersions of Iyy, aerodynamics, density, thrust and
    // Isp, and small initial-state scatter, on the file's vehicle; the verdict in its report.
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    for f in common::shipped_vehicles() {
        let name = f.file_stem().unwrap().to_string_lossy().to_string();
        let spec = root.join("dispersions").join(format!("{name}.toml"));
        assert!(
            spec.exists(),
            "a campaign for every shipped vehicle: {}",
            spec.display()
        );
        let out = common::tmp_dir("vehicle", &name);
        let opts = ascentmc::campaign::CampaignOptions {
            backend: Some(ascentmc::backend::BackendChoice::Cpu),
            ..common::campaign_options(&out)
        };
        ascentmc::campaign::run(&spec, &opts).expect("campaign");
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        let runs = s["runs"].as_f64().unwrap();
        let ok = s["status.ok"].as_f64().unwrap_or(0.0);
        println!("{name}: {ok} of {runs} runs reach orbit");
        assert_eq!(runs, 2000.0, "{name}");
        assert!(ok >= 0.99 * runs, "{name}: {ok} of {runs} reach orbit");
        assert_eq!(s["verdict.reached_orbit.verdict"], "met", "{name}");
        // Every requirement of the vehicle's own spec (its orbit tolerances) is met.
        let verdicts: Vec<(&String, &serde_json::Value)> = s
            .as_object()
            .unwrap()
            .iter()
            .filter(|(k, _)| k.starts_with("verdict.") && k.ends_with(".verdict"))
            .collect();
        assert!(verdicts.len() >= 3, "{name}: {verdicts:?}");
        for (k, v) in verdicts {
            assert_eq!(v, "met", "{name}: {k}");
        }
        let md = std::fs::read_to_string(out.join("report.md")).unwrap();
        assert!(
            md.contains(&format!("Vehicle: {name} (")),
            "{name}: the report names it"
        );
        assert!(
            md.contains("| reached orbit |"),
            "{name}: the verdict in the report"
        );
        std::fs::remove_dir_all(&out).ok();
    }
}

#[test]
fn a_last_stage_that_runs_dry_before_the_orbit_is_flagged_on_every_engine() {
    // The small vehicle with its last stage's burnout mass 2 kg under the optimum's m_f: runs
    // with a little less Isp burn it all before the orbit. Never "ok" below the burnout mass.
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let small = VehicleDef::load(&root.join("vehicles/small_two_stage.toml")).unwrap();
    let m_f = Reference::solve(&Problem::of(small), &SolveSettings::default())
        .expect("optimum")
        .last()
        .m;
    let burnout = (m_f - 2.0).round();
    let from = "burnout_mass_kg = 400.0";
    assert!(small.text.contains(from));
    let tight = small
        .text
        .replace(from, &format!("burnout_mass_kg = {burnout:?}"));
    let def = VehicleDef::intern(VehicleDef::parse(&tight, "tight.toml").expect("valid"));
    let r = Reference::solve(&Problem::of(def), &SolveSettings::default()).expect("optimum");
    assert_eq!(
        r.last().m.to_bits(),
        m_f.to_bits(),
        "the burnout mass changes no optimum"
    );
    let g = build(&r, &ScheduleOptions::default()).expect("gains");
    let s = SimSettings {
        gimbal_limit: def.gimbal_limit_deg.to_radians(),
        ..SimSettings::default()
    };
    let runs: Vec<RunParams> = (0..16)
        .map(|i| {
            let mut p = RunParams::nominal(def);
            p.exhaust_velocity_scale = 0.996 + 0.0005 * i as f64;
            p
        })
        .collect();
    let nominal = Vehicle::of(def);
    let scalar = ascentmc::sim::fly_batch(&g.schedule, &nominal, &runs, &s);
    let lanes = lanes(&g.schedule, &nominal, &runs, &s);
    let dry = ascentmc::sim::Status::PropellantExhausted;
    let n_dry = scalar.iter().filter(|r| r.status == dry).count();
    let n_ok = scalar
        .iter()
        .filter(|r| r.status == ascentmc::sim::Status::Ok)
        .count();
    println!("{n_dry} of 16 runs ran dry, {n_ok} reached orbit");
    assert!(n_dry >= 2 && n_ok >= 2, "{n_dry} dry, {n_ok} ok");
    for (k, (a, b)) in scalar.iter().zip(&lanes).enumerate() {
        assert_eq!(a.status, b.status, "run {k}: scalar vs lanes");
        if a.status == ascentmc::sim::Status::Ok {
            assert!(a.m_f >= burnout, "run {k}: ok at m_f {}", a.m_f);
        }
    }
    if let Some(ctx) = common::gpu_context() {
        let eng = ascentmc::gpu::engine::GpuEngine::with_precision(ctx, None).expect("engine");
        let gpu = eng
            .run_batch(&g.schedule, &nominal, &runs, &s)
            .expect("GPU");
        for (k, (a, b)) in scalar.iter().zip(&gpu).enumerate() {
            assert_eq!(a.status, b.status, "run {k}: cpu vs gpu");
        }
    }
}

#[test]
fn a_tabulated_atmosphere_flies_as_the_standard_it_samples() {
    // The medium vehicle in the US 1976 standard (a C1 table of the standard's equations);
    // the same vehicle with a table of the standard's values every 2 km (interpolated
    // monotone-C1 between them) reaches nearly the same optimum, and the paper's fit another.
    use ascentmc::model::atmosphere_table::us1976;
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("vehicles/medium_two_stage.toml")).unwrap();
    let from = "model = \"us1976\"";
    assert!(text.contains(from));
    let tab = common::atmosphere_table_toml(&us1976::at);
    let solve = |t: String, name: &str| {
        let d = VehicleDef::intern(VehicleDef::parse(&t, name).expect("valid"));
        Reference::solve(&Problem::of(d), &SolveSettings::default())
            .expect("optimum")
            .last()
            .m
    };
    let standard = solve(text.clone(), "us1976.toml");
    let sampled = solve(text.replace(from, &tab), "table.toml");
    let paper = solve(text.replace(from, "model = \"paper\""), "paper.toml");
    println!("m_f: US 1976 {standard:.2} kg, its 2 km table {sampled:.2} kg, the paper's fit {paper:.2} kg");
    assert!((standard - sampled).abs() < 5.0, "{standard} vs {sampled}");
    assert!((standard - paper).abs() > (standard - sampled).abs());
}

/// The three-stage example's last stage alone, handed over where the three-stage optimum lights
/// it (normalised by the same mass): a one-stage vehicle.
fn last_stage_alone(three: &Reference) -> &'static VehicleDef {
    let text = std::fs::read_to_string(
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("vehicles/three_stage.toml"),
    )
    .unwrap();
    let s = &three.samples[three.stage_range(Stage::at(2))][0];
    let re = three.problem.vehicle.def.planet.radius;
    let first = text.find("[[stage]]").unwrap();
    let last = text.rfind("[[stage]]").unwrap();
    let text = format!("{}{}", &text[..first], &text[last..])
        .replace(
            "altitude_m = 500.0",
            &format!("altitude_m = {:?}", s.r - re),
        )
        .replace("speed_mps = 80.0", &format!("speed_mps = {:?}", s.v))
        .replace(
            "flight_path_deg = 84.0",
            &format!("flight_path_deg = {:?}", s.gamma.to_degrees()),
        )
        .replace(
            "alpha_switch_fraction = 0.95",
            "alpha_switch_fraction = 0.95\nnormalising_mass_kg = 135100.0",
        )
        .replace("name = \"three_stage\"", "name = \"upper_stage\"");
    VehicleDef::intern(VehicleDef::parse(&text, "upper_stage.toml").expect("valid one-stage file"))
}

#[test]
fn one_and_three_stage_vehicles_fly_the_whole_chain() {
    // Three stages: two separations in the optimum (H continuous across both), three stages in
    // the schedule, the closed loop staging twice on both CPU engines. One stage (the third
    // alone, lit where the three-stage optimum lights it): by the principle of optimality its
    // optimum is the three-stage optimum's tail, so m_f and the time to go agree; no
    // separation, no alpha switch, t_stage NaN.
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let def = VehicleDef::load(&root.join("vehicles/three_stage.toml")).unwrap();
    assert_eq!(def.stages.len(), 3);
    let three = Reference::solve(&Problem::of(def), &SolveSettings::default()).expect("optimum");
    let s = &three.samples;
    let separations: Vec<usize> = (1..s.len())
        .filter(|&i| s[i].stage != s[i - 1].stage)
        .collect();
    assert_eq!(separations.len(), 2, "two separations");
    for &i in &separations {
        assert!(
            (s[i].hamiltonian - s[i - 1].hamiltonian).abs() < 1e-10,
            "H continuous at t = {}",
            s[i].t
        );
        assert_eq!(s[i].t, s[i - 1].t, "both sides recorded");
    }
    let sum = three.summary();
    assert!(sum.residual_norm < 1e-10 && sum.legendre_clebsch_min > 0.0);
    // Each stage burns its propellant: the second separation at the second stage's burnout.
    let sep = def.separations();
    let i2 = separations[1];
    assert!((s[i2 - 1].m - sep[1][0]).abs() < 1e-6, "{}", s[i2 - 1].m);
    assert!((s[i2].m - (sep[1][0] - sep[1][1])).abs() < 1e-6);
    let g = build(&three, &ScheduleOptions::default()).expect("gains");
    assert_eq!(g.schedule.stages.len(), 3);
    assert_eq!(g.schedule.separations, sep);
    let set = SimSettings {
        gimbal_limit: def.gimbal_limit_deg.to_radians(),
        ..SimSettings::default()
    };
    let nominal = Vehicle::of(def);
    let runs: Vec<RunParams> = (0..8)
        .map(|i| {
            let mut r = RunParams::nominal(def);
            r.cd_scale = 1.0 + 0.02 * (i as f64 - 4.0);
            r.thrust_scale = 1.0 + 0.002 * (i as f64 - 4.0);
            r.alpha_constraint = i % 2 == 1;
            r
        })
        .collect();
    let flown_lanes = lanes(&g.schedule, &nominal, &runs, &set);
    for (k, r) in runs.iter().enumerate() {
        let mut history = Vec::new();
        let a = fly(&g.schedule, &nominal, r, &set, Some(&mut history));
        assert_eq!(a.status, ascentmc::sim::Status::Ok, "run {k}");
        assert!(
            (a.m_f - three.last().m).abs() < 50.0,
            "run {k}: m_f {}",
            a.m_f
        );
        let stages: std::collections::BTreeSet<u8> = history.iter().map(|h| h.stage).collect();
        assert_eq!(stages.into_iter().collect::<Vec<_>>(), [1, 2, 3], "run {k}");
        assert_eq!(flown_lanes[k].status, a.status, "run {k}");
        assert!(
            (flown_lanes[k].m_f - a.m_f).abs() < 1e-3,
            "run {k} lanes m_f"
        );
        assert!(
            (flown_lanes[k].perigee_alt - a.perigee_alt).abs() < 1e-2,
            "run {k} lanes"
        );
    }
    let nominal_run = fly(&g.schedule, &nominal, &RunParams::nominal(def), &set, None);
    assert!(
        (nominal_run.m_f - three.last().m).abs() < 5.0,
        "nominal closed loop {} vs optimum {}",
        nominal_run.m_f,
        three.last().m
    );

    let one = last_stage_alone(&three);
    assert_eq!(one.stages.len(), 1);
    let r1 = Reference::solve(&Problem::of(one), &SolveSettings::default()).expect("optimum");
    assert!(r1.samples.iter().all(|x| x.stage == Stage::FIRST));
    let t_lit = three.samples[three.stage_range(Stage::at(2))][0].t;
    println!(
        "one stage: m_f {} vs the three-stage tail's {}; time to go {} vs {}",
        r1.last().m,
        three.last().m,
        r1.last().t,
        three.last().t - t_lit
    );
    assert!((r1.last().m - three.last().m).abs() < 1e-3, "m_f");
    assert!((r1.last().t - (three.last().t - t_lit)).abs() < 1e-3, "t_f");
    let g1 = build(&r1, &ScheduleOptions::default()).expect("gains");
    assert!(g1.schedule.separations.is_empty());
    let n1 = Vehicle::of(one);
    let runs: Vec<RunParams> = (0..4)
        .map(|i| {
            let mut r = RunParams::nominal(one);
            r.cd_scale = 1.0 + 0.05 * i as f64;
            r.alpha_constraint = i % 2 == 1;
            r
        })
        .collect();
    let lanes1 = lanes(&g1.schedule, &n1, &runs, &set);
    for (k, r) in runs.iter().enumerate() {
        let a = fly(&g1.schedule, &n1, r, &set, None);
        assert_eq!(a.status, ascentmc::sim::Status::Ok, "one stage, run {k}");
        assert!(
            (a.m_f - r1.last().m).abs() < 5.0,
            "one stage run {k}: {}",
            a.m_f
        );
        assert!(
            a.t_stage.is_nan() && a.alpha_at_staging().is_nan(),
            "no separation"
        );
        assert_eq!(lanes1[k].status, a.status);
        assert!(
            (lanes1[k].m_f - a.m_f).abs() < 1e-3,
            "one stage run {k} lanes"
        );
    }
    // On the GPU too (lavapipe in CI): the stage count reaches the shader through its buffers.
    if let Some(ctx) = common::gpu_context() {
        let eng = ascentmc::gpu::engine::GpuEngine::with_precision(ctx, None).expect("engine");
        for (sched, nom, runs) in [
            (&g.schedule, &nominal, &runs[..0]),
            (&g1.schedule, &n1, &runs),
        ] {
            let runs: Vec<RunParams> = if runs.is_empty() {
                (0..4).map(|_| RunParams::nominal(def)).collect()
            } else {
                runs.to_vec()
            };
            let cpu = ascentmc::sim::fly_batch(sched, nom, &runs, &set);
            let gpu = eng.run_batch(sched, nom, &runs, &set).expect("GPU batch");
            for (k, (a, b)) in cpu.iter().zip(&gpu).enumerate() {
                assert_eq!(a.status, b.status, "{}: run {k}", nom.def.name);
                assert!(
                    (a.m_f - b.m_f).abs() < 0.05,
                    "{}: run {k} m_f",
                    nom.def.name
                );
                assert!(
                    (a.perigee_alt - b.perigee_alt).abs() < 0.05,
                    "{}: run {k}",
                    nom.def.name
                );
                assert_eq!(a.t_stage.is_nan(), b.t_stage.is_nan());
            }
        }
    }
}

#[test]
fn an_upper_stage_handed_over_fast_may_have_less_thrust_than_weight() {
    // The three-stage example's last stage alone at 120 km and 5 km/s: 260 kN against about
    // 130 kN of weight at 13.8 t, less the speed's relief. At 0.1 of the thrust it is a weak
    // upper stage (thrust-to-weight 0.2), which a file may describe: only a slow hand-over (a
    // lift-off) must carry its weight.
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("vehicles/three_stage.toml")).unwrap();
    let first = text.find("[[stage]]").unwrap();
    let last = text.rfind("[[stage]]").unwrap();
    let upper = format!("{}{}", &text[..first], &text[last..])
        .replace("altitude_m = 500.0", "altitude_m = 120000.0")
        .replace("speed_mps = 80.0", "speed_mps = 5000.0")
        .replace("flight_path_deg = 84.0", "flight_path_deg = 10.0")
        .replace(
            "vacuum_thrust_per_engine_n = 260000.0",
            "vacuum_thrust_per_engine_n = 26000.0",
        );
    let def = VehicleDef::parse(&upper, "upper.toml").expect("a weak upper stage is a vehicle");
    let (tw, thrust, weight) = def.hand_over_thrust_to_weight();
    assert!(tw < 1.0 && tw > 0.0, "thrust-to-weight {tw}");
    // The weight at 120 km less the relief of 5 km/s cos(10 deg), by hand.
    let r = def.initial.radius;
    let vh = 5000.0 * 10f64.to_radians().cos();
    let w = 13_800.0 * (def.planet.mu / (r * r) - vh * vh / r);
    assert!((weight - w).abs() < 1e-6 * w, "{weight} vs {w}");
    assert!(
        (thrust - 26_000.0).abs() < 1.0,
        "next to vacuum at 120 km: {thrust}"
    );
    // The same stage lit slowly near the ground is a lift-off: refused, saying why.
    let slow = upper
        .replace("altitude_m = 120000.0", "altitude_m = 500.0")
        .replace("speed_mps = 5000.0", "speed_mps = 80.0");
    let e = VehicleDef::parse(&slow, "slow.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("stage.1.vacuum_thrust_per_engine_n")
            && e.contains("thrust-to-weight at the hand-over is")
            && e.contains("at 0.5 km")
            && e.contains("must exceed 1"),
        "{e}"
    );
}

#[test]
fn a_flown_guess_past_burnout_without_an_extremal_names_the_propellant() {
    // A generated one-stage vehicle whose best flown steering reaches the orbit only past its
    // burnout mass. Solved in full, its optimum (from the perigee insertion raised up the
    // orbit, ocp::start) reaches the orbit below burnout too: refused for its propellant with
    // the optimum's mass. With Newton held to one iteration no extremal is found at all: the
    // refusal names the propellant with the guess's mass against burnout.
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let def = VehicleDef::load(&root.join("tests/data/vehicles/short_of_propellant.toml"))
        .expect("the file reads");
    let p = Problem::of(def);
    let Err(e) = Reference::solve(&p, &SolveSettings::default()) else {
        panic!("a vehicle short of propellant is refused");
    };
    let m = e.to_string();
    assert!(m.contains("the optimum reaches the target orbit"), "{m}");
    assert!(m.contains("has not the propellant"), "{m}");
    assert!(m.contains("below the last stage's burnout mass"), "{m}");
    let mut s = SolveSettings::default();
    s.newton.max_iter = 1;
    let Err(e) = Reference::solve(&p, &s) else {
        panic!("no extremal in one Newton iteration");
    };
    let m = e.to_string();
    match e {
        ascentmc::ocp::start::StartError::GuessPropellant {
            guess_m_f, burnout, ..
        } => assert!(guess_m_f < burnout, "{m}"),
        _ => panic!("refused for its propellant: {m}"),
    }
    assert!(m.contains("has not the propellant"), "{m}");
    assert!(m.contains("below the last stage's burnout mass"), "{m}");
    assert!(m.contains("ideal delta-v"), "{m}");
    assert!(!m.contains("NaN"), "{m}");
}

#[test]
fn a_first_guess_that_cannot_fly_names_the_likely_cause() {
    // The three-stage example with its last stage's burnout mass raised to 13 t (almost no
    // propellant): the ideal delta-v falls far short of the target's energy, and its mass at
    // hand-over left to default: both are named, with the hand-over's figures.
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("vehicles/three_stage.toml")).unwrap();
    let from = "burnout_mass_kg = 2300.0";
    assert!(text.contains(from));
    let heavy = text.replace(from, "burnout_mass_kg = 13000.0");
    let def = VehicleDef::intern(VehicleDef::parse(&heavy, "heavy.toml").unwrap());
    let p = Problem::of(def);
    let b = ascentmc::ocp::feasibility::budget(&p);
    // Rocket equation by hand from the file's numbers (c = Isp g0).
    let c = |isp: f64| isp * 9.80665;
    let ideal = c(280.0) * (135_100.0f64 / 47_100.0).ln()
        + c(287.5) * (39_700.0f64 / 15_800.0).ln()
        + c(295.9) * (13_800.0f64 / 13_000.0).ln();
    assert!(
        (b.ideal_dv.unwrap() - ideal).abs() < 1e-6,
        "{:?} vs {ideal}",
        b.ideal_dv
    );
    let why = ascentmc::ocp::feasibility::diagnosis(&p);
    assert!(why.contains("the vehicle cannot reach it"), "{why}");
    assert!(why.contains("initial.mass_kg is not given"), "{why}");
    assert!(why.contains("hand-over at 0.5 km, 80 m/s"), "{why}");
    match Reference::solve(&p, &SolveSettings::default()) {
        Err(e) => {
            let m = e.to_string();
            assert!(
                m.contains("delta-v") || m.contains("has not the propellant"),
                "a physical reason: {m}"
            );
        }
        Ok(_) => panic!("a vehicle without the propellant is refused"),
    }
}

#[test]
fn a_one_stage_reference_has_no_staging_in_its_summary() {
    let def = last_stage_alone(
        &Reference::solve(
            &Problem::of(
                VehicleDef::load(
                    &std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                        .join("vehicles/three_stage.toml"),
                )
                .unwrap(),
            ),
            &SolveSettings::default(),
        )
        .unwrap(),
    );
    let s = Reference::solve(&Problem::of(def), &SolveSettings::default())
        .unwrap()
        .summary();
    assert_eq!(s.t_stage_s, None);
    assert_eq!(s.nu10, None);
    let json = serde_json::to_value(&s).unwrap();
    for k in ["t_stage_s", "stage_alpha_deg", "stage_altitude_km", "nu10"] {
        assert!(json[k].is_null(), "{k}: {}", json[k]);
    }
}

/// Values no vehicle has are refused at their key, with the domain and its reason.
#[test]
fn keys_outside_their_physical_domain_are_refused_with_the_reason() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("vehicles/small_two_stage.toml")).unwrap();
    for (from, to, key, why) in [
        (
            "vacuum_isp_s = 311.0",
            "vacuum_isp_s = 1e160",
            "stage.1.vacuum_isp_s",
            "outside 50-10000 s",
        ),
        (
            "vacuum_isp_s = 311.0",
            "vacuum_isp_s = 20.0",
            "stage.1.vacuum_isp_s",
            "outside 50-10000 s",
        ),
        (
            "engines = 9",
            "engines = 1000000000000000",
            "stage.1.engines",
            "at most 1000",
        ),
        (
            "radius_m = 6378137.0",
            "radius_m = 1.0",
            "planet.radius_m",
            "1 m is outside 100000 m to 100000000 m",
        ),
        (
            "speed_mps = 80.0",
            "speed_mps = 20000.0",
            "initial.speed_mps",
            "beyond the escape speed",
        ),
        (
            "apogee_altitude_m = 500000.0",
            "apogee_altitude_m = 1e12",
            "target.apogee_altitude_m",
            "planet radii",
        ),
        (
            "apogee_altitude_m = 500000.0",
            "apogee_altitude_m = 300000000.0",
            "target.apogee_altitude_m",
            "eccentricity is 0.958",
        ),
        (
            "reference_length_m = 18.0",
            "reference_length_m = 1e-300",
            "stage.1.reference_length_m",
            "outside 0.01 m to 1000 m",
        ),
        (
            "gimbal_limit_deg = 8.0",
            "gimbal_limit_deg = 5e-324",
            "guidance.gimbal_limit_deg",
            "outside 0.1 deg to 90 deg",
        ),
    ] {
        assert!(text.contains(from), "{from}");
        let e = VehicleDef::parse(&text.replacen(from, to, 1), "odd.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains(key) && e.contains(why), "{to}: {e}");
        assert!(
            !e.contains("00000000000"),
            "numbers as a person writes them: {e}"
        );
    }
}

/// Every known hang case ends, with an error, well within a test's time: a pitch inertia so
/// large its square overflows (the SVD of a non-finite matrix never returned).
#[test]
fn known_hang_cases_end_with_an_error() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("vehicles/small_two_stage.toml")).unwrap();
    let from = "pitch_inertia = { model = \"linear\", a_kgm2 = 3.2e5, b_kgm2 = 2.0e4 }";
    assert!(text.contains(from));
    for (a, b) in [(1e154, 2.0e4), (3.2e5, 1e160), (1e300, 1e300)] {
        let big = format!("a_kgm2 = {a:e}, b_kgm2 = {b:e}");
        let t = text.replacen(
            from,
            &format!("pitch_inertia = {{ model = \"linear\", {big} }}"),
            1,
        );
        // The file is refused for its inertia; past the file (a program building the
        // vehicle itself), the solver's own guard ends the solve.
        let e = VehicleDef::parse(&t, "huge_iyy.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("stage.1.pitch_inertia") && e.contains("times m l^2 / 3"),
            "{big}: {e}"
        );
        let mut def = VehicleDef::parse(&text, "small.toml").expect("valid");
        def.stages[0].pitch_inertia = PitchInertia::Linear { a, b };
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let def = VehicleDef::intern(def);
            let out = Reference::solve(&Problem::of(def), &SolveSettings::default())
                .map_err(|e| e.to_string())
                .and_then(|r| {
                    build(&r, &ScheduleOptions::default())
                        .map(|_| ())
                        .map_err(|e| e.to_string())
                });
            tx.send(out).ok();
        });
        let out = rx
            .recv_timeout(std::time::Duration::from_secs(60))
            .unwrap_or_else(|_| panic!("{big}: no answer in 60 s"));
        let e = out.expect_err(&format!("{big}: no gains from an overflowing inertia"));
        assert!(e.contains("inner gains"), "{big}: {e}");
        println!("{big}: {e}");
    }
}

/// A key missing from the top level is said without a line: the parser points at the whole
/// file, and line 1 is whatever is written there (a comment, say). One missing from a table
/// is said at the table's header, named in full.
#[test]
fn a_missing_key_is_named_where_it_belongs() {
    let text = format!(
        "# a comment on line 1\n{}",
        ALS_TOML.replacen("name = \"als\"", "", 1)
    );
    let e = VehicleDef::parse(&text, "v.toml").unwrap_err().to_string();
    assert_eq!(e, "v.toml: missing the top-level key `name`");
    let e = edited("radius_m = 6377940.0", "").unwrap_err();
    assert!(
        e.starts_with("v.toml:10:1: planet.radius_m: missing field `radius_m`"),
        "{e}"
    );
    let spec = ascentmc::campaign::Spec::parse("# a spec\nname = \"x\"\n", "s.toml")
        .unwrap_err()
        .to_string();
    assert_eq!(spec, "s.toml: missing the top-level key `runs`");
}

/// Every solve has a wall-clock guard besides its iteration caps: past its time limit it ends
/// unconverged, naming the stage it was in and the limit (a Slurm task never burns its hours).
#[test]
fn a_solve_past_its_time_limit_ends_naming_the_stage() {
    let settings = SolveSettings {
        time_limit_s: 0.0,
        ..SolveSettings::default()
    };
    let e = Reference::solve(&Problem::default(), &settings)
        .map(|_| ())
        .expect_err("no solve in 0 s")
        .to_string();
    assert!(
        e.starts_with("multiple shooting at vacuum problem (k = 0) of the continuation")
            && e.contains("stopped by the wall-clock guard: the solve's time limit of 0 s passed"),
        "{e}"
    );
    // The guard is the solve's own: the default limit solves the paper's vehicle.
    assert!(Reference::solve(&Problem::default(), &SolveSettings::default()).is_ok());
}
