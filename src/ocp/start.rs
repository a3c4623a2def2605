//! The automatic start: from nothing but the problem to a converged multiple-shooting
//! solution, with no one's answer as a seed.
//!
//! 1. A flown guess (src/ocp/guess.rs): a constant-alpha stage 1 and a linear-tangent
//!    stage 2 fitted to the target orbit, and costates integrated backward along it.
//! 2. Damped Newton on the multiple-shooting system from that seed.
//! 3. If Newton fails on the full problem, continuation in the aerodynamic scale k: the same
//!    seed on the problem with C_L, C_D, C_M scaled by k (k = 0 is a vacuum problem), then k
//!    raised to 1, each step warm-started from the last (step halved on failure).
//! 4. If that fails too and the insertion is free on an eccentric orbit: the problem inserting
//!    at perigee, the insertion altitude raised up the orbit while the final mass grows, and
//!    the free problem from the best of those (`by_insertion_altitude`).

use super::newton::{self, NewtonSettings};
use super::problem::Problem;
use super::shooting::{Layout, Shooting};
use nalgebra::DVector;

/// Record of the automatic start, for the summary and for errors.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct StartLog {
    /// The flown guess's steering law and final mass \[kg\].
    pub guess_law: Option<super::guess::GuessLaw>,
    pub guess_m_f_kg: f64,
    /// |F| at every Newton iteration of the first solve.
    pub residual_history: Vec<f64>,
    /// (aerodynamic scale, Newton iterations) of each continuation step, if any were needed.
    pub continuation_steps: Vec<(f64, usize)>,
}

/// Build a shooting system with `n1` arcs in every stage that separates and `n2` in the last
/// at step `dt` for problem `p` and a normalised final time guess.
pub fn system(p: &Problem, tf: f64, n1: usize, n2: usize, dt: f64) -> Shooting {
    let ts = p.scales().time();
    let fixed = p.stage_durations();
    let mut per_stage = vec![n1; fixed.len()];
    per_stage.push(n2);
    let mut seconds: Vec<f64> = fixed.iter().map(|d| d * ts).collect();
    seconds.push(tf * ts - p.last_stage_ignition() * ts);
    Shooting::new(*p, Layout::new(&per_stage, &seconds, dt))
}

/// Errors of the automatic start, naming the stage that failed.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error(
        "flown first guess: no steering of the stage-1 alpha grid reached the target orbit \
        (likely: {diagnosis})"
    )]
    Guess { diagnosis: String },
    #[error(
        "multiple shooting at {stage}: did not converge ({why}){}",
        residual_history(.history)
    )]
    Shooting {
        stage: String,
        why: String,
        history: Vec<f64>,
    },
    #[error(
        "the optimum reaches the target orbit at m_f = {m_f:.1} kg, below the last stage's \
        burnout mass {burnout:.1} kg: the vehicle has not the propellant for this orbit"
    )]
    Propellant { m_f: f64, burnout: f64 },
    #[error(
        "no extremal found from the flown guess ({solver}), and the best flown steering reaches \
        the target orbit only at m_f = {guess_m_f:.0} kg, {short:.0} kg below the last stage's \
        burnout mass {burnout:.0} kg: the vehicle likely has not the propellant for this orbit from \
        this hand-over ({diagnosis})",
        short = .burnout - .guess_m_f
    )]
    GuessPropellant {
        guess_m_f: f64,
        burnout: f64,
        solver: String,
        diagnosis: String,
    },
    #[error(
        "the optimum leaves stage {stage}'s aerodynamic table at t = {t:.2} s (Mach {mach:.3}, \
        alpha {alpha_deg:.3} deg, qbar {qbar:.1} Pa; the table spans Mach {mach_range:?}, alpha \
        {alpha_range:?} deg): extend the table, or raise its clamp_below_qbar_pa above this \
        dynamic pressure"
    )]
    OutOfTable {
        stage: u8,
        t: f64,
        mach: f64,
        alpha_deg: f64,
        qbar: f64,
        mach_range: (f64, f64),
        alpha_range: (f64, f64),
    },
}

/// "; residual history 4.31e-3, 2.16e-3, ..." (three digits each), or nothing without one.
fn residual_history(h: &[f64]) -> String {
    if h.is_empty() {
        return String::new();
    }
    let v: Vec<String> = h
        .iter()
        .map(|x| {
            if x.is_finite() {
                format!("{x:.2e}")
            } else {
                "non-finite".into()
            }
        })
        .collect();
    format!("; residual history {}", v.join(", "))
}

/// The first Newton attempt from the flown guess stops when |F| has not halved in this many
/// iterations (the three-stage example stalls near 1e-2 and takes 28 iterations to give up
/// otherwise; the paper's vehicle converges in 11 without a stall).
const FIRST_ATTEMPT_STALL_WINDOW: usize = 6;

/// `SolveSettings::time_limit_s` by default \[s\].
pub const DEFAULT_TIME_LIMIT_S: f64 = 300.0;

/// Settings of a solve.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct SolveSettings {
    /// Shooting arcs before staging (the paper used 2; 4 + 8 halves the Newton iterations
    /// from the flown guess, 11 against 23 for 2 + 3).
    pub n1: usize,
    /// Shooting arcs after staging (the paper used 3).
    pub n2: usize,
    /// Target RK4 step \[s\]. m_f changes by 1e-4 kg from 0.5 s to 0.125 s (measured).
    pub dt: f64,
    pub newton: NewtonSettings,
    /// The wall-clock guard of one solve (a reference, or the gains' eight warm re-solves
    /// together) \[s\]: past it the solve ends with the stage it was in. 300 s is 25 times the slowest
    /// vehicle measured (a Saturn-class one, 11.8 s); iteration caps bound every stage too.
    #[serde(skip)]
    pub time_limit_s: f64,
}

impl Default for SolveSettings {
    fn default() -> Self {
        SolveSettings {
            n1: 4,
            n2: 8,
            dt: 0.5,
            newton: NewtonSettings::default(),
            time_limit_s: DEFAULT_TIME_LIMIT_S,
        }
    }
}

/// A started solve: the shooting system, its solution, how it was found, and the Jacobian at
/// the solution where Newton computed it.
pub(crate) type Started = (
    Shooting,
    DVector<f64>,
    StartLog,
    Option<nalgebra::DMatrix<f64>>,
);

/// The refusal of a problem whose first guess cannot fly, with the likely causes.
fn guess_failed(p: &Problem) -> StartError {
    StartError::Guess {
        diagnosis: super::feasibility::diagnosis(p),
    }
}

/// Solve `p` from nothing: flown guess, multiple shooting, and (only if that fails)
/// continuation in the aerodynamic scale; with the Jacobian at the solution when Newton
/// computed it.
pub(crate) fn solve_from_scratch_with_jacobian(
    p: &Problem,
    s: &SolveSettings,
) -> Result<Started, StartError> {
    let log = match first_attempt(p, s).ok_or_else(|| guess_failed(p))? {
        Ok(solved) => return Ok(solved),
        Err(log) => log,
    };
    let guess_m_f = log.guess_m_f_kg;
    from_vacuum(p, s, log)
        .or_else(|e| by_insertion_altitude(p, s).ok_or(e))
        .map_err(|e| {
            // Where no extremal is found and the guess itself burns past the last stage's burnout,
            // the vehicle's propellant is the likely cause, not the solver.
            let burnout = p.vehicle.def.empty_mass();
            match e {
                StartError::Shooting { .. } if guess_m_f < burnout => StartError::GuessPropellant {
                    guess_m_f,
                    burnout,
                    solver: e.to_string(),
                    diagnosis: super::feasibility::diagnosis(p),
                },
                e => e,
            }
        })
}

/// Steps of the insertion altitude from perigee to apogee in `by_insertion_altitude`.
const INSERTION_STEPS: usize = 16;

/// The last fallback of a free insertion on an eccentric orbit: the problem solved inserting
/// at perigee (where the flown guess inserts), the insertion altitude then raised up the orbit
/// in INSERTION_STEPS steps, each warm-started from the last, while the final mass grows, and
/// the free problem solved from the best of them. The guess's anomaly can lie far from the
/// optimum's (a stage handed over high and climbing inserts well above perigee), where Newton
/// from it finds no extremal or a worse one; a solved neighbour at the optimum's altitude
/// lies close. None where this does not apply or gives no better extremal than perigee's.
fn by_insertion_altitude(p: &Problem, s: &SolveSettings) -> Option<Started> {
    use crate::model::definition::Insertion;
    if p.insertion != Insertion::Optimal || p.target_e <= 0.0 {
        return None;
    }
    let at = |h: Option<f64>| {
        let mut q = *p;
        q.insertion = h.map_or(Insertion::Perigee, Insertion::Altitude);
        q
    };
    let (sys, mut x, log, _) = solve_from_scratch_with_jacobian(&at(None), s).ok()?;
    let settings = NewtonSettings {
        max_iter: 15,
        ..s.newton
    };
    let el = p.target();
    let mut best = (final_mass(&sys, &x), x.clone());
    for k in 1..INSERTION_STEPS {
        let h =
            el.perigee_alt + (el.apogee_alt - el.perigee_alt) * k as f64 / INSERTION_STEPS as f64;
        let sys = Shooting::new(at(Some(h)), sys.layout.clone());
        let out = newton::solve(&sys, x, &settings);
        if !out.converged {
            break;
        }
        x = out.x;
        let m = final_mass(&sys, &x);
        if !(m > best.0) {
            break;
        }
        best = (m, x.clone());
    }
    let free = Shooting::new(*p, sys.layout.clone());
    let out = newton::solve(&free, best.1, &settings);
    (out.converged && final_mass(&free, &out.x) >= best.0).then(|| {
        let (_, jacobian) = free.residual_and_jacobian(&out.x);
        (free, out.x, log, Some(jacobian))
    })
}

/// The fallback of the automatic start: the vacuum problem from its flown guess, then
/// continuation in the aerodynamic scale to the full problem.
fn from_vacuum(p: &Problem, s: &SolveSettings, mut log: StartLog) -> Result<Started, StartError> {
    // Continuation from the vacuum problem.
    let pv = p.with_aero_scale(0.0);
    let (sys0, x0, _) = from_flight(&pv, s.n1, s.n2, s.dt).ok_or_else(|| guess_failed(p))?;
    let out = newton::solve(&sys0, x0, &s.newton);
    if !out.converged {
        return Err(StartError::Shooting {
            stage: "vacuum problem (k = 0) of the continuation".into(),
            why: out.why,
            history: out.history,
        });
    }
    log.continuation_steps.push((0.0, out.history.len()));
    let layout = sys0.layout.clone();
    let settings = NewtonSettings {
        max_iter: 15,
        ..s.newton
    };
    let mut steps = Vec::new();
    let x = continuation(
        1.0,
        &settings,
        &layout,
        out.x,
        |k| p.with_aero_scale(k),
        |k, it| steps.push((k, it)),
        |k| format!("continuation in the aerodynamic scale, from k = {k:.4}"),
    )?;
    log.continuation_steps.extend(steps);
    let sys = Shooting::new(*p, layout);
    if final_mass(&sys, &x) < log.guess_m_f_kg {
        return Err(StartError::Shooting {
            stage: "continuation end".into(),
            why: format!(
                "converged to an extremal with less final mass than the flown guess ({:.0} kg)",
                log.guess_m_f_kg
            ),
            history: vec![],
        });
    }
    // The Jacobian at the solution, so that the gain schedule's eight warm re-solves can try
    // chord iterations first (one Jacobian here against a Newton Jacobian per iteration each).
    let (_, jacobian) = sys.residual_and_jacobian(&x);
    Ok((sys, x, log, Some(jacobian)))
}

/// The first attempt of the automatic start: the flown guess (None where no guess reaches the
/// orbit), then damped Newton from it on the full problem, giving up early where it stalls.
/// The solution where it converged to an extremal with at least the guess's final mass (a
/// feasible flight of the same problem: one with less is not the minimum), else the log.
pub(crate) fn first_attempt(p: &Problem, s: &SolveSettings) -> Option<Result<Started, StartLog>> {
    let mut log = StartLog::default();
    let (sys, x0, fl) = from_flight(p, s.n1, s.n2, s.dt)?;
    log.guess_law = Some(fl.law);
    log.guess_m_f_kg =
        fl.z.last()
            .map(|z| z[3] * p.scales().mass)
            .unwrap_or(f64::NAN);
    let first = NewtonSettings {
        stall_window: FIRST_ATTEMPT_STALL_WINDOW,
        ..s.newton
    };
    let out = newton::solve(&sys, x0, &first);
    log.residual_history = out.history.clone();
    if out.converged && final_mass(&sys, &out.x) >= log.guess_m_f_kg {
        Some(Ok((sys, out.x, log, out.jacobian)))
    } else {
        Some(Err(log))
    }
}

/// Final mass \[kg\] of a shooting solution.
pub(crate) fn final_mass(sys: &Shooting, x: &DVector<f64>) -> f64 {
    sys.arc_ends(x)
        .last()
        .map(|y| y[3] * sys.problem.scales().mass)
        .unwrap_or(f64::NAN)
}

/// Re-solve a nearby problem warm-started from a solution `(sys, x)` of another one: the
/// same unknowns, Newton from the old values (nodes kept at the same fractions of each
/// stage). Continuation in a blend of the two starts when the direct step fails.
/// With `lu`, the factored Jacobian of the old solution, chord iterations are tried first.
pub fn resolve(
    p: &Problem,
    sys: &Shooting,
    x: &DVector<f64>,
    lu: Option<&nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>>,
    newton_settings: &NewtonSettings,
) -> Result<(Shooting, DVector<f64>), StartError> {
    let layout = if p.start.stage == sys.problem.start.stage {
        sys.layout.clone()
    } else {
        return Err(StartError::Shooting {
            stage: "warm start".into(),
            why: "the start changed stage; solve from scratch".into(),
            history: vec![],
        });
    };
    let target = Shooting::new(*p, layout.clone());
    if let Some(lu) = lu {
        let out = newton::chord(&target, x.clone(), lu, newton_settings);
        if out.converged {
            return Ok((target, out.x));
        }
    }
    let out = newton::solve(&target, x.clone(), newton_settings);
    if out.converged {
        return Ok((target, out.x));
    }
    // Homotopy from the old problem to the new one.
    let xs = continuation(
        0.5,
        newton_settings,
        &layout,
        x.clone(),
        |s| blend(&sys.problem, p, s),
        |_, _| {},
        |s| format!("warm re-solve (homotopy at {s:.4})"),
    )?;
    Ok((target, xs))
}

/// Continuation in a parameter s from 0 to 1 (the problem at s from `problem_at`): Newton at
/// s + step, warm-started from the last solution; a converged step lets the next grow by 1.5
/// (to at most 0.5), a failed one halves it; below 1e-3 the continuation fails, naming where
/// (`what`). `on_step` hears (s, Newton iterations) of each converged step.
pub(crate) fn continuation(
    first_step: f64,
    settings: &NewtonSettings,
    layout: &Layout,
    mut x: DVector<f64>,
    problem_at: impl Fn(f64) -> Problem,
    mut on_step: impl FnMut(f64, usize),
    what: impl Fn(f64) -> String,
) -> Result<DVector<f64>, StartError> {
    let (mut s, mut step) = (0.0f64, first_step);
    while s < 1.0 {
        if let Some(why) = newton::guard_passed(settings) {
            return Err(StartError::Shooting {
                stage: what(s),
                why,
                history: vec![],
            });
        }
        let sn = (s + step).min(1.0);
        let sys = Shooting::new(problem_at(sn), layout.clone());
        let out = newton::solve(&sys, x.clone(), settings);
        if out.converged {
            on_step(sn, out.history.len());
            x = out.x;
            s = sn;
            step = (step * 1.5).min(0.5);
        } else {
            step *= 0.5;
            if step < 1e-3 {
                return Err(StartError::Shooting {
                    stage: what(s),
                    why: out.why,
                    history: out.history,
                });
            }
        }
    }
    Ok(x)
}

/// The problem a fraction `s` of the way from `a` to `b` (starts, vehicle scales and target).
fn blend(a: &Problem, b: &Problem, s: f64) -> Problem {
    let l = |x: f64, y: f64| x + s * (y - x);
    let mut p = *b;
    p.start.r = l(a.start.r, b.start.r);
    p.start.v = l(a.start.v, b.start.v);
    p.start.gamma = l(a.start.gamma, b.start.gamma);
    p.start.m = l(a.start.m, b.start.m);
    let (va, vb) = (&a.vehicle, &b.vehicle);
    p.vehicle.cl_scale = l(va.cl_scale, vb.cl_scale);
    p.vehicle.cd_scale = l(va.cd_scale, vb.cd_scale);
    p.vehicle.cm_scale = l(va.cm_scale, vb.cm_scale);
    p.vehicle.density_scale = l(va.density_scale, vb.density_scale);
    p.vehicle.thrust_scale = l(va.thrust_scale, vb.thrust_scale);
    p.vehicle.exhaust_velocity_scale = l(va.exhaust_velocity_scale, vb.exhaust_velocity_scale);
    p.vehicle.moment_arm = l(va.moment_arm, vb.moment_arm);
    p.target_a = l(a.target_a, b.target_a);
    p.target_e = l(a.target_e, b.target_e);
    p
}

/// Step of the flown guess \[s\].
pub(crate) const GUESS_DT: f64 = 0.5;

/// Seed a multiple-shooting system from the best flown guess (src/ocp/guess.rs).
pub fn from_flight(
    p: &Problem,
    n1: usize,
    n2: usize,
    dt: f64,
) -> Option<(Shooting, DVector<f64>, super::guess::Flight)> {
    use super::guess;
    // The guess is flown at a fixed fine step, whatever the solve's step.
    let fl = guess::best_flight(p, GUESS_DT)?;
    let co = guess::costates(p, &fl);
    let sys = system(p, fl.t_f, n1, n2, dt);
    let mut x = DVector::zeros(sys.len());
    let l0 = co.lambda[0];
    for i in 0..4 {
        x[i] = l0[i];
    }
    // Node k starts at a fraction of its stage; take the nearest flown sample of that stage.
    let lay = &sys.layout;
    for k in 1..lay.arcs() {
        let j = lay.stage_of_arc(k);
        let (a, b) = (fl.stage_t[j], fl.stage_end(j));
        let t = a + (b - a) * (k - lay.first_arc(j)) as f64 / lay.per_stage[j] as f64;
        let (lo, hi) = fl.stage_samples(j);
        let i = (lo..hi)
            .min_by(|&a, &b| {
                (fl.t[a] - t)
                    .abs()
                    .partial_cmp(&(fl.t[b] - t).abs())
                    .unwrap()
            })
            .unwrap();
        let (z, l) = (fl.z[i], co.lambda[i]);
        for q in 0..4 {
            x[sys.cols.node(k) + q] = z[q];
            x[sys.cols.node(k) + 4 + q] = l[q];
        }
    }
    for (j, nu) in co.nu_staging.iter().enumerate() {
        x[sys.cols.nu_staging(j)] = *nu;
    }
    x[sys.cols.anomaly()] = guess::guess_anomaly(&p.terminal());
    x[sys.cols.t_f()] = fl.t_f;
    Some((sys, x, fl))
}
