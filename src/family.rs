//! A seeded family of generated vehicles: random, physically consistent boosters over the
//! ranges a user's vehicle may span, each with its own target, to hold the chain (solve, gains,
//! closed loop, dispersions) to "any booster flies" rather than to the shipped examples.
//!
//! Vehicle `i` of seed `s` is drawn from (s, i) alone (`sampling::uniform`, counter-based), so
//! any member can be made again on its own. The draw:
//! - 1 to 3 stages; lift-off mass log-uniform in 5 t .. 3 000 t;
//! - stage 1's thrust-to-weight at the hand-over 1.15 .. 1.8 (sea level), upper stages' 0.5 ..
//!   1.5 in vacuum at ignition; vacuum Isp 260 .. 460 s (420 .. 460 s for one stage from the
//!   ground); structural fraction (inert over stage mass) 0.05 .. 0.15;
//! - target perigee 150 .. 600 km, eccentricity 0 .. 0.3 (a third exactly circular);
//! - the paper's atmosphere or US76; Appendix A's aerodynamics or a generic slender
//!   launcher's tables with an unstable C_M (`generic_aero_table`); gimbal limit 4 .. 10 deg;
//! - a one-stage vehicle is either a stage from the ground or an upper stage handed over
//!   high (50 .. 100 km, 2 .. 3.5 km/s).
//!
//! Sizing: the ideal delta-v D is split among the stages to maximise the payload (the stages'
//! exhaust velocities and structural fractions fixed), and each stage's propellant follows
//! from its share by the rocket equation. D is set so that the vehicle carries its drawn
//! margin (3 .. 15%) over the delta-v its optimum spends: `size` solves the optimum and
//! corrects D until the margin holds (a design procedure, as a launcher's payload is sized on
//! its optimal trajectory). Geometry, inertia, moment arms and exit areas follow from the
//! masses by stated rules (`Geometry`).

use crate::campaign::definition::sampling::uniform;
use crate::model::definition::VehicleDef;
use crate::ocp::feasibility;
use crate::ocp::start::StartError;
use crate::ocp::{Problem, Reference, SolveSettings};

/// Standard gravity \[m/s^2\] (Isp in seconds).
const G0: f64 = 9.80665;
/// Sea-level pressure of both atmospheres \[Pa\] (exit-area rule).
const P0: f64 = 101_325.0;
/// Earth (WGS-84 radius, mu).
const RE: f64 = 6_378_137.0;
const MU: f64 = 3.986004418e14;
/// Bulk density of a liquid launcher's stack \[kg/m^3\] (tank volume per lift-off mass).
const BULK_DENSITY: f64 = 700.0;

/// The drawn parameters of one vehicle (before sizing).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Draw {
    pub seed: u64,
    pub index: u64,
    pub stages: usize,
    pub lift_off_kg: f64,
    /// Stage 1's thrust-to-weight at the hand-over, then each upper stage's in vacuum.
    pub thrust_to_weight: Vec<f64>,
    pub isp_s: Vec<f64>,
    pub structural_fraction: Vec<f64>,
    /// Engines per stage.
    pub engines: Vec<u32>,
    pub margin: f64,
    pub perigee_km: f64,
    pub eccentricity: f64,
    pub us76: bool,
    pub table_aero: bool,
    pub gimbal_limit_deg: f64,
    /// A one-stage vehicle handed over high (an upper stage).
    pub upper_stage_alone: bool,
    /// Hand-over altitude \[m\], speed \[m/s\], flight-path angle \[deg\].
    pub hand_over: [f64; 3],
    /// Whether the file leaves the hand-over flight-path angle to the optimum
    /// (`flight_path_deg = "optimal"`; `hand_over[2]` is then not written).
    pub optimal_flight_path: bool,
    /// Length over diameter of the stack.
    pub fineness: f64,
    /// Share of stage 1's vacuum thrust lost to back-pressure at sea level.
    pub back_pressure_share: f64,
    /// Generic aerodynamics: normal-force slope \[1/rad\], centre-of-pressure margin (ahead of
    /// the centre of mass, in lengths) and a factor on the zero-lift drag.
    pub aero: [f64; 3],
}

/// A sized vehicle: its draw, its file's text and what the sizing found.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Generated {
    pub name: String,
    pub draw: Draw,
    /// The ideal delta-v the sizing settled on \[m/s\].
    pub ideal_dv: f64,
    pub payload_kg: f64,
    /// The vehicle file.
    pub toml: String,
    /// The margin over the optimum's delta-v as sized (None where no optimum was found).
    pub sized_margin: Option<f64>,
}

/// A uniform in [lo, hi) from parameter `param` of vehicle `index`.
fn draw(seed: u64, index: u64, param: u64, attempt: u64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * uniform(seed, index, param, attempt)
}

/// Vehicle `index` of `seed`, drawn (`attempt` counts redraws of a design that cannot carry
/// any payload).
pub fn draw_vehicle(seed: u64, index: u64, attempt: u64) -> Draw {
    let u = |param: u64, lo: f64, hi: f64| draw(seed, index, param, attempt, lo, hi);
    let pick = u(0, 0.0, 1.0);
    let stages = if pick < 0.15 {
        1
    } else if pick < 0.6 {
        2
    } else {
        3
    };
    let upper_stage_alone = stages == 1 && u(1, 0.0, 1.0) < 0.5;
    let lift_off_kg = (u(2, (5e3f64).ln(), (3e6f64).ln())).exp();
    let mut thrust_to_weight = Vec::new();
    let mut isp_s = Vec::new();
    let mut structural_fraction = Vec::new();
    let mut engines = Vec::new();
    for k in 0..stages as u64 {
        let p = 10 + 10 * k;
        let first_from_ground = k == 0 && !upper_stage_alone;
        thrust_to_weight.push(if first_from_ground {
            u(p, 1.15, 1.8)
        } else {
            u(p, 0.5, 1.5)
        });
        isp_s.push(if stages == 1 && !upper_stage_alone {
            u(p + 1, 420.0, 460.0)
        } else {
            u(p + 1, 260.0, 460.0)
        });
        structural_fraction.push(if stages == 1 && !upper_stage_alone {
            u(p + 2, 0.05, 0.08)
        } else {
            u(p + 2, 0.05, 0.15)
        });
        let choices: &[u32] = if first_from_ground {
            &[1, 2, 3, 4, 5, 7, 9]
        } else {
            &[1, 1, 2]
        };
        let c = (u(p + 3, 0.0, choices.len() as f64) as usize).min(choices.len() - 1);
        engines.push(choices[c]);
    }
    let circular = u(3, 0.0, 1.0) < 1.0 / 3.0;
    let hand_over = if upper_stage_alone {
        // An upper stage is lit fast enough to hold its height: thrust plus the relief of
        // its speed at least 1.1 g (V >= sqrt(r (1.1 g - a_T))), and higher the faster it is
        // (50 km plus 25 km per km/s beyond 2 km/s), out of the dense atmosphere.
        let r = RE + 100e3;
        let g = MU / (r * r);
        let hold = (r * (1.1 * g - thrust_to_weight[0] * G0).max(0.0)).sqrt();
        let v = u(5, hold.max(2000.0), hold.max(2000.0) + 1500.0);
        let h_lo = 50e3 + 25.0 * (v - 2000.0);
        [u(4, h_lo, h_lo + 50e3), v, u(6, 5.0, 25.0)]
    } else {
        [u(4, 100.0, 1500.0), u(5, 40.0, 120.0), u(6, 80.0, 88.0)]
    };
    Draw {
        seed,
        index,
        stages,
        lift_off_kg,
        thrust_to_weight,
        isp_s,
        structural_fraction,
        engines,
        margin: u(7, 0.03, 0.15),
        perigee_km: u(8, 150.0, 600.0),
        eccentricity: if circular { 0.0 } else { u(9, 0.0, 0.3) },
        us76: u(40, 0.0, 1.0) < 0.5,
        table_aero: u(41, 0.0, 1.0) < 0.5,
        gimbal_limit_deg: (u(42, 4.0, 10.0) * 2.0).round() / 2.0,
        upper_stage_alone,
        hand_over,
        optimal_flight_path: u(48, 0.0, 1.0) < 0.5,
        fineness: u(43, 6.0, 16.0),
        back_pressure_share: u(44, 0.06, 0.12),
        aero: [u(45, 2.0, 3.0), u(46, 0.05, 0.2), u(47, 0.8, 1.2)],
    }
}

/// The stage masses of a draw at ideal delta-v `dv` split by shares `w` (summing to 1):
/// for each stage (ignition mass, propellant, inert mass), and the payload. None where the
/// inert masses leave nothing to carry.
fn stack(d: &Draw, dv: f64, w: &[f64]) -> Option<(Vec<[f64; 3]>, f64)> {
    let mut m = d.lift_off_kg;
    let mut out = Vec::new();
    for (k, share) in w.iter().enumerate().take(d.stages) {
        let c = d.isp_s[k] * G0;
        let ratio = (share * dv / c).exp();
        let propellant = m * (1.0 - 1.0 / ratio);
        let s = d.structural_fraction[k];
        let inert = s / (1.0 - s) * propellant;
        out.push([m, propellant, inert]);
        m = m - propellant - inert;
        if m <= 0.0 {
            return None;
        }
    }
    Some((out, m))
}

/// The split of `dv` among the stages that carries the most payload (a grid over the shares;
/// at least 10% each, the last at least the margin and 10% more).
fn best_split(d: &Draw, dv: f64) -> Option<(Vec<f64>, Vec<[f64; 3]>, f64)> {
    let n = d.stages;
    let grid: Vec<f64> = (0..=40).map(|i| 0.1 + 0.8 * i as f64 / 40.0).collect();
    let mut best: Option<(Vec<f64>, Vec<[f64; 3]>, f64)> = None;
    // The margin is the last stage's unburnt delta-v: it gets at least the margin and 10% of
    // D beyond it, so that it has a burn of its own to fly.
    let last_min = d.margin + 0.1;
    let mut consider = |w: Vec<f64>| {
        if w[n - 1] < last_min {
            return;
        }
        if let Some((st, pay)) = stack(d, dv, &w) {
            if best.as_ref().is_none_or(|b| pay > b.2) {
                best = Some((w, st, pay));
            }
        }
    };
    match n {
        1 => consider(vec![1.0]),
        2 => grid.iter().for_each(|&a| consider(vec![a, 1.0 - a])),
        _ => {
            for &a in &grid {
                for &b in &grid {
                    if a + b <= 0.9 {
                        consider(vec![a, b, 1.0 - a - b]);
                    }
                }
            }
        }
    }
    best
}

/// The delta-v from the hand-over to the target's energy, plus a first estimate of the
/// gravity and drag losses (1.5 km/s at a thrust-to-weight of 1.5 from the ground, growing as
/// it falls; 0.3 km/s plus the loss of a weak stage for a high hand-over). Only the sizing's
/// first try: `size` then measures the optimum's own.
fn first_dv_estimate(d: &Draw) -> f64 {
    let r0 = RE + d.hand_over[0];
    let (a, _) = target_orbit(d);
    let need = (2.0 * (-MU / (2.0 * a) + MU / r0)).sqrt() - d.hand_over[1];
    let losses = if d.upper_stage_alone {
        300.0 + 400.0 / d.thrust_to_weight[0]
    } else {
        1500.0 * 1.5 / d.thrust_to_weight[0]
    };
    need + losses
}

/// Target semi-major axis \[m\] and eccentricity.
fn target_orbit(d: &Draw) -> (f64, f64) {
    let rp = RE + d.perigee_km * 1e3;
    let a = rp / (1.0 - d.eccentricity);
    (a, d.eccentricity)
}

/// The file of draw `d` sized at ideal delta-v `dv`, with its payload; None where no split
/// leaves a payload of at least 0.2% of the lift-off mass.
pub fn vehicle_file(d: &Draw, dv: f64) -> Option<(String, f64)> {
    let (_, stages, payload) = best_split(d, dv)?;
    if payload < 0.002 * d.lift_off_kg {
        return None;
    }
    Some((file_text(d, &stages, payload), payload))
}

/// A number as the file writes it: its shortest exact form (the file reads back the same f64).
fn n(x: f64) -> String {
    format!("{x:?}")
}

/// Geometry rules, from the lift-off mass: diameter from the stack's volume at
/// `BULK_DENSITY` and the drawn fineness; each stage's stack length shrinks with its mass to
/// the power 0.6 (upper stages keep the diameter; a fairing tops them); Iyy = L^2/12 (0.8 m +
/// 0.2 m_burnout), a uniform rod's with a fifth held at the burnout mass (engines and tanks);
/// moment arm 0.4 L.
struct Geometry {
    diameter: f64,
    length: f64,
}

impl Geometry {
    fn of(d: &Draw) -> Self {
        let f = d.fineness;
        let diameter = (4.0 * d.lift_off_kg / (BULK_DENSITY * std::f64::consts::PI * f)).cbrt();
        Geometry {
            diameter,
            length: f * diameter,
        }
    }
    fn stage_length(&self, d: &Draw, ignition_kg: f64) -> f64 {
        (self.length * (ignition_kg / d.lift_off_kg).powf(0.6)).max(2.0 * self.diameter)
    }
}

fn file_text(d: &Draw, stages: &[[f64; 3]], payload: f64) -> String {
    let g = Geometry::of(d);
    let (a, e) = target_orbit(d);
    let hp = d.perigee_km * 1e3;
    let ha = a * (1.0 + e) - RE;
    let area = std::f64::consts::PI * g.diameter * g.diameter / 4.0;
    let m_t = d.lift_off_kg;
    let mut s = String::new();
    let name = format!("gen_{}_{:03}", d.seed, d.index);
    s += &format!(
        "# Generated by ascentmc's vehicle family (src/family.rs): seed {}, vehicle {}.\n\
        name = \"{name}\"\n\
        description = \"generated {}-stage vehicle, {:.1} t at lift-off, payload {:.1} t\"\n\
        source = \"ascentmc family generator (seed {}, index {})\"\n\n",
        d.seed,
        d.index,
        d.stages,
        d.lift_off_kg / 1e3,
        payload / 1e3,
        d.seed,
        d.index
    );
    s += &format!("[planet]\nradius_m = {}\nmu_m3ps2 = {}\n\n", n(RE), n(MU));
    s += &format!(
        "[atmosphere]\nmodel = \"{}\"\n\n",
        if d.us76 { "us1976" } else { "paper" }
    );
    if d.table_aero {
        s += &generic_aero_table(d.aero);
    } else {
        s += "[aerodynamics]\nmodel = \"appendix_a\"\n\n";
    }
    // The hand-over mass: the lift-off mass less what a vertical rise to the hand-over speed
    // burns (t = V / (g (T/W - 1))) from the ground; the full mass for a high hand-over.
    let mdot0 = d.thrust_to_weight[0] * d.lift_off_kg * G0 / (d.isp_s[0] * G0);
    let rise_s = if d.upper_stage_alone {
        0.0
    } else {
        d.hand_over[1] / (G0 * (d.thrust_to_weight[0] - 1.0))
    };
    let hand_over_mass = d.lift_off_kg - (mdot0 * rise_s).min(0.5 * stages[0][1]);
    s += &format!(
        "[initial]\naltitude_m = {}\nspeed_mps = {}\nflight_path_deg = {}\nmass_kg = {}\n\n",
        n(d.hand_over[0]),
        n(d.hand_over[1]),
        if d.optimal_flight_path {
            "\"optimal\"".to_string()
        } else {
            n(d.hand_over[2])
        },
        n(hand_over_mass)
    );
    s += &format!(
        "[target]\nperigee_altitude_m = {}\napogee_altitude_m = {}\n\n",
        n(hp),
        n(if e == 0.0 { hp } else { ha })
    );
    s += &format!(
        "[guidance]\ngimbal_limit_deg = {}\nnormalising_mass_kg = {}\n\n",
        n(d.gimbal_limit_deg),
        n(m_t)
    );
    let mut prev_burnout: Option<(f64, f64)> = None;
    for (k, st) in stages.iter().enumerate() {
        let [m_ign, prop, inert] = *st;
        // Ignition mass exactly as the file's check computes it.
        let m_ign = prev_burnout.map(|(b, dr)| b - dr).unwrap_or(m_ign);
        let burnout = m_ign - prop;
        let c = d.isp_s[k] * G0;
        let ne = d.engines[k] as f64;
        let (tvac, exit_area) = if k == 0 && !d.upper_stage_alone {
            let t_sl = d.thrust_to_weight[0] * hand_over_mass * G0;
            let tvac = t_sl / (1.0 - d.back_pressure_share);
            (tvac, d.back_pressure_share * tvac / (ne * P0))
        } else {
            // A vacuum engine: an exit area whose sea-level back-pressure would be 60% of its
            // thrust (a large expansion ratio; it never lights low).
            let tvac = d.thrust_to_weight[k] * m_ign * G0;
            (tvac, 0.6 * tvac / (ne * P0))
        };
        let len = g.stage_length(d, m_ign);
        let last = k + 1 == stages.len();
        let bo_stack = if last { inert + payload } else { burnout };
        let iyy_a = 0.8 * m_t * len * len / 12.0;
        let iyy_b = 0.2 * bo_stack * len * len / 12.0;
        s += &format!(
            "[[stage]]\nengines = {}\nvacuum_thrust_per_engine_n = {}\nexhaust_velocity_mps = {}\n\
            nozzle_exit_area_per_engine_m2 = {}\nignition_mass_kg = {}\n",
            d.engines[k],
            n(tvac / ne),
            n(c),
            n(exit_area),
            n(m_ign)
        );
        if last {
            s += &format!("burnout_mass_kg = {}\n", n(inert + payload));
        } else {
            s += &format!(
                "burnout_mass_kg = {}\ndropped_mass_kg = {}\n",
                n(burnout),
                n(inert)
            );
            prev_burnout = Some((burnout, inert));
        }
        s += &format!(
            "thrust_moment_arm_m = {}\nreference_area_m2 = {}\nreference_length_m = {}\n\
            drag_factor = 1.0\npitch_inertia = {{ model = \"linear\", a_kgm2 = {}, b_kgm2 = {} }}\n\n",
            n(0.4 * len),
            n(area),
            n(len),
            n(iyy_a),
            n(iyy_b)
        );
    }
    s
}

/// The aerodynamics of a generic slender launcher as a Mach x alpha table, from a normal-force
/// slope CN_alpha \[1/rad\], the centre of pressure's margin ahead of the centre of mass (in
/// reference lengths: C_M = CN x margin, positive nose-up, so unstable) and a factor on the
/// zero-lift drag: C_N = CN_alpha sin(alpha) cos(alpha) (slender-body theory, with Mach's
/// supersonic rise of 15% to Mach 3), C_A = C_D0(Mach) (0.30 subsonic, 0.55 at the transonic
/// peak, 0.25 hypersonic), C_L = C_N cos(alpha) - C_A sin(alpha), C_D = C_N sin(alpha) +
/// C_A cos(alpha). A clamp below 100 Pa lets the thin upper atmosphere leave the box.
pub fn generic_aero_table(p: [f64; 3]) -> String {
    let [cn_alpha, margin, cd_factor] = p;
    let mach = [
        0.0, 0.4, 0.8, 0.95, 1.05, 1.2, 1.5, 2.0, 3.0, 5.0, 8.0, 15.0, 40.0,
    ];
    let cd0 = |m: f64| -> f64 {
        let base = if m <= 0.8 {
            0.30
        } else if m <= 1.05 {
            0.30 + 0.25 * (m - 0.8) / 0.25
        } else if m <= 1.2 {
            0.55
        } else if m <= 5.0 {
            0.55 - 0.30 * (m - 1.2) / 3.8
        } else {
            0.25
        };
        base * cd_factor
    };
    let alpha: Vec<f64> = (-6..=6).map(|i| 5.0 * i as f64).collect();
    let rows = |f: &dyn Fn(f64, f64) -> f64| -> String {
        mach.iter()
            .map(|&m| {
                let r: Vec<String> = alpha.iter().map(|&a| n(f(m, a.to_radians()))).collect();
                format!("  [{}],\n", r.join(", "))
            })
            .collect()
    };
    let cn = move |m: f64, a: f64| {
        let rise = 1.0 + 0.15 * ((m - 1.0).clamp(0.0, 2.0) / 2.0);
        cn_alpha * rise * a.sin() * a.cos()
    };
    let cl = |m: f64, a: f64| cn(m, a) * a.cos() - cd0(m) * a.sin();
    let cd = |m: f64, a: f64| cn(m, a) * a.sin() + cd0(m) * a.cos();
    let cm = |m: f64, a: f64| cn(m, a) * margin;
    let list = |v: &[f64]| v.iter().map(|x| n(*x)).collect::<Vec<_>>().join(", ");
    format!(
        "[aerodynamics]\nmodel = \"table\"\nclamp_below_qbar_pa = 100.0\nmach = [{}]\nalpha_deg = [{}]\n\
        cl = [\n{}]\ncd = [\n{}]\ncm = [\n{}]\n\n",
        list(&mach),
        list(&alpha),
        rows(&cl),
        rows(&cd),
        rows(&cm)
    )
}

/// Most sizing solves per vehicle.
const SIZING_SOLVES: usize = 5;
/// Most redraws of a design that cannot carry a payload.
const REDRAWS: u64 = 8;

/// Vehicle `index` of `seed`, drawn and sized: D corrected until the file's ideal delta-v is
/// (1 + margin) times what its optimum spends (within a tenth of the margin), by fixed-point
/// steps. A draw that cannot carry any payload to its orbit (its stages' Isp and structure
/// fall short of what the optimum needs) is not a vehicle anyone would build: it is drawn
/// again (the next `attempt`, so the family stays a function of the seed).
/// Where no optimum is found, the last file is returned with `sized_margin` None.
pub fn size(seed: u64, index: u64) -> Generated {
    let mut last = None;
    for attempt in 0..REDRAWS {
        match size_draw(seed, index, draw_vehicle(seed, index, attempt)) {
            Ok(g) => return g,
            Err(g) => last = g.map(|b| *b).or(last),
        }
    }
    // No draw of this vehicle carries a payload to its orbit: the last one that made a file,
    // to be refused for its propellant, saying so; else a file at the largest delta-v that
    // leaves a payload.
    last.unwrap_or_else(|| {
        let d = draw_vehicle(seed, index, REDRAWS);
        let mut dv = first_dv_estimate(&d);
        while vehicle_file(&d, dv).is_none() && dv > 1000.0 {
            dv *= 0.95;
        }
        let f = vehicle_file(&d, dv).unwrap_or_default();
        Generated {
            name: format!("gen_{seed}_{index:03}"),
            draw: d,
            ideal_dv: dv,
            payload_kg: f.1,
            toml: f.0,
            sized_margin: None,
        }
    })
}

/// Size one draw. Err where the design cannot carry a payload at the delta-v its optimum
/// needs (a physically inconsistent design: the caller draws again), with the file it made if
/// any.
fn size_draw(seed: u64, index: u64, d: Draw) -> Result<Generated, Option<Box<Generated>>> {
    // Sized at the drawn flight-path angle: an optimal one only adds margin.
    let given = Draw {
        optimal_flight_path: false,
        ..d.clone()
    };
    let mut dv = first_dv_estimate(&d) * (1.0 + d.margin);
    let Some(mut file) = vehicle_file(&given, dv) else {
        return Err(None);
    };
    let name = format!("gen_{seed}_{index:03}");
    let mut sized_margin = None;
    let mut infeasible = false;
    for _ in 0..SIZING_SOLVES {
        let Ok(def) = VehicleDef::parse(&file.0, &format!("{name}.toml")) else {
            break;
        };
        let p = Problem::of(VehicleDef::intern(def));
        let m_f = match Reference::solve(&p, &SolveSettings::default()) {
            Ok(r) => r.summary().m_f_kg,
            // An optimum that burns past the last stage's burnout: its m_f says how much more
            // delta-v the file needs.
            Err(StartError::Propellant { m_f, .. }) if m_f > 0.0 => m_f,
            // No optimum, and the best flown steering burns past burnout: its m_f bounds what
            // the file lacks (the optimum would spend no more).
            Err(StartError::GuessPropellant { guess_m_f, .. }) if guess_m_f > 0.0 => guess_m_f,
            // No optimum: the vehicle stays as drawn, to be refused with its reason.
            Err(_) => break,
        };
        // The delta-v the optimum spends, and the file's, from the hand-over mass.
        let spent = feasibility::ideal_dv_to(&p, m_f);
        let ideal = feasibility::budget(&p).ideal_dv.unwrap_or(dv);
        let margin = ideal / spent - 1.0;
        sized_margin = Some(margin);
        if (margin - d.margin).abs() <= 0.1 * d.margin {
            break;
        }
        // The file's ideal delta-v counts from the hand-over mass, D from lift-off: scale D
        // by the ratio the file needs.
        let next = dv * spent * (1.0 + d.margin) / ideal;
        match vehicle_file(&given, next) {
            Some(f) => {
                dv = next;
                file = f;
                sized_margin = None;
            }
            None => {
                infeasible = margin < 0.0;
                break;
            }
        }
    }
    if d.optimal_flight_path {
        file = vehicle_file(&d, dv).unwrap_or(file);
    }
    let g = Generated {
        name,
        draw: d,
        ideal_dv: dv,
        payload_kg: file.1,
        toml: file.0,
        sized_margin,
    };
    if infeasible {
        Err(Some(Box::new(g)))
    } else {
        Ok(g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_draw_is_made_again_from_its_seed_and_index_alone() {
        let a = draw_vehicle(7, 3, 0);
        let b = draw_vehicle(7, 3, 0);
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
        assert_ne!(
            format!("{a:?}"),
            format!("{:?}", draw_vehicle(7, 4, 0)),
            "another index, another vehicle"
        );
    }

    #[test]
    fn draws_stay_in_their_ranges_and_files_read_back() {
        let mut circular = 0;
        for i in 0..300 {
            let d = draw_vehicle(11, i, 0);
            assert!((5e3..=3e6).contains(&d.lift_off_kg));
            assert!((1..=3).contains(&d.stages));
            assert!((150.0..=600.0).contains(&d.perigee_km));
            assert!((0.0..=0.3).contains(&d.eccentricity));
            assert!((4.0..=10.0).contains(&d.gimbal_limit_deg));
            for k in 0..d.stages {
                assert!((260.0..=460.0).contains(&d.isp_s[k]));
                assert!((0.05..=0.15).contains(&d.structural_fraction[k]));
                let tw = d.thrust_to_weight[k];
                if k == 0 && !d.upper_stage_alone {
                    assert!((1.15..=1.8).contains(&tw));
                } else {
                    assert!((0.5..=1.5).contains(&tw));
                }
            }
            circular += (d.eccentricity == 0.0) as usize;
            if let Some((text, payload)) = vehicle_file(&d, first_dv_estimate(&d)) {
                assert!(payload > 0.0);
                let def = VehicleDef::parse(&text, "gen.toml")
                    .unwrap_or_else(|e| panic!("vehicle {i}: {e}\n{text}"));
                assert_eq!(def.stages.len(), d.stages);
            }
        }
        // A third exactly circular: 100 expected, binomial sigma 8.
        assert!((70..=130).contains(&circular), "{circular} circular of 300");
    }

    #[test]
    fn the_best_split_carries_more_than_an_even_one() {
        let d = draw_vehicle(5, 1, 0);
        let dv = 9000.0;
        let even = vec![1.0 / d.stages as f64; d.stages];
        let (_, _, best) = best_split(&d, dv).expect("a split carries a payload");
        if let Some((_, p_even)) = stack(&d, dv, &even) {
            assert!(best >= p_even, "{best} vs {p_even}");
        }
    }
}
