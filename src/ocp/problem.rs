//! The reduced minimum-fuel ascent as a multipoint boundary value problem (paper ch. 3):
//! where it starts, what it must reach, and the normalised quantities the solver uses.

use super::hamiltonian::Phase;
use crate::model::definition::{Insertion, VehicleDef};
use crate::model::scales::Scales;
use crate::model::{OrbitElements, Stage, Vehicle};
use num_dual::DualNum;
use serde::{Deserialize, Serialize};

/// Where a solve starts: a slow state (SI units) and the stage burning. Time is counted from
/// here (the problem is autonomous), so a re-solve from any point of a trajectory is the same
/// problem with another start.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Start {
    /// Radius \[m\].
    pub r: f64,
    /// Speed \[m/s\].
    pub v: f64,
    /// Flight-path angle \[rad\].
    pub gamma: f64,
    /// Mass \[kg\].
    pub m: f64,
    /// The stage burning at the start.
    pub stage: Stage,
    /// `Some(l)`: gamma at the start is an unknown of the solve and lambda_gamma there is held
    /// at l. The optimal hand-over (`ocp::hand_over`) is l = 0, the transversality condition
    /// of a free initial flight-path angle; `None`: gamma is the given one.
    #[serde(default)]
    pub free_gamma: Option<f64>,
}

impl Start {
    /// The paper's initial state at t0 (paper 2.1).
    pub fn paper() -> Self {
        Start::of(VehicleDef::als())
    }

    /// The hand-over state of the vehicle `def` at t0.
    pub fn of(def: &VehicleDef) -> Self {
        let x = def.initial_state();
        Start {
            r: x[0],
            v: x[2],
            gamma: x[3],
            m: x[4],
            stage: Stage::FIRST,
            free_gamma: None,
        }
    }

    /// Normalised slow state (r / Re, V / sqrt(Re g0), gamma, m / m_t).
    pub fn normalised(&self, sc: &Scales) -> [f64; 4] {
        [
            self.r / sc.length,
            self.v / sc.velocity(),
            self.gamma,
            self.m / sc.mass,
        ]
    }
}

/// The problem: vehicle, start, target orbit; the stagings are the vehicle's
/// (`VehicleDef::separations`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Problem {
    pub vehicle: Vehicle,
    pub start: Start,
    /// Target semi-major axis \[m\] and eccentricity.
    pub target_a: f64,
    pub target_e: f64,
    /// Where the ascent meets the target orbit.
    #[serde(default)]
    pub insertion: Insertion,
}

impl Default for Problem {
    /// The paper's problem (vehicles/als.toml).
    fn default() -> Self {
        Problem::of(VehicleDef::als())
    }
}

impl Problem {
    /// The problem of the vehicle `def`: its hand-over state and target orbit.
    pub fn of(def: &'static VehicleDef) -> Self {
        let t = def.target_orbit();
        Problem {
            vehicle: Vehicle::of(def),
            start: Start::of(def),
            target_a: t.a,
            target_e: t.e,
            insertion: def.target.insertion,
        }
    }

    /// The normalising scales (paper ch. 3) of the problem's vehicle.
    pub fn scales(&self) -> Scales {
        self.vehicle.scales()
    }

    /// The problem with C_L, C_D and C_M all multiplied by `k` (the continuation parameter:
    /// k = 0 is a vacuum problem, with the thrust's back-pressure loss kept).
    pub fn with_aero_scale(&self, k: f64) -> Self {
        let mut p = *self;
        p.vehicle.cl_scale *= k;
        p.vehicle.cd_scale *= k;
        p.vehicle.cm_scale *= k;
        p
    }

    /// The stage that reaches orbit.
    pub(crate) fn last_stage(&self) -> Stage {
        self.vehicle.def.last_stage()
    }

    /// The stages the solve flies, from the start's to the last.
    pub(crate) fn flown_stages(&self) -> Vec<Stage> {
        (self.start.stage.index()..=self.last_stage().index())
            .map(Stage::at)
            .collect()
    }

    /// Whether the solve includes a staging event.
    pub(crate) fn has_staging(&self) -> bool {
        self.start.stage != self.last_stage()
    }

    /// Normalised durations of the flown stages but the last (their mass flows are constant
    /// and each separates at a fixed mass, so each burns for a known time): the start's stage
    /// from the start's mass, the next ones from their ignition mass (burnout of the stage
    /// before less what it dropped).
    pub(crate) fn stage_durations(&self) -> Vec<f64> {
        let sep = self.vehicle.def.separations();
        let ts = self.scales().time();
        let mut m = self.start.m;
        let stages = self.flown_stages();
        stages[..stages.len() - 1]
            .iter()
            .map(|st| {
                let [burnout, dropped] = sep[st.index()];
                let d = (m - burnout) / self.vehicle.mass_flow(*st) / ts;
                m = burnout - dropped;
                d
            })
            .collect()
    }

    /// Normalised time at which the last stage ignites (0 when the start is in it).
    pub(crate) fn last_stage_ignition(&self) -> f64 {
        self.stage_durations().iter().sum()
    }

    /// Normalised mass dropped when `stage` (not the last) separates.
    pub(crate) fn dropped_normalised(&self, stage: Stage) -> f64 {
        self.vehicle.def.separations()[stage.index()][1] / self.scales().mass
    }

    /// The target orbit in normalised units, with where the ascent inserts.
    pub(crate) fn terminal(&self) -> TargetOrbit {
        let sc = self.scales();
        let a = self.target_a / sc.length;
        let e = self.target_e;
        let fixed_anomaly = match self.insertion {
            Insertion::Optimal => None,
            Insertion::Perigee => Some(0.0),
            Insertion::Altitude(h) => {
                let r = (self.vehicle.def.planet.radius + h) / sc.length;
                let p = a * (1.0 - e * e);
                Some(if e > 0.0 {
                    ((p / r - 1.0) / e).clamp(-1.0, 1.0).acos()
                } else {
                    0.0
                })
            }
        };
        TargetOrbit {
            a,
            e,
            fixed_anomaly,
        }
    }

    pub fn phase(&self, stage: Stage) -> Phase {
        Phase {
            vehicle: self.vehicle,
            stage,
        }
    }

    /// The target orbit's elements.
    pub fn target(&self) -> OrbitElements {
        OrbitElements {
            a: self.target_a,
            e: self.target_e,
            perigee_alt: self.target_a * (1.0 - self.target_e) - self.vehicle.def.planet.radius,
            apogee_alt: self.target_a * (1.0 + self.target_e) - self.vehicle.def.planet.radius,
        }
    }
}

/// The target orbit in normalised units (mu = 1) as the terminal conditions see it: the state
/// (r, V, gamma) at true anomaly nu, and its derivative in nu divided by e, which stays
/// regular as e -> 0 (a circular orbit is one point of (r, V, gamma); the free insertion's
/// optimality condition in nu is written divided by e, so it holds in the limit too).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct TargetOrbit {
    /// Semi-major axis / Re.
    pub a: f64,
    pub e: f64,
    /// The true anomaly of insertion where it is fixed (perigee: 0; an altitude: its climbing
    /// anomaly); None where the optimum chooses it.
    pub fixed_anomaly: Option<f64>,
}

impl TargetOrbit {
    /// (r, V, gamma) on the orbit at true anomaly `nu`: r = p / (1 + e cos nu),
    /// V^2 = 2/r - 1/a, tan gamma = e sin nu / (1 + e cos nu), p = a (1 - e^2).
    pub fn state<T: DualNum<f64> + Copy>(&self, nu: T) -> [T; 3] {
        let (a, e) = (self.a, self.e);
        let den = nu.cos() * e + 1.0;
        let r = den.recip() * (a * (1.0 - e * e));
        let v = (r.recip() * 2.0 - 1.0 / a).sqrt();
        let g = (nu.sin() * e / den).atan();
        [r, v, g]
    }

    /// d(r, V, gamma)/d nu divided by e: (p sin nu / (1 + e cos nu)^2, -(that) / (r^2 V),
    /// (cos nu + e) / (1 + 2 e cos nu + e^2)).
    pub fn tangent<T: DualNum<f64> + Copy>(&self, nu: T) -> [T; 3] {
        let (a, e) = (self.a, self.e);
        let (s, c) = (nu.sin(), nu.cos());
        let den = c * e + 1.0;
        let dr = s * (a * (1.0 - e * e)) / (den * den);
        let [r, v, _] = self.state(nu);
        let dv = -dr / (r * r * v);
        let dg = (c + e) / (c * (2.0 * e) + (1.0 + e * e));
        [dr, dv, dg]
    }
}
