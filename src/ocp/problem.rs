//! The reduced minimum-fuel ascent as a multipoint boundary value problem (paper ch. 3):
//! where it starts, what it must reach, and the normalised quantities the solver uses.

use super::hamiltonian::Phase;
use crate::model::definition::VehicleDef;
use crate::model::scales::Scales;
use crate::model::{OrbitElements, Stage, Vehicle};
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

    /// Normalised target (1/a_f, e_f^2) as they enter psi_12 and psi_13.
    pub(crate) fn target_normalised(&self) -> (f64, f64) {
        (
            self.scales().length / self.target_a,
            self.target_e * self.target_e,
        )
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
