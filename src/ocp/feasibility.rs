//! Why a problem cannot be flown, in physical terms: the delta-v the vehicle carries from its
//! hand-over against what the target's energy alone needs, and the hand-over's thrust against
//! its weight. The automatic start names these when its first guess cannot reach the orbit.

use super::problem::Problem;
use crate::output::human;

/// The hand-over's budget against the target.
#[derive(Clone, Copy, Debug)]
pub struct Budget {
    /// Ideal (rocket-equation) delta-v of the stages flown, from the hand-over mass to the
    /// last stage's burnout mass \[m/s\] (None where the last stage gives no burnout mass).
    pub ideal_dv: Option<f64>,
    /// The ideal delta-v of the stages flown before the last \[m/s\] (0 for one stage).
    pub before_last_dv: f64,
    /// The speed to add at the hand-over's radius to reach the target's orbital energy
    /// (an impulse, so a lower bound on the need: gravity and drag losses come on top) \[m/s\].
    pub energy_dv: f64,
    /// Thrust-to-weight at the hand-over (local pressure; gravity less the horizontal speed's
    /// relief).
    pub thrust_to_weight: f64,
}

/// The rocket equation from the start of `p` through the stages before the last (each to its
/// burnout mass, dropping its inert mass): their delta-v \[m/s\], with the last stage's
/// exhaust velocity and ignition mass \[kg\].
fn before_last(p: &Problem) -> (f64, f64, f64) {
    let veh = &p.vehicle;
    let stages = p.flown_stages();
    let sep = veh.def.separations();
    let mut m = p.start.m;
    let mut dv = 0.0;
    for st in &stages[..stages.len() - 1] {
        let [burnout, dropped] = sep[st.index()];
        dv += veh.exhaust_velocity(*st) * (m / burnout).ln();
        m = burnout - dropped;
    }
    let last = *stages.last().expect("a problem flies a stage");
    (dv, veh.exhaust_velocity(last), m)
}

/// The ideal delta-v of `p` from its start to the mass `m_end` in its last stage \[m/s\].
pub fn ideal_dv_to(p: &Problem, m_end: f64) -> f64 {
    let (dv, c, m) = before_last(p);
    dv + c * (m / m_end).ln()
}

/// The budget of problem `p`.
pub fn budget(p: &Problem) -> Budget {
    let def = p.vehicle.def;
    let (before_last_dv, _, _) = before_last(p);
    let empty = def.empty_mass();
    let ideal_dv = (empty > 0.0).then(|| ideal_dv_to(p, empty));
    let mu = def.planet.mu;
    let energy_f = -mu / (2.0 * p.target_a);
    let v_needed = (2.0 * (energy_f + mu / p.start.r)).max(0.0).sqrt();
    Budget {
        ideal_dv,
        before_last_dv,
        energy_dv: v_needed - p.start.v,
        thrust_to_weight: def.hand_over_thrust_to_weight().0,
    }
}

/// What likely keeps problem `p`'s first guess from the orbit, most likely first, as one
/// sentence per cause; and the hand-over's figures.
pub fn diagnosis(p: &Problem) -> String {
    let b = budget(p);
    let def = p.vehicle.def;
    let km = |v: f64| human((v / 10.0).round() / 100.0);
    let mut causes = Vec::new();
    if let Some(ideal) = b.ideal_dv {
        if ideal <= b.energy_dv {
            causes.push(format!(
                "ideal delta-v {} km/s; this target needs at least {} km/s from this hand-over \
                (its orbital energy alone, before gravity and drag losses): the vehicle cannot \
                reach it",
                km(ideal),
                km(b.energy_dv)
            ));
        } else {
            causes.push(format!(
                "ideal delta-v {} km/s against at least {} km/s for the target's energy from \
                this hand-over, a margin of {} km/s for gravity and drag losses (about 1.5 km/s \
                from the ground, less from a high, fast hand-over)",
                km(ideal),
                km(b.energy_dv),
                km(ideal - b.energy_dv)
            ));
        }
    }
    if b.before_last_dv > 0.8 * b.energy_dv {
        causes.push(format!(
            "the stages before the last carry {} km/s, near or past the {} km/s of the \
            target's energy: the last stage would light with little or nothing left to do \
            (coast arcs are not in the model); a lighter lower stack or a higher orbit",
            km(b.before_last_dv),
            km(b.energy_dv)
        ));
    }
    if b.thrust_to_weight < 1.0 {
        causes.push(format!(
            "thrust-to-weight at the hand-over is {:.3}: the vehicle sinks until it has gained \
            speed; hand over higher or faster, or give it more thrust",
            b.thrust_to_weight
        ));
    }
    if !def.initial.mass_given {
        causes.push(format!(
            "initial.mass_kg is not given, so the hand-over mass is stage 1's ignition mass \
            ({} kg): a vehicle handed over after a vertical rise has burnt propellant by then",
            human(def.initial.mass.round())
        ));
    }
    let h = def.initial.radius - def.planet.radius;
    let flight_path = if def.initial.flight_path.is_unchosen() {
        use super::hand_over::{STAND_IN_GRID_DEG as G, STAND_IN_REFINED_DEG as R};
        let tried = G.iter().chain(&R);
        format!(
            "free (none of the {} angles tried, {} to {} deg, reached the orbit)",
            G.len() + R.len(),
            human(tried.clone().copied().fold(f64::INFINITY, f64::min)),
            human(tried.copied().fold(0.0, f64::max))
        )
    } else {
        format!(
            "{} deg",
            human((p.start.gamma.to_degrees() * 1e6).round() / 1e6)
        )
    };
    format!(
        "{}; hand-over at {} km, {} m/s, flight-path angle {}, {} kg",
        causes.join("; "),
        human((h / 1e3 * 100.0).round() / 100.0),
        human(def.initial.speed.round()),
        flight_path,
        human(p.start.m.round())
    )
}
