//! Target orbits (docs/vehicle.md `[target]`, docs/model.md "The reduced optimal ascent"):
//! circular and near-circular targets solve, the optimum ends on its orbit as an independent
//! re-integration sees it, the insertion options put the end where they say, and a target
//! nearly circular gives nearly the circular optimum (the formulation is regular at e = 0).

use ascentmc::model::definition::ALS_TOML;
use ascentmc::model::{OrbitElements, VehicleDef};
use ascentmc::ocp::{Problem, Reference, SolveSettings};

/// The paper's vehicle with the target `[target]` table's body replaced by `target`.
fn als_to(target: &str, name: &str) -> &'static VehicleDef {
    let text = ALS_TOML.replace(
        "perigee_altitude_m = 148164.0\napogee_altitude_m = 277813.0",
        target,
    );
    assert!(text.contains(target), "the target lines were found");
    VehicleDef::intern(VehicleDef::parse(&text, name).expect("a valid file"))
}

fn solve(def: &'static VehicleDef) -> Reference {
    Reference::solve(&Problem::of(def), &SolveSettings::default())
        .unwrap_or_else(|e| panic!("{}: {e}", def.file))
}

/// The orbit the solved controls fly to, re-integrated independently of the solver.
fn flown_orbit(r: &Reference) -> OrbitElements {
    let x = r.reintegrated_final_state();
    OrbitElements::from_state(&r.problem.vehicle.def.planet, x[0], x[2], x[3])
}

/// Every vehicle of vehicles/ (the paper's included) with its `[target]` replaced by the
/// circular orbit at `h` m.
fn shipped_to_circular(h: f64) -> Vec<&'static VehicleDef> {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("vehicles");
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 6, "{files:?}");
    files
        .iter()
        .map(|f| {
            let text: String = std::fs::read_to_string(f)
                .unwrap()
                .lines()
                .map(|l| {
                    if l.starts_with("perigee_altitude_m") {
                        format!("perigee_altitude_m = {h:.1}")
                    } else if l.starts_with("apogee_altitude_m") {
                        format!("apogee_altitude_m = {h:.1}")
                    } else {
                        l.to_string()
                    }
                })
                .collect::<Vec<_>>()
                .join("\n");
            assert!(text.contains(&format!("apogee_altitude_m = {h:.1}")));
            let name = format!(
                "{}_circular_{h}.toml",
                f.file_stem().unwrap().to_string_lossy()
            );
            VehicleDef::intern(VehicleDef::parse(&text, &name).expect("a valid file"))
        })
        .collect()
}

#[test]
fn circular_targets_solve_and_end_on_their_orbit() {
    for km in [150.0, 200.0, 400.0] {
        for def in shipped_to_circular(km * 1e3) {
            let h = km * 1e3;
            let r = solve(def);
            let s = r.summary();
            let el = flown_orbit(&r);
            println!(
                "{} {km} km circular: m_f {:.1} kg, t_f {:.2} s, re-integrated perigee {:.4} km, \
            apogee {:.4} km, e {:.2e}, {} Newton iterations",
                def.name,
                s.m_f_kg,
                s.t_f_s,
                el.perigee_alt / 1e3,
                el.apogee_alt / 1e3,
                el.e,
                s.newton_iterations
            );
            assert!(s.residual_norm < 1e-9, "{km} km: |F| = {}", s.residual_norm);
            // The re-integrated end differs from the solver's by (dr, dV, dgamma); to first order
            // on a circle that moves a by at most 2 dr + 2 r dV / V and a e by at most
            // dr + 2 r dV / V + r dgamma. The orbit is missed by no more than that: the solver's
            // own end is on the orbit (the paper's vehicle: 1.6e-3 m here).
            let [dr, dv, dg, _] = r.reintegration_check();
            let (rf, vf) = (r.last().r, r.last().v);
            let bound = 3.0 * dr + 4.0 * rf * dv / vf + rf * dg;
            assert!(
                (el.perigee_alt - h).abs() <= bound && (el.apogee_alt - h).abs() <= bound,
                "{} {km} km: flies to {} x {} m (bound {bound} m)",
                def.name,
                el.perigee_alt,
                el.apogee_alt
            );
            assert!(r.last().gamma.abs() < 1e-9, "gamma_f = {}", r.last().gamma);
        }
    }
}

#[test]
fn a_nearly_circular_target_gives_nearly_the_circular_optimum() {
    let circular = solve(als_to(
        "perigee_altitude_m = 200000.0\napogee_altitude_m = 200000.0",
        "c.toml",
    ));
    let near = solve(als_to(
        "perigee_altitude_m = 200000.0\napogee_altitude_m = 200010.0",
        "near.toml",
    ));
    let (mc, mn) = (circular.summary().m_f_kg, near.summary().m_f_kg);
    // 10 m of apogee is 5 m of semi-major axis: about 0.15 kg of propellant at 30 kg/km
    // (the 150 to 200 km optima's slope); 1 kg bounds it.
    println!("m_f circular {mc:.3} kg, 200 x 200.01 km {mn:.3} kg");
    assert!((mc - mn).abs() < 1.0, "{mc} vs {mn}");
    let el = flown_orbit(&near);
    assert!(
        (el.apogee_alt - 200_010.0).abs() < 1.5e-2 && (el.perigee_alt - 200_000.0).abs() < 1.5e-2,
        "flies to {} x {} m",
        el.perigee_alt,
        el.apogee_alt
    );
}

#[test]
fn the_insertion_options_put_the_end_where_they_say() {
    let orbit = "perigee_altitude_m = 148164.0\napogee_altitude_m = 277813.0";
    let optimal = solve(als_to(orbit, "optimal.toml"));
    let perigee = solve(als_to(
        &format!("{orbit}\ninsertion = \"perigee\""),
        "perigee.toml",
    ));
    let at_200 = solve(als_to(
        &format!("{orbit}\ninsertion = \"altitude\"\ninsertion_altitude_m = 200000.0"),
        "altitude.toml",
    ));
    let re = VehicleDef::als().planet.radius;
    let (mo, mp, ma) = (
        optimal.summary().m_f_kg,
        perigee.summary().m_f_kg,
        at_200.summary().m_f_kg,
    );
    println!(
        "m_f: optimal {mo:.2} kg (anomaly {:.3} deg), perigee {mp:.2} kg, at 200 km {ma:.2} kg \
        (anomaly {:.3} deg)",
        optimal.summary().insertion_anomaly_deg,
        at_200.summary().insertion_anomaly_deg
    );
    // The free insertion is the best of all insertions.
    assert!(mo >= mp - 1e-6 && mo >= ma - 1e-6, "{mo} {mp} {ma}");
    assert!(perigee.summary().insertion_anomaly_deg.abs() < 1e-9);
    assert!(perigee.last().gamma.abs() < 1e-9);
    assert!(((perigee.last().r - re) - 148_164.0).abs() < 1e-3);
    assert!(((at_200.last().r - re) - 200_000.0).abs() < 1e-3);
    assert!(at_200.last().gamma > 0.0, "inserts climbing");
    for r in [&perigee, &at_200] {
        let el = flown_orbit(r);
        assert!(
            (el.perigee_alt - 148_164.0).abs() < 1.5e-2
                && (el.apogee_alt - 277_813.0).abs() < 1.5e-2,
            "flies to {} x {} m",
            el.perigee_alt,
            el.apogee_alt
        );
    }
}

/// A stage handed over high and climbing inserts far above perigee: vehicle 140 of the
/// family's seed (one stage, handed over at 186 km and 6.2 km/s climbing at 13.6 deg, to
/// 213 x 1175 km). The flown guess inserts at perigee, and Newton from it finds no extremal or
/// a worse one; the free insertion is reached from the perigee solution raised up the orbit
/// (ocp::start). It is at least as good as every fixed insertion altitude, and it inserts
/// climbing, above perigee.
#[test]
fn a_stage_handed_over_high_and_climbing_finds_its_free_insertion() {
    let g = ascentmc::family::size(20261224, 140);
    let with = |extra: &str, name: &str| {
        let text = g.toml.replace("[target]\n", &format!("[target]\n{extra}"));
        VehicleDef::intern(VehicleDef::parse(&text, name).expect("a valid file"))
    };
    let free = solve(with("", "free.toml"));
    let mo = free.summary().m_f_kg;
    let el = free.problem.target();
    let re = free.problem.vehicle.def.planet.radius;
    for k in [0.0, 0.1, 0.15, 0.2, 0.3] {
        let h = el.perigee_alt + k * (el.apogee_alt - el.perigee_alt);
        let extra = if k == 0.0 {
            "insertion = \"perigee\"\n".to_string()
        } else {
            format!("insertion = \"altitude\"\ninsertion_altitude_m = {h}\n")
        };
        let fixed = Reference::solve(
            &Problem::of(with(&extra, "fixed.toml")),
            &SolveSettings::default(),
        );
        match fixed {
            Ok(r) => {
                let m = r.summary().m_f_kg;
                println!("inserting at {:.0} km: m_f {m:.1} kg", h / 1e3);
                assert!(mo >= m - 1e-6, "free {mo} kg below {m} kg at {h} m");
            }
            Err(e) => println!("inserting at {:.0} km: {e}", h / 1e3),
        }
    }
    println!(
        "free: m_f {mo:.1} kg at {:.1} km (anomaly {:.2} deg)",
        (free.last().r - re) / 1e3,
        free.summary().insertion_anomaly_deg
    );
    assert!(free.last().r - re > el.perigee_alt + 1e3 && free.last().gamma > 0.0);
}

#[test]
fn bad_insertions_are_refused_with_their_key() {
    let orbit = "perigee_altitude_m = 148164.0\napogee_altitude_m = 277813.0";
    let cases = [
        (
            format!("{orbit}\ninsertion = \"apogee_kick\""),
            "target.insertion",
            "unknown insertion",
        ),
        (
            format!("{orbit}\ninsertion = \"altitude\""),
            "target.insertion",
            "needs insertion_altitude_m",
        ),
        (
            format!("{orbit}\ninsertion = \"altitude\"\ninsertion_altitude_m = 300000.0"),
            "target.insertion_altitude_m",
            "is not on the target orbit",
        ),
        (
            format!("{orbit}\ninsertion_altitude_m = 200000.0"),
            "target.insertion_altitude_m",
            "belongs to insertion = \"altitude\"",
        ),
    ];
    for (target, key, why) in cases {
        let text = ALS_TOML.replace(
            "perigee_altitude_m = 148164.0\napogee_altitude_m = 277813.0",
            &target,
        );
        let e = VehicleDef::parse(&text, "v.toml").expect_err(&target);
        let msg = e.to_string();
        assert!(msg.contains(key) && msg.contains(why), "{target}: {msg}");
    }
}
