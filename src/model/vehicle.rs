//! The vehicle: the nominal ALS-like booster of the paper plus the parameters a dispersion
//! varies (fields with the nominal as default, never globals); the vehicle in one stage as the
//! right-hand side sees it (`StageVehicle`, over any number of the model: one run, its duals,
//! or lanes), and the forces and moment it feels at a flight condition.

use super::aero;
use super::atmosphere::Atmosphere;
use super::definition::{AeroTables, AtmosphereModel, InertiaTables, Planet, VehicleDef};
use super::propulsion;
use crate::num::{lane_struct, Kernels, Libm, ParamOps, Real};
use serde::{Deserialize, Serialize};

/// Which stage is burning: its place in the vehicle file's `[[stage]]` list (1 to
/// `MAX_STAGES` stages; the paper's ALS has two: ten engines with full C_D, then three with
/// C_D halved, paper 2.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Stage(u8);

/// The most stages a vehicle file may have.
pub const MAX_STAGES: usize = 3;

impl Stage {
    /// The first stage.
    pub const FIRST: Stage = Stage(0);

    /// The stage at place `index` (0-based) of the vehicle file's list.
    pub fn at(index: usize) -> Stage {
        assert!(
            index < MAX_STAGES,
            "stage index {index} beyond {MAX_STAGES} stages"
        );
        Stage(index as u8)
    }
    /// The stage's place in the vehicle file's list (0-based).
    pub fn index(self) -> usize {
        self.0 as usize
    }
    /// Stage number as an integer (1, 2, ...), for outputs.
    pub fn number(self) -> u8 {
        self.0 + 1
    }
    /// The stage that burns after this one.
    pub fn next(self) -> Stage {
        Stage::at(self.index() + 1)
    }
}

/// The vehicle's physical parameters. `Vehicle::default()` is the paper's nominal vehicle;
/// every field a dispersion may vary is a plain scale or value here.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Vehicle {
    /// The vehicle as its file describes it (vehicles/als.toml by default); outputs record its
    /// name and content hash, not its numbers.
    #[serde(skip)]
    pub def: &'static VehicleDef,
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
        Vehicle::of(VehicleDef::als())
    }
}

impl Vehicle {
    /// The nominal vehicle of the definition `def` (every scale 1, its own moment arm).
    pub fn of(def: &'static VehicleDef) -> Self {
        Vehicle {
            def,
            iyy_scale: 1.0,
            cl_scale: 1.0,
            cd_scale: 1.0,
            cm_scale: 1.0,
            density_scale: 1.0,
            moment_arm: def.stages[0].moment_arm,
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
        /// Nozzle exit area per engine \[m^2\].
        pub exit_area: R,
        /// Reference area S \[m^2\] and length cbar \[m\].
        pub s_ref: R,
        pub cbar: R,
        /// Iyy fit: A / m_t \[m^2\] and B \[kg m^2\] (Iyy = A m / m_t + B, paper 2.1); 0 for
        /// a stage with a table.
        pub iyy_per_mass: R,
        pub iyy_b: R,
        /// The stage's pitch-inertia table in `inertia_tables` (-1: the linear fit).
        pub iyy_table: R,
        /// The stage's aerodynamic table in `aero_tables` (-1: Appendix A's model).
        pub aero: R,
        /// The stage's bound on |dC_M/d alpha| \[1/deg\]: per_mach |M| + constant
        /// (aero::moment_slope_bound).
        pub cm_slope_per_mach: R,
        pub cm_slope_0: R,
        /// The planet (the same for every run and stage).
        pub planet: &'static Planet,
        /// The atmosphere (the same for every run and stage).
        pub atmosphere: &'static AtmosphereModel,
        /// The vehicle's aerodynamic tables (the same for every run and stage).
        pub aero_tables: &'static AeroTables,
        /// The vehicle's pitch-inertia tables (the same for every run and stage).
        pub inertia_tables: &'static InertiaTables,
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
    /// 1 where the flight condition lies outside the stage's aerodynamic table at a dynamic
    /// pressure the table does not let it clamp (aero_table), else 0.
    pub outside: R,
}

impl Vehicle {
    /// Per-engine vacuum thrust in `stage` \[N\].
    pub(crate) fn tvac(&self, stage: Stage) -> f64 {
        self.def.stage(stage.index()).tvac * self.thrust_scale
    }

    /// Exhaust velocity in `stage` \[m/s\].
    pub fn exhaust_velocity(&self, stage: Stage) -> f64 {
        self.def.stage(stage.index()).exhaust_velocity * self.exhaust_velocity_scale
    }

    /// Propellant mass flow of a stage \[kg/s\], positive (paper eq. 2.1e).
    pub fn mass_flow(&self, stage: Stage) -> f64 {
        let s = self.def.stage(stage.index());
        propulsion::mass_flow(s.engines, self.tvac(stage), self.exhaust_velocity(stage))
    }

    /// The normalising scales of the vehicle's optimal-control problem (paper ch. 3).
    pub fn scales(&self) -> super::scales::Scales {
        super::scales::Scales::of(self.def)
    }

    /// The vehicle in `stage`, for one run.
    #[inline]
    pub fn in_stage(&self, stage: Stage) -> StageVehicle<f64> {
        let s = self.def.stage(stage.index());
        let (iyy_per_mass, iyy_b) = self.def.iyy_fit(stage.index());
        let (cm_slope_per_mach, cm_slope_0) =
            aero::stage_moment_slope_bound(self.def, stage.index());
        StageVehicle {
            iyy_scale: self.iyy_scale,
            cl_scale: self.cl_scale,
            cd_factor: s.drag_factor * self.cd_scale,
            cm_scale: self.cm_scale,
            density_scale: self.density_scale,
            tvac: self.tvac(stage),
            engines: s.engines,
            mass_flow: self.mass_flow(stage),
            arm: self.moment_arm,
            exit_area: s.exit_area,
            s_ref: s.s_ref,
            cbar: s.cbar,
            iyy_per_mass,
            iyy_b,
            iyy_table: self.def.iyy_table(stage.index()).map_or(-1.0, |i| i as f64),
            aero: s.aero_table.map_or(-1.0, |i| i as f64),
            cm_slope_per_mach,
            cm_slope_0,
            planet: &self.def.planet,
            atmosphere: &self.def.atmosphere,
            aero_tables: &self.def.aero,
            inertia_tables: &self.def.inertia,
        }
    }

    /// Pitch moment of inertia in `stage` \[kg m^2\]: Iyy = A m / m_t + B (paper 2.1) or the
    /// stage's table, times `iyy_scale`.
    pub fn iyy<R: Real>(&self, stage: Stage, m: R) -> R {
        iyy(&self.in_stage(stage), m)
    }

    /// C_L, C_D, C_M of `stage`'s aerodynamics at Mach `mach` and alpha `a_d` \[deg\], before
    /// the run's scales and the stage's drag factor (libm), with whether the point lies outside
    /// the stage's table.
    pub fn coefficients(&self, stage: Stage, mach: f64, a_d: f64) -> ([f64; 3], bool) {
        let v = self.in_stage(stage);
        let c = super::aero::coefficients::<f64, f64, Libm>(v.aero_tables, v.aero, mach, a_d);
        ([c.cl, c.cd, c.cm], c.outside > 0.0)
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

/// Pitch moment of inertia Iyy = (A m / m_t + B) x scale \[kg m^2\] (paper 2.1), or the
/// stage's table (model::pitch_inertia) x scale, of the vehicle `v` in its stage.
#[inline(always)]
pub(crate) fn iyy<R: ParamOps<P>, P: Copy>(v: &StageVehicle<P>, m: R) -> R {
    let linear = iyy_fit(v, m);
    if v.inertia_tables.tables.is_empty() {
        return linear * v.iyy_scale;
    }
    let index = R::splat(0.0) + v.iyy_table;
    v.inertia_tables.at(index, m, linear) * v.iyy_scale
}

/// The linear pitch-inertia fit Iyy = A m / m_t + B \[kg m^2\] (paper 2.1) of the vehicle `v`
/// in its stage, before the run's scale.
#[inline(always)]
pub(crate) fn iyy_fit<R: ParamOps<P>, P: Copy>(v: &StageVehicle<P>, m: R) -> R {
    m * v.iyy_per_mass + v.iyy_b
}

/// Forces and moment on the vehicle `v` at radius `r` \[m\], air-relative speed `speed`
/// \[m/s\] and angle of attack `alpha` \[rad\] (Appendix A; paper 2.1 for the thrust): the
/// vehicle's atmosphere and aerodynamics looked up (fit or table) at the flight condition,
/// then `forces_given`.
#[inline(always)]
pub fn forces<R: ParamOps<P>, P: Copy, K: Kernels<R>>(
    v: &StageVehicle<P>,
    r: R,
    speed: R,
    alpha: R,
) -> Forces<R> {
    let h_km = (r - v.planet.radius) * 1e-3;
    let atm = Atmosphere::of::<K>(v.atmosphere, h_km);
    let fc = flight_condition(v, atm.density, atm.sound_speed, speed, alpha);
    let c = aero::coefficients::<R, P, K>(v.aero_tables, v.aero, fc.mach, fc.alpha_deg);
    forces_given(v, &fc, &c)
}

/// The flight condition the aerodynamics are looked up at.
#[derive(Clone, Copy, Debug)]
pub struct FlightCondition<R> {
    pub sound_speed: R,
    /// Density and static pressure with the run's density scale.
    pub density: R,
    pub pressure: R,
    pub mach: R,
    /// Dynamic pressure qbar = rho V^2 / 2 \[Pa\].
    pub qbar: R,
    /// The angle of attack \[rad\] and in degrees (the coefficients' argument, R7).
    pub alpha: R,
    pub alpha_deg: R,
}

/// The flight condition of `v` in air of density `rho` \[kg/m^3\] and speed of sound
/// `sound_speed` \[m/s\] (before the run's density scale), at air-relative `speed` \[m/s\] and
/// angle of attack `alpha` \[rad\]: p = rho a^2 / gamma_air (Appendix A).
#[inline(always)]
pub fn flight_condition<R: ParamOps<P>, P: Copy>(
    v: &StageVehicle<P>,
    rho: R,
    sound_speed: R,
    speed: R,
    alpha: R,
) -> FlightCondition<R> {
    let p = super::atmosphere::pressure(rho, sound_speed);
    let rho = rho * v.density_scale;
    FlightCondition {
        sound_speed,
        density: rho,
        pressure: p * v.density_scale,
        mach: speed / sound_speed,
        qbar: rho * speed * speed * 0.5,
        alpha,
        alpha_deg: alpha * (180.0 / std::f64::consts::PI),
    }
}

/// The forces and moment on `v` at the flight condition `fc` with the stage's coefficients
/// `c` (before the run's scales and the stage's drag factor).
#[inline(always)]
pub fn forces_given<R: ParamOps<P>, P: Copy>(
    v: &StageVehicle<P>,
    fc: &FlightCondition<R>,
    c: &super::aero_table::Coefficients<R>,
) -> Forces<R> {
    let cl = c.cl * v.cl_scale;
    let cd = c.cd * v.cd_factor;
    let cm = c.cm * v.cm_scale;
    let qs = fc.qbar * v.s_ref;
    Forces {
        sound_speed: fc.sound_speed,
        density: fc.density,
        pressure: fc.pressure,
        mach: fc.mach,
        qbar: fc.qbar,
        cl,
        cd,
        cm,
        thrust: propulsion::thrust(v.engines, v.tvac, v.exit_area, fc.pressure),
        lift: qs * cl,
        drag: qs * cd,
        moment: qs * cm * v.cbar,
        alpha: fc.alpha,
        outside: R::select(fc.qbar.ge(c.clamp_below_qbar), c.outside, R::splat(0.0)),
    }
}
