//! The hand-over flight-path angle chosen by the optimum (`initial.flight_path_deg =
//! "optimal"`, docs/vehicle.md). With gamma(t0) free, the transversality condition at t0
//! (eq. 3.6d applied to a free initial state) is lambda_gamma(t0) = 0. H_alpha = 0 then reads
//! lambda_V (T sin alpha + D_alpha) = 0, so alpha(t0) = 0 where the drag is even in alpha: the
//! optimum starts at zero angle of attack, the state the closed loop starts from
//! (theta0 = gamma0, docs/model.md R8).
//!
//! 1. Stand-in angles: the flown first guess (guess.rs) from each angle of
//!    `STAND_IN_GRID_DEG` (then `STAND_IN_REFINED_DEG`); those that reach the orbit, the most
//!    final mass first.
//! 2. The reference at a stand-in, solved as for a given angle (start.rs): Newton from the
//!    flown guess at the best two, then the whole automatic start at each in turn.
//! 3. Continuation from that optimum (gamma(t0) given, lambda_gamma(t0) = l) to the free one:
//!    gamma(t0) an unknown, lambda_gamma(t0) held at (1 - s) l for s from 0 to 1. At s = 0
//!    the given optimum solves the system exactly, so the path starts on a solution.
//!
//! The chosen angle is written into a copy of the vehicle (`FlightPath::Chosen`), which every
//! later solve, schedule and flight uses as a given angle; its reference is solved from the
//! optimum found here (`seed`).

use super::newton::{Deadline, NewtonSettings};
use super::problem::Problem;
use super::reference::Reference;
use super::shooting::Layout;
use super::start::{self, SolveSettings, StartError};
use crate::model::definition::FlightPath;
use crate::model::VehicleDef;
use nalgebra::DVector;
use std::sync::Mutex;

/// The flight-path angles whose flown first guesses pick the stand-in \[deg\]: from near
/// vertical to near horizontal, 20 deg apart, so that a lift-off and a high, fast upper stage
/// alike have a neighbour of their optimum (the continuation covers the rest: the shipped
/// vehicles' optima lie 4 to 21 deg from their stand-ins).
pub const STAND_IN_GRID_DEG: [f64; 5] = [85.0, 65.0, 45.0, 25.0, 5.0];

/// Where no angle of the grid flies its first guess to the orbit, the angles halfway between
/// its neighbours (and between 85 deg and the vertical) \[deg\]: a slow hand-over's first
/// guess may fly only within a few degrees of the vertical.
pub const STAND_IN_REFINED_DEG: [f64; 5] = [87.5, 75.0, 55.0, 35.0, 15.0];

/// The vehicle `def` with its hand-over flight-path angle chosen by the optimum where the file
/// asks for it (`FlightPath::Optimal`); any other vehicle as it is. One choice per vehicle
/// per process.
pub fn choose(def: &'static VehicleDef) -> Result<&'static VehicleDef, StartError> {
    choose_with(def, &SolveSettings::default())
}

/// `choose`, its refusal naming the vehicle and its file (as the commands and campaign specs
/// report it).
pub fn choose_named(def: &'static VehicleDef) -> Result<&'static VehicleDef, String> {
    choose(def).map_err(|e| {
        format!(
            "choosing the hand-over flight-path angle of {} ({}): {e}",
            def.name, def.file
        )
    })
}

/// `choose` with the solves' settings (their time limit bounds the whole choice).
pub fn choose_with(
    def: &'static VehicleDef,
    settings: &SolveSettings,
) -> Result<&'static VehicleDef, StartError> {
    if !def.initial.flight_path.is_unchosen() {
        return Ok(def);
    }
    static CHOSEN: Mutex<Vec<(String, &'static VehicleDef)>> = Mutex::new(Vec::new());
    let key = def.hash();
    let kept = |k: &str| {
        let chosen = CHOSEN.lock().unwrap_or_else(|e| e.into_inner());
        chosen.iter().find(|(h, _)| h == k).map(|(_, d)| *d)
    };
    if let Some(d) = kept(&key) {
        return Ok(d);
    }
    let (gamma, layout, x) = optimal_flight_path(def, settings)?;
    let mut chosen = def.clone();
    chosen.initial.flight_path_deg = gamma.to_degrees();
    chosen.initial.flight_path = FlightPath::Chosen;
    let d = VehicleDef::intern(chosen);
    SEEDS.lock().unwrap_or_else(|e| e.into_inner()).push((
        Problem::of(d),
        grid(settings),
        layout,
        x,
    ));
    CHOSEN
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .push((key, d));
    Ok(d)
}

/// How many stand-ins get the automatic start's first attempt alone before the whole start:
/// the two whose flown guesses carry the most mass.
const FIRST_ATTEMPTS: usize = 2;

/// The optimum of each chosen vehicle's problem, in the unknowns of a given angle
/// (lambda_gamma(t0) in x[2], where it is 0): its reference is solved from it (`seed`), not
/// from scratch, which may find another extremal of the same problem.
#[allow(clippy::type_complexity)]
static SEEDS: Mutex<Vec<(Problem, [f64; 3], Layout, DVector<f64>)>> = Mutex::new(Vec::new());

/// The arcs and step of a solve's settings (a seed serves a solve with the same).
fn grid(s: &SolveSettings) -> [f64; 3] {
    [s.n1 as f64, s.n2 as f64, s.dt]
}

/// The optimum the choice found for `problem` with these settings' arcs and step, where
/// `problem` is a chosen vehicle's own.
pub(crate) fn seed(problem: &Problem, settings: &SolveSettings) -> Option<(Layout, DVector<f64>)> {
    if problem.vehicle.def.initial.flight_path != FlightPath::Chosen {
        return None;
    }
    let seeds = SEEDS.lock().unwrap_or_else(|e| e.into_inner());
    seeds
        .iter()
        .find(|(p, g, _, _)| p == problem && *g == grid(settings))
        .map(|(_, _, l, x)| (l.clone(), x.clone()))
}

/// The problem of `def` handed over at flight-path angle `gamma` \[rad\].
fn at_angle(def: &'static VehicleDef, gamma: f64) -> Problem {
    let mut p = Problem::of(def);
    p.start.gamma = gamma;
    p
}

/// The optimum's hand-over flight-path angle \[rad\] of `def` (steps 1-3 of the module doc),
/// with the optimum in the unknowns of that angle given.
pub fn optimal_flight_path(
    def: &'static VehicleDef,
    settings: &SolveSettings,
) -> Result<(f64, Layout, DVector<f64>), StartError> {
    let stand_ins = stand_ins(def);
    if stand_ins.is_empty() {
        return Err(StartError::Guess {
            diagnosis: super::feasibility::diagnosis(&at_angle(def, 45f64.to_radians())),
        });
    }
    let deadline = Deadline::after(settings.time_limit_s);
    let mut last_error = None;
    // The first attempt at the two stand-ins with the most mass (the optimum's angle lies
    // nearest them, and a start near it converges at once); then the whole automatic start,
    // continuation included, at each in turn.
    let quick = stand_ins
        .iter()
        .take(FIRST_ATTEMPTS)
        .map(|g| (*g, true))
        .chain(stand_ins.iter().map(|g| (*g, false)));
    for (gamma_s, first_only) in quick {
        let given = at_angle(def, gamma_s);
        let solved = if first_only {
            match Reference::first_attempt(&given, settings) {
                Some(r) => Ok(r),
                None => continue,
            }
        } else {
            Reference::solve_extremal(&given, settings)
        };
        let r = match solved {
            Ok(r) => r,
            Err(e) => {
                last_error = Some(e);
                continue;
            }
        };
        let newton = NewtonSettings {
            deadline: Some(deadline),
            ..settings.newton
        };
        match free_from(&r, gamma_s, &newton) {
            Ok(mut x) => {
                let gamma = x[2];
                x[2] = 0.0;
                return Ok((gamma, r.shooting.layout.clone(), x));
            }
            Err(e) => last_error = Some(e),
        }
    }
    Err(last_error.expect("at least one stand-in was tried"))
}

/// The grid's angles whose flown first guess reaches the orbit, the most final mass first:
/// first from the guess's first grid of steering laws (`guess::first_grid_flight`, cheap),
/// then from all of them (`guess::best_flight`), then the same on the refined grid.
fn stand_ins(def: &'static VehicleDef) -> Vec<f64> {
    use super::guess::{best_flight, first_grid_flight};
    for grid in [&STAND_IN_GRID_DEG, &STAND_IN_REFINED_DEG] {
        for fly in [first_grid_flight, best_flight] {
            let flown = flying(def, grid, fly);
            if !flown.is_empty() {
                return flown;
            }
        }
    }
    vec![]
}

/// The angles of `grid` \[deg\] whose first guess (flown by `fly`) reaches the orbit \[rad\],
/// the most final mass first.
fn flying(
    def: &'static VehicleDef,
    grid: &[f64],
    fly: fn(&Problem, f64) -> Option<super::guess::Flight>,
) -> Vec<f64> {
    use rayon::prelude::*;
    let mut flown: Vec<(f64, f64)> = grid
        .par_iter()
        .filter_map(|g| {
            let gamma = g.to_radians();
            let fl = fly(&at_angle(def, gamma), start::GUESS_DT)?;
            Some((gamma, fl.z.last()?[3]))
        })
        .collect();
    // Stable: of equal masses, the grid's order.
    flown.sort_by(|a, b| b.1.total_cmp(&a.1));
    flown.into_iter().map(|(g, _)| g).collect()
}

/// From the optimum `r` at the given angle `gamma_s` to the free one (step 3), in the free
/// unknowns (gamma(t0) in x[2]).
fn free_from(
    r: &Reference,
    gamma_s: f64,
    newton: &NewtonSettings,
) -> Result<DVector<f64>, StartError> {
    let l = r.x[2];
    let mut x = r.x.clone();
    x[2] = gamma_s;
    let held = |s: f64| {
        let mut p = r.problem;
        p.start.free_gamma = Some((1.0 - s) * l);
        p
    };
    let x = start::continuation(
        1.0,
        newton,
        &r.shooting.layout,
        x,
        held,
        |_, _| {},
        |s| {
            format!("choice of the hand-over flight-path angle (lambda_gamma(t0) at {:.4} of the way to 0)", s)
        },
    )?;
    let gamma = x[2];
    if !gamma.is_finite() || gamma.abs() > std::f64::consts::FRAC_PI_2 {
        return Err(StartError::Shooting {
            stage: "choice of the hand-over flight-path angle".into(),
            why: format!(
                "the optimum's angle is {} deg, beyond the vertical: the hand-over is too slow \
                for any flight-path angle to be optimal; give flight_path_deg",
                crate::output::human((gamma.to_degrees() * 100.0).round() / 100.0)
            ),
            history: vec![],
        });
    }
    Ok(x)
}
