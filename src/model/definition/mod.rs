//! The vehicle and its mission as a file describes them (`vehicles/*.toml`, docs/vehicle.md):
//! planet, atmosphere, aerodynamics, stages, the hand-over state, the target orbit and the
//! guidance settings. Read at run time; `vehicles/als.toml`, the paper's vehicle, is the
//! default everywhere. A definition is immutable once read and shared by every run that flies
//! it (`Vehicle::def`), so runs of different vehicles may fly side by side.

mod parse;

pub use parse::VehicleFileError;
pub(crate) use parse::GIMBAL_LIMIT_DEG;

pub use super::aero_table::{AeroTable, AeroTables};
pub use super::atmosphere::AtmosphereModel;
pub use super::atmosphere_table::AtmosphereTable;
pub use super::pitch_inertia::{InertiaTable, InertiaTables, PitchInertia};
pub use super::planet::Planet;
use serde::Serialize;
use std::path::Path;
use std::sync::OnceLock;

/// The text of the default vehicle, the paper's (compiled in so that an installed binary has it).
pub const ALS_TOML: &str = include_str!("../../../vehicles/als.toml");

/// One stage as it burns.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StageDef {
    /// Engines burning.
    pub engines: f64,
    /// Vacuum thrust per engine \[N\].
    pub tvac: f64,
    /// Exhaust velocity c \[m/s\] (mass flow N Tvac / c, paper eq. 2.1e).
    pub exhaust_velocity: f64,
    /// Nozzle exit area per engine Ae \[m^2\] (back-pressure loss p Ae).
    pub exit_area: f64,
    /// Stack mass at ignition \[kg\].
    pub ignition_mass: f64,
    /// Stack mass at burnout (separation) \[kg\]; `None` on the last stage when the file gives
    /// none (the propellant is then not limiting).
    pub burnout_mass: Option<f64>,
    /// Mass dropped at separation \[kg\] (0 on the last stage).
    pub dropped_mass: f64,
    /// Thrust moment arm l \[m\] (docs/model.md R3).
    pub moment_arm: f64,
    /// Reference area S \[m^2\].
    pub s_ref: f64,
    /// Reference length cbar \[m\].
    pub cbar: f64,
    /// Factor on C_D (the paper's stage 2 halves it).
    pub drag_factor: f64,
    /// Iyy over mass.
    pub pitch_inertia: PitchInertia,
    /// The stage's aerodynamics: Appendix A's analytic model (`None`, docs/model.md R2, R7) or
    /// the vehicle's table of this index (`VehicleDef::aero`).
    pub aero_table: Option<usize>,
}

/// The hand-over state at t0 (paper 2.1); pitch = flight-path angle, q0 per docs/model.md R8.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Initial {
    /// Radius \[m\].
    pub radius: f64,
    /// Speed \[m/s\].
    pub speed: f64,
    /// Flight-path angle \[deg\] (NaN while `flight_path` is `Optimal`: not yet chosen).
    pub flight_path_deg: f64,
    /// Where the flight-path angle comes from (left out of the content hash when `Given`).
    #[serde(skip_serializing_if = "FlightPath::is_given")]
    pub flight_path: FlightPath,
    /// Mass \[kg\].
    pub mass: f64,
    /// Whether the file gave the mass (`mass_kg`); without it the mass is stage 1's ignition
    /// mass. Not part of the content hash: the numbers are.
    #[serde(skip)]
    pub mass_given: bool,
}

/// Where the hand-over flight-path angle comes from (`initial.flight_path_deg`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FlightPath {
    /// The file's number.
    #[default]
    Given,
    /// `flight_path_deg = "optimal"`, not yet chosen: `ocp::hand_over::choose` solves for it.
    Optimal,
    /// Chosen by the optimum: gamma(t0) free, so lambda_gamma(t0) = 0 and alpha(t0) = 0.
    Chosen,
}

impl FlightPath {
    pub fn is_given(&self) -> bool {
        matches!(self, FlightPath::Given)
    }

    /// Whether the angle is still to be chosen by the optimum.
    pub fn is_unchosen(&self) -> bool {
        matches!(self, FlightPath::Optimal)
    }
}

/// The target orbit's perigee and apogee altitudes above the planet's radius \[m\], and where
/// on it the ascent inserts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Target {
    pub perigee_alt: f64,
    pub apogee_alt: f64,
    /// Where the ascent meets the orbit (left out of the content hash when `Optimal`, the
    /// paper's free insertion, so that files without the key keep their hash).
    #[serde(skip_serializing_if = "Insertion::is_optimal")]
    pub insertion: Insertion,
}

/// Where on the target orbit the ascent ends (`target.insertion` in a vehicle file).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Insertion {
    /// Wherever the final mass is largest: the true anomaly of insertion is an unknown of the
    /// optimum (the paper's terminal conditions a = a_f, e = e_f).
    #[default]
    Optimal,
    /// At the orbit's perigee (true anomaly 0, flight-path angle 0).
    Perigee,
    /// At this altitude above the planet's radius \[m\], climbing (true anomaly in [0, pi]).
    Altitude(f64),
}

impl Insertion {
    pub fn is_optimal(&self) -> bool {
        matches!(self, Insertion::Optimal)
    }

    /// The insertion in words, as outputs print it.
    pub fn describe(&self) -> String {
        match self {
            Insertion::Optimal => "optimal".into(),
            Insertion::Perigee => "perigee".into(),
            Insertion::Altitude(h) => format!("at {} km", crate::output::human(h / 1e3)),
        }
    }
}

/// The saturation allowance without `saturation_allowance_s` \[s\].
pub const DEFAULT_SATURATION_ALLOWANCE_S: f64 = 1.0;

fn is_default_saturation_allowance(s: &f64) -> bool {
    *s == DEFAULT_SATURATION_ALLOWANCE_S
}

/// A vehicle and its mission, as read from its file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VehicleDef {
    /// Short name (outputs and reports name the vehicle by it).
    pub name: String,
    /// One line saying what it is.
    pub description: String,
    /// Where its numbers come from.
    pub source: String,
    pub planet: Planet,
    pub atmosphere: AtmosphereModel,
    /// The aerodynamic tables the stages fly (`StageDef::aero_table`), and whether some stage
    /// flies Appendix A's model.
    pub aero: AeroTables,
    /// The pitch-inertia tables the stages use (`PitchInertia::Table`), and whether some stage
    /// uses the linear fit.
    pub inertia: InertiaTables,
    pub initial: Initial,
    pub target: Target,
    /// Gimbal limit \[deg\] (docs/model.md R9).
    pub gimbal_limit_deg: f64,
    /// Share of the stage-1 propellant burnt when the alpha constraint switches the commanded
    /// pitch to gamma (paper 7.4).
    pub alpha_switch_fraction: f64,
    /// Total time the gimbal command may sit at its limit before a run is flagged
    /// `gimbal_saturated` \[s\] (left out of the content hash at its default, 1 s).
    #[serde(skip_serializing_if = "is_default_saturation_allowance")]
    pub saturation_allowance_s: f64,
    /// m_t, the mass that normalises Iyy and the optimal-control problem (docs/model.md R5).
    pub normalising_mass: f64,
    /// The stages, in burning order.
    pub stages: Vec<StageDef>,
    /// The file it was read from (`<built-in>` for the compiled-in default).
    #[serde(skip)]
    pub file: String,
    /// The file's text as read (campaign parts carry it, so that a report reads the vehicle the
    /// runs flew, wherever the file is now).
    #[serde(skip)]
    pub text: String,
}

impl VehicleDef {
    /// Read and check a vehicle file; errors name file:line:column and the key.
    pub fn read(path: &Path) -> Result<VehicleDef, VehicleFileError> {
        let text = crate::located::read_user_file(path).map_err(|e| VehicleFileError {
            file: path.display().to_string(),
            line: 0,
            column: 0,
            key: String::new(),
            message: format!("cannot read the vehicle file: {e}"),
        })?;
        VehicleDef::parse(&text, &path.display().to_string())
    }

    /// Parse and check vehicle-file text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<VehicleDef, VehicleFileError> {
        parse::parse(text, file)
    }

    /// The paper's vehicle (`vehicles/als.toml`, compiled in), read once.
    pub fn als() -> &'static VehicleDef {
        static ALS: OnceLock<&'static VehicleDef> = OnceLock::new();
        ALS.get_or_init(|| {
            let d = VehicleDef::parse(ALS_TOML, "<built-in>/vehicles/als.toml")
                .expect("the compiled-in vehicles/als.toml is valid (tests/vehicle_file.rs)");
            Box::leak(Box::new(d))
        })
    }

    /// Read a vehicle file and keep it for the rest of the process (every `Vehicle` that flies
    /// it refers to it); a file with the same numbers as one kept before returns that one
    /// (`intern`).
    pub fn load(path: &Path) -> Result<&'static VehicleDef, VehicleFileError> {
        let d = VehicleDef::read(path)?;
        Ok(VehicleDef::intern(d))
    }

    /// Keep `d` for the rest of the process; a definition with the same numbers (the same
    /// content hash) kept before is returned instead, wherever its file was.
    pub fn intern(d: VehicleDef) -> &'static VehicleDef {
        static KEPT: std::sync::Mutex<Vec<&'static VehicleDef>> = std::sync::Mutex::new(Vec::new());
        let h = d.hash();
        if VehicleDef::als().hash() == h {
            return VehicleDef::als();
        }
        let mut kept = KEPT.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(k) = kept.iter().find(|k| k.hash() == h) {
            return k;
        }
        let k: &'static VehicleDef = Box::leak(Box::new(d));
        kept.push(k);
        k
    }

    /// `--vehicle FILE` as the commands take it: the file, or the paper's vehicle without one.
    pub fn from_option(path: Option<&Path>) -> anyhow::Result<&'static VehicleDef> {
        match path {
            None => Ok(VehicleDef::als()),
            Some(p) => Ok(VehicleDef::load(p)?),
        }
    }

    /// Content hash (FNV-1a 64 of the canonical JSON of every number and choice: comments and
    /// layout of the file do not change it), 16 hex digits.
    pub fn hash(&self) -> String {
        let json = serde_json::to_string(self).unwrap_or_default();
        format!("{:016x}", crate::output::fnv64(json.as_bytes()))
    }

    /// Stage `k` (0-based).
    pub fn stage(&self, k: usize) -> &StageDef {
        &self.stages[k]
    }

    /// The aerodynamic table of stage `k` (0-based), if it flies one.
    pub fn aero_table(&self, k: usize) -> Option<&AeroTable> {
        self.stages[k].aero_table.map(|i| &self.aero.tables[i])
    }

    /// The aerodynamic model in words (reports): `appendix_a`, `table`, or per stage.
    pub fn aero_model_name(&self) -> String {
        let names: Vec<&str> = self
            .stages
            .iter()
            .map(|s| {
                if s.aero_table.is_some() {
                    "table"
                } else {
                    "appendix_a"
                }
            })
            .collect();
        if names.iter().all(|n| *n == names[0]) {
            names[0].to_string()
        } else {
            names.join(" / ")
        }
    }

    /// The aerodynamics in a sentence, with the rule outside a table (reports).
    pub fn aero_description(&self) -> String {
        let stage = |k: usize| match self.aero_table(k) {
            None => format!("stage {}: Appendix A's model", k + 1),
            Some(t) => format!(
                "stage {}: table over Mach {} to {} x alpha {} to {} deg, bicubic (C1); \
                outside it {}",
                k + 1,
                t.mach[0],
                t.mach[t.mach.len() - 1],
                t.alpha_deg[0],
                t.alpha_deg[t.alpha_deg.len() - 1],
                if t.clamp_below_qbar_pa > 0.0 {
                    format!(
                        "the nearest edge's coefficients below {} Pa of dynamic pressure, \
                        status out_of_table at or above it",
                        t.clamp_below_qbar_pa
                    )
                } else {
                    "a run ends with status out_of_table".to_string()
                }
            ),
        };
        (0..self.stages.len())
            .map(stage)
            .collect::<Vec<_>>()
            .join("; ")
    }

    /// The Iyy fit of stage `k` (0-based) as the right-hand side reads it: (A / m_t, B),
    /// Iyy = A m / m_t + B (paper 2.1); (0, 0) for a stage with a table.
    pub fn iyy_fit(&self, k: usize) -> (f64, f64) {
        match self.stages[k].pitch_inertia {
            PitchInertia::Linear { a, b } => (a / self.normalising_mass, b),
            PitchInertia::Table { .. } => (0.0, 0.0),
        }
    }

    /// The inertia table of stage `k` (0-based), if it has one.
    pub fn iyy_table(&self, k: usize) -> Option<usize> {
        match self.stages[k].pitch_inertia {
            PitchInertia::Linear { .. } => None,
            PitchInertia::Table { table } => Some(table),
        }
    }

    /// The nominal Iyy of stage `k` (0-based) at mass `m` \[kg\] \[kg m^2\].
    pub fn iyy(&self, k: usize, m: f64) -> f64 {
        match self.stages[k].pitch_inertia {
            PitchInertia::Linear { .. } => {
                let (per_mass, b) = self.iyy_fit(k);
                m * per_mass + b
            }
            PitchInertia::Table { table } => self.inertia.tables[table].value(m),
        }
    }

    /// The target orbit's semi-major axis and eccentricity: a_f = Re + (hp + ha)/2,
    /// e_f = (ha - hp)/(2 a_f) (docs/model.md).
    pub fn target_orbit(&self) -> super::orbit::OrbitElements {
        let (hp, ha) = (self.target.perigee_alt, self.target.apogee_alt);
        let a = self.planet.radius + 0.5 * (hp + ha);
        let e = (ha - hp) / (2.0 * a);
        super::orbit::OrbitElements {
            a,
            e,
            perigee_alt: hp,
            apogee_alt: ha,
        }
    }

    /// Stack mass at the first separation \[kg\] (the paper's m_s-).
    pub fn staging_mass(&self) -> f64 {
        self.stages[0].burnout_mass.unwrap_or(0.0)
    }

    /// The last stage's burnout mass \[kg\]: below it the propellant is gone (-inf where the
    /// file gives none).
    pub fn empty_mass(&self) -> f64 {
        self.stages
            .last()
            .and_then(|s| s.burnout_mass)
            .unwrap_or(f64::NEG_INFINITY)
    }

    /// The separations, in order: for every stage but the last, the stack mass at its burnout
    /// and the mass it drops \[kg\] (paper 2.1: 936 518 and 98 582 kg for the ALS).
    pub fn separations(&self) -> Vec<[f64; 2]> {
        let n = self.stages.len();
        self.stages[..n - 1]
            .iter()
            .map(|s| {
                [
                    s.burnout_mass
                        .expect("a stage that separates has a burnout mass (parse checks)"),
                    s.dropped_mass,
                ]
            })
            .collect()
    }

    /// The whole burn from the hand-over mass to the last stage's burnout mass at the stages'
    /// vacuum mass flows \[s\] (None where the last stage gives no burnout mass).
    pub fn burn_time(&self) -> Option<f64> {
        let empty = self.empty_mass();
        if !(empty > 0.0) {
            return None;
        }
        let n = self.stages.len();
        let mut m = self.initial.mass;
        let mut t = 0.0;
        for (k, s) in self.stages.iter().enumerate() {
            let burnout = if k + 1 < n { s.burnout_mass? } else { empty };
            let mdot = crate::model::propulsion::mass_flow(s.engines, s.tvac, s.exhaust_velocity);
            t += (m - burnout) / mdot;
            m = burnout - s.dropped_mass;
        }
        Some(t)
    }

    /// The stage that burns last (the one that reaches orbit).
    pub fn last_stage(&self) -> super::Stage {
        super::Stage::at(self.stages.len() - 1)
    }

    /// Thrust-to-weight at the hand-over, judged from the hand-over state: the thrust at the
    /// hand-over altitude's pressure against the weight in the gravity there less the relief
    /// of the horizontal speed, m (mu / r^2 - (V cos gamma)^2 / r). Returns it with the
    /// thrust and the weight \[N\].
    pub fn hand_over_thrust_to_weight(&self) -> (f64, f64, f64) {
        let s = &self.stages[0];
        let r = self.initial.radius;
        let h_km = (r - self.planet.radius) / 1e3;
        let p = self.atmosphere.at(h_km).pressure;
        let thrust = crate::model::propulsion::thrust(s.engines, s.tvac, s.exit_area, p);
        // An angle still to be chosen counts as vertical: no relief from the horizontal speed.
        let gamma = if self.initial.flight_path.is_unchosen() {
            90.0
        } else {
            self.initial.flight_path_deg
        };
        let vh = self.initial.speed * gamma.to_radians().cos();
        let weight = self.initial.mass * (self.planet.mu / (r * r) - vh * vh / r);
        (thrust / weight, thrust, weight)
    }

    /// The hand-over state x0 = (r, phi, V, gamma, m, theta, q), theta0 = gamma0 and
    /// q0 = -V0 cos(gamma0) / r0 so that theta-dot = 0 (docs/model.md R8).
    pub fn initial_state(&self) -> [f64; 7] {
        let i = &self.initial;
        let g0 = i.flight_path_deg.to_radians();
        [
            i.radius,
            0.0,
            i.speed,
            g0,
            i.mass,
            g0,
            -i.speed * g0.cos() / i.radius,
        ]
    }
}

impl Default for &'static VehicleDef {
    fn default() -> Self {
        VehicleDef::als()
    }
}
