//! The vehicle: the nominal ALS-like booster of the paper plus the parameters a dispersion
//! varies (fields with the nominal as default, never globals), and the forces and moment it
//! feels at a flight condition.

use super::aero;
use super::atmosphere::Atmosphere;
use super::constants::*;
use super::propulsion;
use num_dual::DualNum;
use serde::{Deserialize, Serialize};

/// Which stage is burning.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Stage {
    /// Ten engines, full C_D.
    One,
    /// Three engines, C_D halved (paper 2.1).
    Two,
}

impl Stage {
    /// Number of engines burning (paper 2.1).
    pub(crate) fn engines(self) -> f64 {
        match self {
            Stage::One => ENGINES_STAGE1,
            Stage::Two => ENGINES_STAGE2,
        }
    }
    /// Factor on C_D: halved after staging (paper 2.1).
    pub(crate) fn drag_factor(self) -> f64 {
        match self {
            Stage::One => 1.0,
            Stage::Two => 0.5,
        }
    }
    /// Stage number as an integer (1 or 2), for outputs.
    pub fn number(self) -> u8 {
        match self {
            Stage::One => 1,
            Stage::Two => 2,
        }
    }
}

/// The vehicle's physical parameters. `Vehicle::default()` is the paper's nominal vehicle;
/// every field a dispersion may vary is a plain scale or value here.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Vehicle {
    /// Scale on the pitch inertia Iyy(m) (epsilon studies vary this: eps ~ sqrt(Iyy)).
    pub iyy_scale: f64,
    /// Scale on C_L.
    pub cl_scale: f64,
    /// Scale on C_D.
    pub cd_scale: f64,
    /// Scale on C_M.
    pub cm_scale: f64,
    /// Scale on atmospheric density (0 switches the atmosphere off: no aerodynamics, no
    /// back-pressure).
    pub density_scale: f64,
    /// Thrust moment arm l \[m\] (docs/model.md R3).
    pub moment_arm: f64,
    /// Scale on the per-engine vacuum thrust (mass flow follows at fixed exhaust velocity).
    pub thrust_scale: f64,
    /// Scale on the exhaust velocity c (mass flow = N Tvac / c).
    pub exhaust_velocity_scale: f64,
    /// The run's wind dispersion (the air it flies through, as `density_scale`; the profile
    /// itself is the campaign's, SimSettings::wind).
    pub wind: super::wind::WindRun,
}

impl Default for Vehicle {
    fn default() -> Self {
        Vehicle {
            iyy_scale: 1.0,
            cl_scale: 1.0,
            cd_scale: 1.0,
            cm_scale: 1.0,
            density_scale: 1.0,
            moment_arm: MOMENT_ARM,
            thrust_scale: 1.0,
            exhaust_velocity_scale: 1.0,
            wind: super::wind::WindRun::default(),
        }
    }
}

/// Everything the vehicle feels at one flight condition, SI units.
#[derive(Clone, Copy, Debug)]
pub struct Forces<D> {
    pub sound_speed: D,
    pub density: D,
    pub pressure: D,
    pub mach: D,
    /// Dynamic pressure qbar = rho V^2 / 2 \[Pa\].
    pub qbar: D,
    pub cl: D,
    /// C_D including the stage factor and scale.
    pub cd: D,
    pub cm: D,
    /// Total thrust, all engines, with back-pressure \[N\].
    pub thrust: D,
    pub lift: D,
    pub drag: D,
    /// Aerodynamic pitching moment, positive nose-up \[N m\].
    pub moment: D,
    /// The angle of attack the aerodynamics saw \[rad\] (air-relative in wind).
    pub alpha: D,
}

impl Vehicle {
    /// Per-engine vacuum thrust \[N\].
    pub(crate) fn tvac(&self) -> f64 {
        TVAC_PER_ENGINE * self.thrust_scale
    }

    /// Exhaust velocity \[m/s\].
    pub fn exhaust_velocity(&self) -> f64 {
        EXHAUST_VELOCITY * self.exhaust_velocity_scale
    }

    /// Propellant mass flow of a stage \[kg/s\], positive (paper eq. 2.1e).
    pub fn mass_flow(&self, stage: Stage) -> f64 {
        propulsion::mass_flow(stage.engines(), self.tvac(), self.exhaust_velocity())
    }

    /// Pitch moment of inertia Iyy = A m / m_t + B \[kg m^2\] (paper 2.1), times `iyy_scale`.
    pub fn iyy<D: DualNum<f64> + Copy>(&self, m: D) -> D {
        (m * (IYY_A / M_T) + IYY_B) * self.iyy_scale
    }

    /// Forces and moment at radius `r` \[m\], speed `v` \[m/s\] and angle of attack `alpha`
    /// \[rad\] in `stage`.
    #[inline(always)]
    pub fn forces<D: DualNum<f64> + Copy>(&self, stage: Stage, r: D, v: D, alpha: D) -> Forces<D> {
        let h_km = (r - RE) * 1e-3;
        let atm = Atmosphere::at(h_km);
        let rho = atm.density * self.density_scale;
        let p = atm.pressure * self.density_scale;
        let mach = v / atm.sound_speed;
        let qbar = rho * v * v * 0.5;
        let a_d = alpha * (180.0 / std::f64::consts::PI);
        let cl = aero::lift_coefficient(mach, a_d) * self.cl_scale;
        let cd = aero::drag_coefficient(mach, a_d) * (stage.drag_factor() * self.cd_scale);
        let cm = aero::moment_coefficient(mach, a_d) * self.cm_scale;
        let qs = qbar * S_REF;
        Forces {
            sound_speed: atm.sound_speed,
            density: rho,
            pressure: p,
            mach,
            qbar,
            cl,
            cd,
            cm,
            thrust: propulsion::thrust(stage.engines(), self.tvac(), p),
            lift: qs * cl,
            drag: qs * cd,
            moment: qs * cm * CBAR,
            alpha,
        }
    }
}
