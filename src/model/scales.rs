//! The normalising scales of the paper's chapter 3 and the singular perturbation parameter,
//! from the vehicle's definition: length Re, acceleration g0, mass m_t (docs/model.md R5).

use super::definition::{PitchInertia, VehicleDef};

/// The scales of one vehicle's problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scales {
    /// Length scale: Re \[m\].
    pub length: f64,
    /// Acceleration scale: g0 \[m/s^2\].
    pub accel: f64,
    /// Mass scale: m_t \[kg\] (docs/model.md R5).
    pub mass: f64,
    /// Reference pitch inertia Iyy_ref = Iyy of stage 1 at m_t, A + B for the paper's fit
    /// \[kg m^2\] (full fuel, paper ch. 3), or the stage's table at m_t.
    pub iyy_ref: f64,
    /// Stage-1 engines and per-engine vacuum thrust, for the reference moment.
    engines1: f64,
    tvac1: f64,
}

impl Scales {
    /// The scales of `def`.
    pub fn of(def: &VehicleDef) -> Scales {
        let s1 = &def.stages[0];
        // A + B for the paper's fit (as written, not A m_t / m_t + B).
        let iyy_ref = match s1.pitch_inertia {
            PitchInertia::Linear { a, b } => a + b,
            PitchInertia::Table { .. } => def.iyy(0, def.normalising_mass),
        };
        Scales {
            length: def.planet.radius,
            accel: def.planet.g0,
            mass: def.normalising_mass,
            iyy_ref,
            engines1: s1.engines,
            tvac1: s1.tvac,
        }
    }

    /// Velocity scale sqrt(Re g0) \[m/s\] (about 7908.76 for the paper's Earth).
    pub fn velocity(&self) -> f64 {
        (self.length * self.accel).sqrt()
    }

    /// Time scale sqrt(Re / g0) \[s\] (about 806.440).
    pub fn time(&self) -> f64 {
        (self.length / self.accel).sqrt()
    }

    /// Reference moment: the stage-1 engines deflected one degree in vacuum,
    /// M_ref = N Tvac l sin(1 deg) (the paper's ten engines).
    pub(crate) fn moment_ref(&self, moment_arm: f64) -> f64 {
        self.engines1 * self.tvac1 * moment_arm * 1f64.to_radians().sin()
    }

    /// Pitch time scale tau_p = sqrt(Iyy_ref / M_ref) \[s\] (paper ch. 3; about 5.97 s).
    pub fn tau_p(&self, iyy_ref: f64, moment_arm: f64) -> f64 {
        (iyy_ref / self.moment_ref(moment_arm)).sqrt()
    }

    /// Singular perturbation parameter eps = tau_p / sqrt(Re/g0) (paper eq. 3.2; about 0.0074).
    pub fn epsilon(&self, iyy_ref: f64, moment_arm: f64) -> f64 {
        self.tau_p(iyy_ref, moment_arm) / self.time()
    }
}
