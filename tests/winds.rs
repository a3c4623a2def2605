//! Winds in the closed loop: still air bit for bit when the wind is zero, a headwind at max
//! qbar raising qbar and |alpha| (the sign of the air-relative kinematics in flight), a
//! campaign through the shipped winds spec recording the loads, and `[wind]` errors located.
//! (The air-relative kinematics and the force rotation by hand: src/model/wind.rs; CPU/GPU
//! parity in wind: tests/gpu_parity.rs.)

mod common;

use ascentmc::model::wind::{WindProfile, WindRun};
use ascentmc::sim::{fly, RunParams, SimSettings};

fn setup() -> &'static (ascentmc::ocp::Reference, ascentmc::guidance::GainBuild) {
    common::nominal()
}

fn jet(peak: f64, alt_km: f64) -> SimSettings {
    SimSettings {
        wind: WindProfile {
            jet_peak_mps: peak,
            jet_alt_km: alt_km,
            jet_fwhm_km: 6.0,
            ..Default::default()
        },
        ..SimSettings::default()
    }
}

#[test]
fn zero_wind_is_still_air_bit_for_bit() {
    let (r, g) = setup();
    let p = RunParams {
        alpha_constraint: true,
        ..RunParams::default()
    };
    let still = fly(
        &g.schedule,
        &r.problem.vehicle,
        &p,
        &SimSettings::default(),
        None,
    );
    // A profile that blows, flown with a zero factor: w = 0 everywhere, the still-air path.
    let zero = RunParams {
        wind: WindRun {
            scale: 0.0,
            ..WindRun::default()
        },
        ..p
    };
    let calm = fly(
        &g.schedule,
        &r.problem.vehicle,
        &zero,
        &jet(40.0, 12.0),
        None,
    );
    assert_eq!(format!("{still:?}"), format!("{calm:?}"));
    // And the same profile at full strength moves the orbit: the test can fail.
    let windy = fly(&g.schedule, &r.problem.vehicle, &p, &jet(40.0, 12.0), None);
    assert!((windy.perigee_alt - still.perigee_alt).abs() > 0.01);
}

#[test]
fn a_headwind_at_max_qbar_raises_qbar_and_alpha() {
    let (r, g) = setup();
    let p = RunParams::default();
    let still = fly(
        &g.schedule,
        &r.problem.vehicle,
        &p,
        &SimSettings::default(),
        None,
    );
    // Where max qbar |alpha| occurs in still air, the jet's peak.
    let h_km = still.peaks.h_max_qbar_alpha / 1e3;
    let head = fly(&g.schedule, &r.problem.vehicle, &p, &jet(-30.0, h_km), None);
    let tail = fly(&g.schedule, &r.problem.vehicle, &p, &jet(30.0, h_km), None);
    println!(
        "max qbar: still {:.0} Pa, head {:.0}, tail {:.0}; max qbar |alpha|: still {:.0} Pa deg, head {:.0}, tail {:.0} (jet at {h_km:.2} km)",
        still.peaks.max_qbar,
        head.peaks.max_qbar,
        tail.peaks.max_qbar,
        still.peaks.max_qbar_alpha.to_degrees(),
        head.peaks.max_qbar_alpha.to_degrees(),
        tail.peaks.max_qbar_alpha.to_degrees()
    );
    assert!(
        head.peaks.max_qbar > still.peaks.max_qbar && still.peaks.max_qbar > tail.peaks.max_qbar
    );
    assert!(head.peaks.max_qbar_alpha > still.peaks.max_qbar_alpha);
    println!(
        "alpha at max qbar: still {:.3} deg, head {:.3}, tail {:.3}",
        still.peaks.alpha_at_max_qbar.to_degrees(),
        head.peaks.alpha_at_max_qbar.to_degrees(),
        tail.peaks.alpha_at_max_qbar.to_degrees()
    );
    assert!(head.peaks.alpha_at_max_qbar.abs() > still.peaks.alpha_at_max_qbar.abs());
    assert!(still.peaks.alpha_at_max_qbar.abs() > tail.peaks.alpha_at_max_qbar.abs());
}

#[test]
fn wind_spec_errors_name_the_field() {
    use ascentmc::campaign::Spec;
    for (text, field) in [
        (
            "name = \"w\"\nruns = 4\n[wind]\naltitude_km = [0.0, 10.0]\nspeed_mps = [1.0]\n",
            "wind.speed_mps",
        ),
        (
            "name = \"w\"\nruns = 4\n[wind]\naltitude_km = [10.0, 5.0]\nspeed_mps = [1.0, 2.0]\n",
            "wind.altitude_km",
        ),
        (
            "name = \"w\"\nruns = 4\n[wind]\njet_peak_mps = 40.0\njet_fwhm_km = 0.0\n",
            "wind.jet_fwhm_km",
        ),
        (
            "name = \"w\"\nruns = 4\n[wind]\nfile = \"nope.csv\"\n",
            "wind.file",
        ),
    ] {
        let e = Spec::parse(text, "/tmp/w.toml").unwrap_err();
        assert_eq!(e.field, field, "{e}");
        assert!(e.line >= 3, "{e}");
    }
    // A CSV table beside the spec, with a header and a comment.
    let dir = common::tmp_dir("winds", "csv");
    std::fs::write(
        dir.join("w.csv"),
        "altitude_km,wind_mps\n0,0\n# the jet\n12,45\n30,5\n",
    )
    .unwrap();
    let spec = dir.join("s.toml");
    std::fs::write(&spec, "name = \"w\"\nruns = 4\n[wind]\nfile = \"w.csv\"\n").unwrap();
    let s = Spec::load(&spec).unwrap();
    assert_eq!(s.wind.table_len, 3);
    assert_eq!(s.wind.at(6.0, &WindRun::default()), 22.5);
}

/// A wind file is read strictly: every shape that is not `altitude_km,wind_mps` rows is refused
/// with the file, the line and the column, never flown as still air; from `simulate` the
/// message names `--wind-file`.
#[test]
fn a_wind_file_that_is_not_the_format_is_refused_where_it_is_wrong() {
    use ascentmc::campaign::Spec;
    let dir = common::tmp_dir("winds", "bad_csv");
    for (name, text, want) in [
        ("empty.csv", "", "no data rows"),
        ("comments.csv", "# only a comment\n\n", "no data rows"),
        ("header.csv", "altitude_km,wind_mps\n", "no data rows"),
        (
            "semicolon.csv",
            "0;0\n10;5\n",
            "bad.csv:1:1: want two comma-separated",
        ),
        (
            "three.csv",
            "0,0,1\n10,5,2\n",
            ":1:1: want two comma-separated columns",
        ),
        (
            "word.csv",
            "0,0\n10,fast\n",
            ":2:4: wind_mps: 'fast' is not a finite number",
        ),
        (
            "nan.csv",
            "0,0\n10,nan\n",
            ":2:4: wind_mps: 'nan' is not a finite number",
        ),
        (
            "late_header.csv",
            "0,0\nalt,wind\n",
            ":2:1: altitude_km: 'alt'",
        ),
        ("one_row.csv", "0,0\n", "one data row"),
        (
            "falling.csv",
            "0,0\n10,5\n5,1\n",
            ":3:1: altitude_km: 5 km after 10 km",
        ),
        (
            "gale.csv",
            "0,0\n10,400\n",
            ":2:4: wind_mps: 400 m/s is beyond 300 m/s",
        ),
    ] {
        let csv = dir.join(name);
        std::fs::write(&csv, text).unwrap();
        // Each under the same name, so that the expected messages can name it.
        std::fs::copy(&csv, dir.join("bad.csv")).unwrap();
        let spec = dir.join("s.toml");
        std::fs::write(
            &spec,
            "name = \"w\"\nruns = 4\n[wind]\nfile = \"bad.csv\"\n",
        )
        .unwrap();
        let e = Spec::load(&spec).unwrap_err();
        assert_eq!(e.field, "wind.file", "{name}: {e}");
        assert!(e.to_string().contains(want), "{name}: {e}");
        let flag = ascentmc::commands::simulate::WindFlags {
            wind_file: Some(dir.join("bad.csv").display().to_string()),
            ..Default::default()
        }
        .profile()
        .unwrap_err()
        .to_string();
        assert!(
            flag.starts_with("--wind-file: ") && flag.contains(want),
            "{name}: {flag}"
        );
    }
}

/// A named pipe given as a file is refused at once (opening it would wait for a writer for
/// ever), and so is a directory.
#[cfg(unix)]
#[test]
fn a_fifo_or_a_directory_is_refused_not_waited_on() {
    let dir = common::tmp_dir("winds", "fifo");
    let fifo = dir.join("pipe.toml");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo");
    assert!(made.success());
    let e = ascentmc::model::VehicleDef::load(&fifo)
        .unwrap_err()
        .to_string();
    assert!(e.contains("a named pipe (FIFO), not a regular file"), "{e}");
    let e = ascentmc::campaign::Spec::load(&fifo)
        .unwrap_err()
        .to_string();
    assert!(e.contains("a named pipe (FIFO), not a regular file"), "{e}");
    let e = ascentmc::campaign::Spec::load(&dir)
        .unwrap_err()
        .to_string();
    assert!(e.contains("a directory, not a regular file"), "{e}");
    std::fs::write(
        dir.join("s.toml"),
        "name = \"w\"\nruns = 4\n[wind]\nfile = \"pipe.toml\"\n",
    )
    .unwrap();
    let e = ascentmc::campaign::Spec::load(&dir.join("s.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("a named pipe (FIFO), not a regular file"), "{e}");
}

/// A campaign whose wind comes from a CSV file keeps a copy of it (and of the vehicle) in its
/// folder and its parts: moved to another folder, with the original CSV gone, it reruns bit
/// for bit and reports from any working directory. A copy or a spec.toml edited afterwards is
/// named by status, rerun and report, with the key that differs.
#[test]
fn a_wind_file_campaign_moved_elsewhere_reruns_bit_for_bit() {
    let d = common::tmp_dir("winds", "moved");
    let (src, other, away) = (d.join("src"), d.join("other"), d.join("away"));
    for f in [&src, &other, &away] {
        std::fs::create_dir_all(f).unwrap();
    }
    let csv = "# a shear layer\naltitude_km,wind_mps\n0,0\n8,-25\n12,-40\n20,-10\n40,0\n";
    std::fs::write(src.join("shear.csv"), csv).unwrap();
    std::fs::write(
        src.join("spec.toml"),
        "name = \"shear\"\nruns = 6\nchunk = 3\nseed = 5\nalpha_constraint = true\n\
         backend = \"cpu\"\n\
         [dispersions]\nv0_mps = { dist = \"normal\", sigma = 1.0 }\n\
         wind_scale = { dist = \"uniform\", lo = -0.5, hi = 0.5 }\n\
         [wind]\nfile = \"shear.csv\"\n",
    )
    .unwrap();
    let camp = d.join("camp");
    let camp_s = camp.display().to_string();
    let (code, _, err) = common::ascentmc_in(&src, &["campaign", "spec.toml", "--out", &camp_s]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        std::fs::read_to_string(camp.join("inputs/wind.csv")).unwrap(),
        csv
    );
    assert!(camp.join("inputs/vehicle.toml").exists());
    // Moved, with the CSV it was made from gone.
    let moved = away.join("moved");
    std::fs::rename(&camp, &moved).unwrap();
    std::fs::remove_file(src.join("shear.csv")).unwrap();
    let moved_s = moved.display().to_string();
    let (code, out, err) = common::ascentmc_in(&other, &["rerun", &moved_s, "4"]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("bit for bit"), "{out}");
    assert!(!err.contains("warning"), "{err}");
    let (code, out, err) = common::ascentmc_in(&away, &["rerun", "moved", "1"]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("bit for bit"), "{out}");
    let (code, _, err) = common::ascentmc_in(&other, &["report", &moved_s]);
    assert_eq!(code, 0, "{err}");
    let (code, out, _) = common::ascentmc_in(&other, &["status", &moved_s]);
    assert_eq!(code, 0, "{out}");
    assert!(!out.contains("warning"), "{out}");
    // An edited copy and an edited spec.toml are named; the runs still follow the parts.
    std::fs::write(moved.join("inputs/wind.csv"), csv.replace("-40", "-45")).unwrap();
    let spec = std::fs::read_to_string(moved.join("spec.toml")).unwrap();
    std::fs::write(
        moved.join("spec.toml"),
        spec.replace("seed = 5", "seed = 6"),
    )
    .unwrap();
    let (code, out, _) = common::ascentmc_in(&other, &["status", &moved_s]);
    assert_eq!(code, 0, "{out}");
    assert!(
        out.contains("inputs/wind.csv was changed after the campaign copied it from \"shear.csv\""),
        "{out}"
    );
    assert!(out.contains("spec.toml no longer matches"), "{out}");
    assert!(out.contains("seed is 6, the campaign's 5"), "{out}");
    let (code, out, err) = common::ascentmc_in(&other, &["rerun", &moved_s, "4"]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("bit for bit"), "{out}");
    assert!(
        err.contains("warning: inputs/wind.csv was changed"),
        "{err}"
    );
    assert!(err.contains("seed is 6"), "{err}");
    let (code, _, err) = common::ascentmc_in(&other, &["report", &moved_s]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("warning: spec.toml no longer matches"),
        "{err}"
    );
    // Resumed from its spec with the CSV's numbers changed, the campaign is refused, naming
    // the table.
    std::fs::write(src.join("shear.csv"), csv.replace("-40", "-45")).unwrap();
    let (code, _, err) = common::ascentmc_in(
        &src,
        &["campaign", "spec.toml", "--out", &moved_s, "--resume"],
    );
    assert_ne!(code, 0);
    assert!(err.contains("wind_table_hash"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}
