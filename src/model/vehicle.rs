//! The vehicle: the nominal ALS-like booster of the paper plus the parameters a dispersion
//! varies (fields with the nominal as default, never globals); the vehicle in one stage as the
//! right-hand side sees it (`StageVehicle`, over any number of the model: one run, its duals,
//! or lanes), and the forces and moment it feels at a flight condition.

use super::aero;
use super::atmosphere::Atmosphere;
use super::constants::*;
use super::propulsion;
use crate::num::{lane_struct, Kernels, Libm, ParamOps, Real};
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

lane_struct! {
    /// The vehicle in one stage, as the right-hand side reads it: for one run (R = f64, or a dual
    /// number's constants) or for W runs side by side (R = L<W>, each lane its run's).
    pub struct StageVehicle<R> {
        /// Scale on the pitch inertia Iyy(m).
        pub iyy_scale: R,
        /// Scale on C_L.
        pub cl_scale: R,
        /// The stage's factor on C_D (paper 2.1: halved after staging) times the C_D scale.
        pub cd_factor: R,
        /// Scale on C_M.
        pub cm_scale: R,
        /// Scale on atmospheric density (and pressure).
        pub density_scale: R,
        /// Per-engine vacuum thrust \[N\].
        pub tvac: R,
        /// Engines burning.
        pub engines: R,
        /// Propellant mass flow \[kg/s\], positive (paper eq. 2.1e).
        pub mass_flow: R,
        /// Thrust moment arm l \[m\] (docs/model.md R3).
        pub arm: R,
    }
}

/// Everything the vehicle feels at one flight condition, SI units.
#[derive(Clone, Copy, Debug)]
pub struct Forces<R> {
    pub sound_speed: R,
    pub density: R,
    pub pressure: R,
    pub mach: R,
    /// Dynamic pressure qbar = rho V^2 / 2 \[Pa\].
    pub qbar: R,
    pub cl: R,
    /// C_D including the stage factor and scale.
    pub cd: R,
    pub cm: R,
    /// Total thrust, all engines, with back-pressure \[N\].
    pub thrust: R,
    pub lift: R,
    pub drag: R,
    /// Aerodynamic pitching moment, positive nose-up \[N m\].
    pub moment: R,
    /// The angle of attack the aerodynamics saw \[rad\] (air-relative in wind).
    pub alpha: R,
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

    /// The vehicle in `stage`, for one run.
    #[inline]
    pub fn in_stage(&self, stage: Stage) -> StageVehicle<f64> {
        StageVehicle {
            iyy_scale: self.iyy_scale,
            cl_scale: self.cl_scale,
            cd_factor: stage.drag_factor() * self.cd_scale,
            cm_scale: self.cm_scale,
            density_scale: self.density_scale,
            tvac: self.tvac(),
            engines: stage.engines(),
            mass_flow: self.mass_flow(stage),
            arm: self.moment_arm,
        }
    }

    /// Pitch moment of inertia Iyy = A m / m_t + B \[kg m^2\] (paper 2.1), times `iyy_scale`.
    pub fn iyy<R: Real>(&self, m: R) -> R {
        iyy(self.iyy_scale, m)
    }

    /// Forces and moment at radius `r` \[m\], speed `v` \[m/s\] and angle of attack `alpha`
    /// \[rad\] in `stage` (libm; one run or its dual numbers).
    #[inline(always)]
    pub fn forces<R: Real>(&self, stage: Stage, r: R, v: R, alpha: R) -> Forces<R>
    where
        Libm: Kernels<R>,
    {
        forces::<R, f64, Libm>(&self.in_stage(stage), r, v, alpha)
    }
}

/// Pitch moment of inertia Iyy = (A m / m_t + B) x scale \[kg m^2\] (paper 2.1).
#[inline(always)]
pub(crate) fn iyy<R: ParamOps<P>, P>(scale: P, m: R) -> R {
    (m * (IYY_A / M_T) + IYY_B) * scale
}

/// Forces and moment on the vehicle `v` at radius `r` \[m\], air-relative speed `speed`
/// \[m/s\] and angle of attack `alpha` \[rad\] (Appendix A; paper 2.1 for the thrust).
#[inline(always)]
pub fn forces<R: ParamOps<P>, P: Copy, K: Kernels<R>>(
    v: &StageVehicle<P>,
    r: R,
    speed: R,
    alpha: R,
) -> Forces<R> {
    let h_km = (r - RE) * 1e-3;
    let atm = Atmosphere::at::<K>(h_km);
    let rho = atm.density * v.density_scale;
    let p = atm.pressure * v.density_scale;
    let mach = speed / atm.sound_speed;
    let qbar = rho * speed * speed * 0.5;
    let a_d = alpha * (180.0 / std::f64::consts::PI);
    let cl = aero::lift_coefficient(mach, a_d) * v.cl_scale;
    let cd = aero::drag_coefficient::<R, K>(mach, a_d) * v.cd_factor;
    let cm = aero::moment_coefficient::<R, K>(mach, a_d) * v.cm_scale;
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
        thrust: propulsion::thrust(v.engines, v.tvac, p),
        lift: qs * cl,
        drag: qs * cd,
        moment: qs * cm * CBAR,
        alpha,
    }
}
