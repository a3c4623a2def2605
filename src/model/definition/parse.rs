//! Reading a vehicle file: the TOML as written (spans kept), then every value checked, each
//! error located (file:line:column and the key) before anything is flown or written.

use super::*;
use serde::de::{self, Deserializer, Visitor};
use serde::Deserialize;
use toml::Spanned;

/// A vehicle file that cannot be flown: where, which key, why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", self.located())]
pub struct VehicleFileError {
    pub file: String,
    /// 1-based; 0 where there is no location (the file could not be read).
    pub line: usize,
    pub column: usize,
    /// The key, dotted (`stage.2.burnout_mass_kg`).
    pub key: String,
    pub message: String,
}

impl VehicleFileError {
    fn located(&self) -> String {
        crate::located::located(&self.file, self.line, self.column, &self.key, &self.message)
    }
}

/// A number as TOML writes it: integer or float.
#[derive(Clone, Copy, Debug)]
struct Num(f64);

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Num, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Num;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number")
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<Num, E> {
                Ok(Num(x))
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<Num, E> {
                Ok(Num(x as f64))
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> Result<Num, E> {
                Ok(Num(x as f64))
            }
        }
        d.deserialize_any(V)
    }
}

type N = Spanned<Num>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVehicle {
    name: Spanned<String>,
    #[serde(default)]
    description: String,
    #[serde(default)]
    source: String,
    planet: Spanned<RawPlanet>,
    atmosphere: Spanned<RawAtmosphere>,
    aerodynamics: Spanned<RawAero>,
    initial: Spanned<RawInitial>,
    target: Spanned<RawTarget>,
    guidance: Spanned<RawGuidance>,
    stage: Spanned<Vec<Spanned<RawStage>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlanet {
    radius_m: N,
    surface_gravity_mps2: Option<N>,
    mu_m3ps2: Option<N>,
}

/// `[aerodynamics]` (of the vehicle, or of one stage): Appendix A's model, or a table over
/// Mach x alpha (one row of each coefficient per Mach knot).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAero {
    model: Spanned<String>,
    mach: Option<Spanned<Vec<N>>>,
    alpha_deg: Option<Spanned<Vec<N>>>,
    cl: Option<Spanned<Vec<Spanned<Vec<N>>>>>,
    cd: Option<Spanned<Vec<Spanned<Vec<N>>>>>,
    cm: Option<Spanned<Vec<Spanned<Vec<N>>>>>,
    clamp_below_qbar_pa: Option<N>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAtmosphere {
    model: Spanned<String>,
    altitude_km: Option<Spanned<Vec<N>>>,
    density_kgpm3: Option<Spanned<Vec<N>>>,
    sound_speed_mps: Option<Spanned<Vec<N>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInitial {
    radius_m: Option<N>,
    altitude_m: Option<N>,
    speed_mps: N,
    flight_path_deg: Spanned<toml::Value>,
    mass_kg: Option<N>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTarget {
    perigee_altitude_m: N,
    apogee_altitude_m: N,
    insertion: Option<Spanned<String>>,
    insertion_altitude_m: Option<N>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGuidance {
    gimbal_limit_deg: N,
    alpha_switch_fraction: Option<N>,
    normalising_mass_kg: Option<N>,
    saturation_allowance_s: Option<N>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStage {
    engines: N,
    vacuum_thrust_per_engine_n: N,
    exhaust_velocity_mps: Option<N>,
    vacuum_isp_s: Option<N>,
    nozzle_exit_area_per_engine_m2: N,
    ignition_mass_kg: N,
    burnout_mass_kg: Option<N>,
    propellant_mass_kg: Option<N>,
    dropped_mass_kg: Option<N>,
    thrust_moment_arm_m: N,
    reference_area_m2: N,
    reference_length_m: N,
    #[serde(default)]
    drag_factor: Option<N>,
    pitch_inertia: Spanned<RawInertia>,
    aerodynamics: Option<Spanned<RawAero>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInertia {
    model: Spanned<String>,
    a_kgm2: Option<N>,
    b_kgm2: Option<N>,
    mass_kg: Option<Spanned<Vec<N>>>,
    iyy_kgm2: Option<Spanned<Vec<N>>>,
}

/// The alpha constraint's switch without `alpha_switch_fraction`: the paper's (7.4). A
/// one-stage vehicle has no switch and needs no value.
const DEFAULT_ALPHA_SWITCH_FRACTION: f64 = 0.95;
/// Standard gravity, for a vacuum Isp given in seconds \[m/s^2\].
const STANDARD_GRAVITY: f64 = 9.80665;
/// The top of the paper's atmosphere fit's validity, for the target check \[m\] (the density
/// there is below 1e-9 of sea level).
const ATMOSPHERE_TOP_M: f64 = 120_000.0;
/// The most stages ascentmc flies (model::MAX_STAGES).
const STAGES_FLOWN: usize = crate::model::MAX_STAGES;
/// Mass bookkeeping between stages: ignition = previous burnout - dropped, to this many kg.
const MASS_TOL_KG: f64 = 1e-3;

/// The gimbal limit's domain \[deg\] (`guidance.gimbal_limit_deg`, and a run's
/// `--gimbal-limit-deg`): an engine that swivels less than 0.1 deg cannot steer a launcher
/// (gimbals travel 2-10 deg); past 90 deg the thrust points backwards.
pub(crate) const GIMBAL_LIMIT_DEG: Domain = Domain {
    lo: 0.1,
    hi: 90.0,
    unit: "deg",
    why: "an engine swivelling less cannot steer a launcher; gimbals travel 2-10 deg",
};

/// A key's physical domain: the values a real vehicle or planet can have, and why
/// (docs/vehicle.md states each beside its key). A value outside is a typing error or a unit
/// slip, refused before it reaches a solver.
pub(crate) struct Domain {
    pub lo: f64,
    pub hi: f64,
    pub unit: &'static str,
    pub why: &'static str,
}

impl Domain {
    /// `x` itself, or the message saying the domain and its reason.
    pub(crate) fn check(&self, x: f64) -> Result<f64, String> {
        if (self.lo..=self.hi).contains(&x) {
            return Ok(x);
        }
        let h = |v: f64| {
            let n = crate::output::human(v);
            if self.unit.is_empty() {
                n
            } else {
                format!("{n} {}", self.unit)
            }
        };
        Err(format!(
            "{} is outside {} to {} ({})",
            h(x),
            h(self.lo),
            h(self.hi),
            self.why
        ))
    }
}

/// The planet's radius.
const PLANET_RADIUS: Domain = Domain {
    lo: 1e5,
    hi: 1e8,
    unit: "m",
    why: "a body under 100 km has an escape speed of tens of m/s and needs no booster; no \
          planet is larger than 100 000 km (Jupiter: 71 492 km)",
};
/// The planet's surface gravity.
const SURFACE_GRAVITY: Domain = Domain {
    lo: 0.01,
    hi: 100.0,
    unit: "m/s^2",
    why: "from the smallest moons to four times Jupiter's 24.8 m/s^2",
};
/// A length of the vehicle (thrust moment arm, aerodynamic reference length).
const LENGTH: Domain = Domain {
    lo: 0.01,
    hi: 1000.0,
    unit: "m",
    why: "a launcher's lengths lie between 1 cm and 1 km",
};
/// The aerodynamic reference area.
const AREA: Domain = Domain {
    lo: 1e-4,
    hi: 1e4,
    unit: "m^2",
    why: "a launcher's cross-section lies between 1 cm^2 and a body 100 m across",
};
/// The drag factor (a multiplier on C_D).
const DRAG_FACTOR: Domain = Domain {
    lo: 0.0,
    hi: 100.0,
    unit: "",
    why: "a multiplier on the drag coefficient; beyond 100 it is no longer the vehicle's",
};
/// A stage's ignition mass.
const STAGE_MASS: Domain = Domain {
    lo: 1.0,
    hi: 1e7,
    unit: "kg",
    why: "from a 1 kg kick stage to 10 000 t, twice the heaviest launcher built",
};
/// One engine's vacuum thrust.
const ENGINE_THRUST: Domain = Domain {
    lo: 1e-3,
    hi: 1e8,
    unit: "N",
    why: "up to 100 MN, over ten times the largest engine flown (F-1: 7.8 MN)",
};
/// The largest |C_L|, |C_D| or |C_M| an aerodynamic table may hold.
const AERO_COEFFICIENT_MAX: f64 = 100.0;
/// The pitch inertia against m l^2 / 3, a uniform rod of twice the thrust moment arm (the arm
/// runs from the centre of mass to the gimbal, about half the vehicle's length).
const IYY_RATIO: (f64, f64) = (1e-3, 1e3);
/// The target orbit's largest eccentricity: beyond it the orbit is an escape in all but name
/// (a geostationary transfer orbit has 0.73, a Molniya orbit 0.74).
const MAX_TARGET_ECCENTRICITY: f64 = 0.9;
/// The farthest a target or hand-over may be, in planet radii: beyond it the planet's gravity
/// is not the only one that counts (the Moon is at 60 Earth radii).
const MAX_RADII: f64 = 100.0;

struct Src<'a> {
    text: &'a str,
    file: &'a str,
}

impl Src<'_> {
    fn err(&self, span: std::ops::Range<usize>, key: &str, message: String) -> VehicleFileError {
        let (line, column) = line_col(self.text, span.start);
        VehicleFileError {
            file: self.file.to_string(),
            line,
            column,
            key: key.to_string(),
            message,
        }
    }

    /// A value that must be finite and positive (or non-negative with `zero_ok`).
    fn num(&self, n: &N, key: &str, zero_ok: bool) -> Result<f64, VehicleFileError> {
        let x = n.get_ref().0;
        if !x.is_finite() {
            return Err(self.err(n.span(), key, format!("must be finite, got {x}")));
        }
        if x < 0.0 || (!zero_ok && x == 0.0) {
            let want = if zero_ok { "non-negative" } else { "positive" };
            return Err(self.err(n.span(), key, format!("must be {want}, got {x}")));
        }
        Ok(x)
    }

    /// A value that must be finite (either sign).
    fn finite(&self, n: &N, key: &str) -> Result<f64, VehicleFileError> {
        let x = n.get_ref().0;
        if !x.is_finite() {
            return Err(self.err(n.span(), key, format!("must be finite, got {x}")));
        }
        Ok(x)
    }

    /// A positive value within its key's physical domain, or the key's error with the reason.
    fn within(&self, n: &N, key: &str, d: &Domain) -> Result<f64, VehicleFileError> {
        let x = self.num(n, key, false)?;
        d.check(x).map_err(|m| self.err(n.span(), key, m))
    }

    fn opt(
        &self,
        n: &Option<N>,
        key: &str,
        zero_ok: bool,
    ) -> Result<Option<f64>, VehicleFileError> {
        n.as_ref().map(|n| self.num(n, key, zero_ok)).transpose()
    }
}

use crate::located::line_col;

/// `VehicleDef::parse`.
pub(super) fn parse(text: &str, file: &str) -> Result<VehicleDef, VehicleFileError> {
    let src = Src { text, file };
    let raw: RawVehicle = toml::from_str(text).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        if let Some(m) = crate::located::missing_key(text, span.clone(), e.message()) {
            let mut err = src.err(span, &m.key, m.message);
            if m.top {
                err.line = 0;
            }
            return err;
        }
        src.err(
            span.clone(),
            &crate::located::key_on_line(text, span.start, "(vehicle)"),
            crate::located::plain_message(e.message()),
        )
    })?;
    if raw.name.get_ref().trim().is_empty() {
        return Err(src.err(raw.name.span(), "name", "must not be empty".into()));
    }
    let planet = parse_planet(&src, &raw.planet)?;
    let atmosphere = parse_atmosphere(&src, &raw.atmosphere)?;
    let vehicle_aero = parse_aero(&src, &raw.aerodynamics, "aerodynamics")?;
    let mut inertia = InertiaTables::default();
    let mut stages = parse_stages(&src, &raw.stage, &mut inertia)?;
    let aero = assign_aero(&src, &raw.stage, vehicle_aero, &mut stages)?;
    let initial = parse_initial(&src, &raw.initial, &planet, &stages)?;
    let target = parse_target(&src, &raw.target, &planet)?;
    let g = raw.guidance.get_ref();
    let gimbal_limit_deg = src.num(&g.gimbal_limit_deg, "guidance.gimbal_limit_deg", false)?;
    GIMBAL_LIMIT_DEG
        .check(gimbal_limit_deg)
        .map_err(|m| src.err(g.gimbal_limit_deg.span(), "guidance.gimbal_limit_deg", m))?;
    let alpha_switch_fraction = src
        .opt(
            &g.alpha_switch_fraction,
            "guidance.alpha_switch_fraction",
            false,
        )?
        .unwrap_or(DEFAULT_ALPHA_SWITCH_FRACTION);
    if alpha_switch_fraction > 1.0 {
        return Err(src.err(
            g.alpha_switch_fraction.as_ref().unwrap().span(),
            "guidance.alpha_switch_fraction",
            format!("is a share of the stage-1 propellant, in (0, 1]; got {alpha_switch_fraction}"),
        ));
    }
    let saturation_allowance_s = src
        .opt(
            &g.saturation_allowance_s,
            "guidance.saturation_allowance_s",
            true,
        )?
        .unwrap_or(DEFAULT_SATURATION_ALLOWANCE_S);
    let normalising_mass = src
        .opt(
            &g.normalising_mass_kg,
            "guidance.normalising_mass_kg",
            false,
        )?
        .unwrap_or(stages[0].ignition_mass);
    if let PitchInertia::Table { table } = stages[0].pitch_inertia {
        let iyy = inertia.tables[table].value(normalising_mass);
        if iyy <= 0.0 {
            return Err(src.err(
                raw.stage.get_ref()[0].get_ref().pitch_inertia.span(),
                "stage.1.pitch_inertia",
                format!("Iyy at the normalising mass {normalising_mass} kg (the reference inertia, docs/model.md R5) is {iyy} kg m^2 by the table's end slope; it must be positive"),
            ));
        }
    }
    let def = VehicleDef {
        name: raw.name.get_ref().clone(),
        description: raw.description.clone(),
        source: raw.source.clone(),
        planet,
        atmosphere,
        aero,
        initial,
        target,
        gimbal_limit_deg,
        alpha_switch_fraction,
        saturation_allowance_s,
        normalising_mass,
        stages,
        inertia,
        file: file.to_string(),
        text: text.to_string(),
    };
    check_lift_off(&src, &raw, &def)?;
    check_pitch_inertia(&src, &raw, &def)?;
    Ok(def)
}

fn unknown_model(
    src: &Src,
    s: &Spanned<String>,
    key: &str,
    got: &str,
    known: &str,
) -> VehicleFileError {
    src.err(
        s.span(),
        key,
        format!("unknown model \"{got}\"; known: {known}"),
    )
}

/// `[atmosphere]`: the paper's fit, the US 1976 standard, or the file's own table (altitudes
/// strictly increasing, densities and speeds of sound finite and positive, as many of each).
fn parse_atmosphere(
    src: &Src,
    a: &Spanned<RawAtmosphere>,
) -> Result<AtmosphereModel, VehicleFileError> {
    let r = a.get_ref();
    let model = r.model.get_ref().as_str();
    let has_table =
        r.altitude_km.is_some() || r.density_kgpm3.is_some() || r.sound_speed_mps.is_some();
    if model != "table" && has_table {
        return Err(src.err(
            a.span(),
            "atmosphere",
            format!("altitude_km, density_kgpm3 and sound_speed_mps belong to model = \"table\", not \"{model}\""),
        ));
    }
    match model {
        "paper" => Ok(AtmosphereModel::Paper),
        "us1976" => Ok(AtmosphereModel::Us1976 {
            table: AtmosphereTable::us1976(),
        }),
        "table" => {
            let column = |c: &Option<Spanned<Vec<N>>>,
                          key: &str|
             -> Result<Vec<f64>, VehicleFileError> {
                let Some(c) = c else {
                    return Err(src.err(a.span(), &format!("atmosphere.{key}"), "missing: model = \"table\" needs altitude_km, density_kgpm3 and sound_speed_mps".into()));
                };
                c.get_ref()
                    .iter()
                    .enumerate()
                    .map(|(i, x)| {
                        src.num(x, &format!("atmosphere.{key}[{i}]"), key == "altitude_km")
                    })
                    .collect()
            };
            let h = column(&r.altitude_km, "altitude_km")?;
            let rho = column(&r.density_kgpm3, "density_kgpm3")?;
            let snd = column(&r.sound_speed_mps, "sound_speed_mps")?;
            let span = r.altitude_km.as_ref().map(|c| c.span()).unwrap_or(a.span());
            if h.len() < 2 || rho.len() != h.len() || snd.len() != h.len() {
                return Err(src.err(span, "atmosphere.altitude_km", format!("the table needs at least two rows and as many densities and speeds of sound as altitudes (got {}, {}, {})", h.len(), rho.len(), snd.len())));
            }
            if let Some(i) = (1..h.len()).find(|&i| h[i] <= h[i - 1]) {
                let at = r
                    .altitude_km
                    .as_ref()
                    .map(|c| c.get_ref()[i].span())
                    .unwrap_or(span);
                return Err(src.err(
                    at,
                    &format!("atmosphere.altitude_km[{i}]"),
                    format!(
                        "altitudes must be strictly increasing: {} after {}",
                        h[i],
                        h[i - 1]
                    ),
                ));
            }
            Ok(AtmosphereModel::Table {
                table: AtmosphereTable::from_samples(&h, &rho, &snd),
            })
        }
        other => Err(unknown_model(
            src,
            &r.model,
            "atmosphere.model",
            other,
            "\"paper\", \"us1976\", \"table\"",
        )),
    }
}

/// The index of `t` in `tables`, added if no equal table is there (a table several stages
/// share is stored once).
fn stored_once<T: PartialEq>(tables: &mut Vec<T>, t: T) -> usize {
    match tables.iter().position(|x| *x == t) {
        Some(i) => i,
        None => {
            tables.push(t);
            tables.len() - 1
        }
    }
}

/// Each stage's aerodynamics: its own `[stage.aerodynamics]`, else the vehicle's; equal tables
/// are kept once.
fn assign_aero(
    src: &Src,
    raw: &Spanned<Vec<Spanned<RawStage>>>,
    vehicle: Option<AeroTable>,
    stages: &mut [StageDef],
) -> Result<AeroTables, VehicleFileError> {
    let mut aero = AeroTables::default();
    for (k, (st, r)) in stages.iter_mut().zip(raw.get_ref()).enumerate() {
        let own = match &r.get_ref().aerodynamics {
            Some(a) => parse_aero(src, a, &format!("stage.{}.aerodynamics", k + 1))?,
            None => vehicle.clone(),
        };
        st.aero_table = own.map(|t| stored_once(&mut aero.tables, t));
        aero.appendix_a |= st.aero_table.is_none();
    }
    Ok(aero)
}

/// One `[aerodynamics]` table: `None` for Appendix A's model, else the checked table (knots
/// strictly increasing, Mach non-negative, one row per Mach knot with a value per alpha knot,
/// every value finite, C_D non-negative).
fn parse_aero(
    src: &Src,
    a: &Spanned<RawAero>,
    at: &str,
) -> Result<Option<AeroTable>, VehicleFileError> {
    let r = a.get_ref();
    let model = r.model.get_ref().as_str();
    let has_table = r.mach.is_some()
        || r.alpha_deg.is_some()
        || r.cl.is_some()
        || r.cd.is_some()
        || r.cm.is_some()
        || r.clamp_below_qbar_pa.is_some();
    match model {
        "appendix_a" if has_table => Err(src.err(
            a.span(),
            at,
            "mach, alpha_deg, cl, cd, cm and clamp_below_qbar_pa belong to model = \"table\", not \"appendix_a\"".into(),
        )),
        "appendix_a" => Ok(None),
        "table" => {
            let missing = |key: &str| {
                src.err(
                    a.span(),
                    &format!("{at}.{key}"),
                    "missing: model = \"table\" needs mach, alpha_deg, cl, cd and cm".into(),
                )
            };
            let knots = |c: &Option<Spanned<Vec<N>>>, key: &str, signed: bool| {
                let c = c.as_ref().ok_or_else(|| missing(key))?;
                let v = c
                    .get_ref()
                    .iter()
                    .enumerate()
                    .map(|(i, x)| {
                        let key = format!("{at}.{key}[{i}]");
                        if signed {
                            src.finite(x, &key)
                        } else {
                            src.num(x, &key, true)
                        }
                    })
                    .collect::<Result<Vec<f64>, _>>()?;
                if v.len() < 2 {
                    return Err(src.err(
                        c.span(),
                        &format!("{at}.{key}"),
                        format!("the table needs at least two knots, got {}", v.len()),
                    ));
                }
                if let Some(i) = (1..v.len()).find(|&i| v[i] <= v[i - 1]) {
                    return Err(src.err(
                        c.get_ref()[i].span(),
                        &format!("{at}.{key}[{i}]"),
                        format!(
                            "knots must be strictly increasing: {} after {}",
                            v[i],
                            v[i - 1]
                        ),
                    ));
                }
                Ok(v)
            };
            let mach = knots(&r.mach, "mach", false)?;
            let alpha = knots(&r.alpha_deg, "alpha_deg", true)?;
            let grid = |c: &Option<Spanned<Vec<Spanned<Vec<N>>>>>, key: &str| {
                let c = c.as_ref().ok_or_else(|| missing(key))?;
                if c.get_ref().len() != mach.len() {
                    return Err(src.err(
                        c.span(),
                        &format!("{at}.{key}"),
                        format!(
                            "needs one row per Mach knot: {} rows for {} Mach knots",
                            c.get_ref().len(),
                            mach.len()
                        ),
                    ));
                }
                c.get_ref()
                    .iter()
                    .enumerate()
                    .map(|(i, row)| {
                        if row.get_ref().len() != alpha.len() {
                            return Err(src.err(
                                row.span(),
                                &format!("{at}.{key}[{i}]"),
                                format!(
                                    "needs one value per alpha knot: {} values for {} alpha knots",
                                    row.get_ref().len(),
                                    alpha.len()
                                ),
                            ));
                        }
                        row.get_ref()
                            .iter()
                            .enumerate()
                            .map(|(j, x)| {
                                let k = format!("{at}.{key}[{i}][{j}]");
                                let v = if key == "cd" {
                                    src.num(x, &k, true)?
                                } else {
                                    src.finite(x, &k)?
                                };
                                if v.abs() > AERO_COEFFICIENT_MAX {
                                    return Err(src.err(
                                        x.span(),
                                        &k,
                                        format!(
                                            "{} is beyond +-{AERO_COEFFICIENT_MAX} (a launcher's \
                                            coefficients are of order 1 to 10 over any Mach and \
                                            alpha; this is a typing or unit error)",
                                            crate::output::human(v)
                                        ),
                                    ));
                                }
                                Ok(v)
                            })
                            .collect()
                    })
                    .collect::<Result<Vec<Vec<f64>>, _>>()
            };
            let (cl, cd, cm) = (grid(&r.cl, "cl")?, grid(&r.cd, "cd")?, grid(&r.cm, "cm")?);
            let floor = src
                .opt(
                    &r.clamp_below_qbar_pa,
                    &format!("{at}.clamp_below_qbar_pa"),
                    true,
                )?
                .unwrap_or(0.0);
            Ok(Some(AeroTable::new(mach, alpha, cl, cd, cm, floor)))
        }
        other => Err(unknown_model(
            src,
            &r.model,
            &format!("{at}.model"),
            other,
            "\"appendix_a\", \"table\"",
        )),
    }
}

fn parse_planet(src: &Src, p: &Spanned<RawPlanet>) -> Result<Planet, VehicleFileError> {
    let r = p.get_ref();
    let radius = src.within(&r.radius_m, "planet.radius_m", &PLANET_RADIUS)?;
    let g0 = match (&r.surface_gravity_mps2, &r.mu_m3ps2) {
        (Some(g), None) => src.within(g, "planet.surface_gravity_mps2", &SURFACE_GRAVITY)?,
        (None, Some(mu)) => {
            let g0 = src.num(mu, "planet.mu_m3ps2", false)? / (radius * radius);
            SURFACE_GRAVITY.check(g0).map_err(|m| {
                src.err(
                    mu.span(),
                    "planet.mu_m3ps2",
                    format!("the surface gravity mu / radius^2: {m}"),
                )
            })?
        }
        _ => {
            return Err(src.err(
                p.span(),
                "planet",
                "give exactly one of surface_gravity_mps2 and mu_m3ps2".into(),
            ));
        }
    };
    Ok(Planet {
        radius,
        g0,
        mu: g0 * radius * radius,
    })
}

fn parse_stages(
    src: &Src,
    raw: &Spanned<Vec<Spanned<RawStage>>>,
    inertia: &mut InertiaTables,
) -> Result<Vec<StageDef>, VehicleFileError> {
    let n = raw.get_ref().len();
    if !(1..=STAGES_FLOWN).contains(&n) {
        return Err(src.err(
            raw.span(),
            "stage",
            format!(
                "ascentmc flies vehicles of 1 to {STAGES_FLOWN} stages; this file has {n} \
                 [[stage]] table(s)"
            ),
        ));
    }
    let mut stages: Vec<StageDef> = Vec::new();
    for (k, s) in raw.get_ref().iter().enumerate() {
        let st = parse_stage(src, s, k, n, inertia)?;
        if let Some(prev) = stages.last() {
            let expect = prev.burnout_mass.unwrap_or(0.0) - prev.dropped_mass;
            if (st.ignition_mass - expect).abs() > MASS_TOL_KG {
                return Err(src.err(
                    s.get_ref().ignition_mass_kg.span(),
                    &format!("stage.{}.ignition_mass_kg", k + 1),
                    format!(
                        "is {} kg, but stage {} burns out at {} kg and drops {} kg: {} kg expected",
                        st.ignition_mass,
                        k,
                        prev.burnout_mass.unwrap_or(0.0),
                        prev.dropped_mass,
                        expect
                    ),
                ));
            }
        }
        stages.push(st);
    }
    Ok(stages)
}

fn parse_stage(
    src: &Src,
    s: &Spanned<RawStage>,
    k: usize,
    n: usize,
    inertia: &mut InertiaTables,
) -> Result<StageDef, VehicleFileError> {
    let r = s.get_ref();
    let key = |name: &str| format!("stage.{}.{name}", k + 1);
    let last = k + 1 == n;
    let engines = src.num(&r.engines, &key("engines"), false)?;
    if engines.fract() != 0.0 {
        return Err(src.err(
            r.engines.span(),
            &key("engines"),
            format!("must be a whole number, got {engines}"),
        ));
    }
    if engines > MAX_ENGINES {
        return Err(src.err(
            r.engines.span(),
            &key("engines"),
            format!(
                "{} engines: at most {MAX_ENGINES} (the most any stage has flown is 33; more is \
                 a typing error)",
                crate::output::human(engines)
            ),
        ));
    }
    let tvac = src.within(
        &r.vacuum_thrust_per_engine_n,
        &key("vacuum_thrust_per_engine_n"),
        &ENGINE_THRUST,
    )?;
    let exhaust_velocity = match (&r.exhaust_velocity_mps, &r.vacuum_isp_s) {
        (Some(c), None) => {
            let v = src.num(c, &key("exhaust_velocity_mps"), false)?;
            isp_in_domain(
                src,
                c.span(),
                &key("exhaust_velocity_mps"),
                v / STANDARD_GRAVITY,
            )?;
            v
        }
        (None, Some(isp)) => {
            let v = src.num(isp, &key("vacuum_isp_s"), false)?;
            isp_in_domain(src, isp.span(), &key("vacuum_isp_s"), v)?;
            v * STANDARD_GRAVITY
        }
        _ => {
            return Err(src.err(
                s.span(),
                &format!("stage.{}", k + 1),
                "give exactly one of exhaust_velocity_mps and vacuum_isp_s".into(),
            ));
        }
    };
    let exit_area = src.num(
        &r.nozzle_exit_area_per_engine_m2,
        &key("nozzle_exit_area_per_engine_m2"),
        true,
    )?;
    let (ignition_mass, burnout_mass, dropped_mass) = parse_masses(src, s, k, last)?;
    let masses = (ignition_mass, burnout_mass.unwrap_or(0.0));
    let pitch_inertia = parse_inertia(src, s, k, masses, inertia)?;
    Ok(StageDef {
        engines,
        tvac,
        exhaust_velocity,
        exit_area,
        ignition_mass,
        burnout_mass,
        dropped_mass,
        moment_arm: src.within(&r.thrust_moment_arm_m, &key("thrust_moment_arm_m"), &LENGTH)?,
        s_ref: src.within(&r.reference_area_m2, &key("reference_area_m2"), &AREA)?,
        cbar: src.within(&r.reference_length_m, &key("reference_length_m"), &LENGTH)?,
        drag_factor: match &r.drag_factor {
            Some(n) => {
                let x = src.num(n, &key("drag_factor"), true)?;
                DRAG_FACTOR
                    .check(x)
                    .map_err(|m| src.err(n.span(), &key("drag_factor"), m))?
            }
            None => 1.0,
        },
        pitch_inertia,
        aero_table: None,
    })
}

/// The most engines a stage may have.
const MAX_ENGINES: f64 = 1000.0;
/// The vacuum Isp a stage may have \[s\]: below 50 s no propellant is a rocket's (cold gas is
/// about 70 s), above 10 000 s no thruster gives a launch vehicle's thrust (ion engines reach
/// a few thousand seconds at newtons).
const ISP_DOMAIN_S: (f64, f64) = (50.0, 10_000.0);

/// A stage's Isp within `ISP_DOMAIN_S`, or the key's error.
fn isp_in_domain(
    src: &Src,
    span: std::ops::Range<usize>,
    key: &str,
    isp: f64,
) -> Result<(), VehicleFileError> {
    let (lo, hi) = ISP_DOMAIN_S;
    if (lo..=hi).contains(&isp) {
        return Ok(());
    }
    Err(src.err(
        span,
        key,
        format!(
            "a vacuum Isp of {} s is outside {lo}-{hi} s (no rocket propellant gives less, \
             no thruster of a launch vehicle's thrust more)",
            crate::output::human(isp)
        ),
    ))
}

/// A stage's masses: (ignition, burnout if any, dropped at separation) \[kg\].
fn parse_masses(
    src: &Src,
    s: &Spanned<RawStage>,
    k: usize,
    last: bool,
) -> Result<(f64, Option<f64>, f64), VehicleFileError> {
    let r = s.get_ref();
    let key = |name: &str| format!("stage.{}.{name}", k + 1);
    let ignition_mass = src.within(&r.ignition_mass_kg, &key("ignition_mass_kg"), &STAGE_MASS)?;
    let burnout_mass = match (&r.burnout_mass_kg, &r.propellant_mass_kg) {
        (Some(b), None) => Some(src.num(b, &key("burnout_mass_kg"), false)?),
        (None, Some(p)) => Some(ignition_mass - src.num(p, &key("propellant_mass_kg"), false)?),
        (None, None) if last => None,
        (None, None) => {
            return Err(src.err(
                s.span(),
                &key("burnout_mass_kg"),
                "missing: a stage that separates needs burnout_mass_kg or propellant_mass_kg"
                    .into(),
            ));
        }
        (Some(b), Some(_)) => {
            return Err(src.err(
                b.span(),
                &key("burnout_mass_kg"),
                "give one of burnout_mass_kg and propellant_mass_kg, not both".into(),
            ));
        }
    };
    if let Some(b) = burnout_mass {
        if b >= ignition_mass || b <= 0.0 {
            let span = r
                .burnout_mass_kg
                .as_ref()
                .or(r.propellant_mass_kg.as_ref())
                .map(|x| x.span())
                .unwrap_or(s.span());
            return Err(src.err(span, &key("burnout_mass_kg"), format!("burnout mass {b} kg must be positive and below the ignition mass {ignition_mass} kg")));
        }
    }
    let dropped_mass = src
        .opt(&r.dropped_mass_kg, &key("dropped_mass_kg"), true)?
        .unwrap_or(0.0);
    if !last && r.dropped_mass_kg.is_none() {
        return Err(src.err(
            s.span(),
            &key("dropped_mass_kg"),
            "missing: the mass dropped at separation".into(),
        ));
    }
    if let Some(b) = burnout_mass {
        if dropped_mass >= b {
            return Err(src.err(
                r.dropped_mass_kg
                    .as_ref()
                    .map(|x| x.span())
                    .unwrap_or(s.span()),
                &key("dropped_mass_kg"),
                format!("{dropped_mass} kg dropped is not below the burnout mass {b} kg"),
            ));
        }
    }
    Ok((ignition_mass, burnout_mass, dropped_mass))
}

/// A stage's pitch inertia over mass: the paper's linear fit (`a_kgm2`, `b_kgm2`) or a table
/// (`mass_kg`, `iyy_kgm2`: at least two knots, masses strictly increasing, values positive, and
/// positive along the end slopes at the stage's lowest mass `masses.1` and ignition mass
/// `masses.0`, model::pitch_inertia). Equal tables are kept once in `inertia`.
fn parse_inertia(
    src: &Src,
    s: &Spanned<RawStage>,
    k: usize,
    masses: (f64, f64),
    inertia: &mut InertiaTables,
) -> Result<PitchInertia, VehicleFileError> {
    let r = s.get_ref();
    let key = |name: &str| format!("stage.{}.pitch_inertia.{name}", k + 1);
    let pi = r.pitch_inertia.get_ref();
    let span = r.pitch_inertia.span();
    let model = pi.model.get_ref().as_str();
    let (linear_keys, table_keys) = (
        pi.a_kgm2.is_some() || pi.b_kgm2.is_some(),
        pi.mass_kg.is_some() || pi.iyy_kgm2.is_some(),
    );
    let misplaced = match model {
        "linear" if table_keys => Some("mass_kg and iyy_kgm2 belong to model = \"table\""),
        "table" if linear_keys => Some("a_kgm2 and b_kgm2 belong to model = \"linear\""),
        _ => None,
    };
    if let Some(m) = misplaced {
        return Err(src.err(
            span,
            &format!("stage.{}.pitch_inertia", k + 1),
            format!("{m}, not \"{model}\""),
        ));
    }
    match model {
        "linear" => {
            let need = |n: &Option<N>, name: &str| match n {
                Some(n) => src.num(n, &key(name), true),
                None => Err(src.err(
                    span.clone(),
                    &key(name),
                    "missing: model = \"linear\" needs a_kgm2 and b_kgm2 (Iyy = a m / m_t + b)"
                        .into(),
                )),
            };
            let (a, b) = (need(&pi.a_kgm2, "a_kgm2")?, need(&pi.b_kgm2, "b_kgm2")?);
            inertia.linear = true;
            if a + b == 0.0 {
                return Err(src.err(
                    span,
                    &format!("stage.{}.pitch_inertia", k + 1),
                    "Iyy is zero at every mass".into(),
                ));
            }
            Ok(PitchInertia::Linear { a, b })
        }
        "table" => {
            let column = |c: &Option<Spanned<Vec<N>>>, name: &str| match c {
                Some(c) => c
                    .get_ref()
                    .iter()
                    .enumerate()
                    .map(|(i, x)| src.num(x, &key(&format!("{name}[{i}]")), false))
                    .collect::<Result<Vec<f64>, _>>(),
                None => Err(src.err(
                    span.clone(),
                    &key(name),
                    "missing: model = \"table\" needs mass_kg and iyy_kgm2".into(),
                )),
            };
            let mass = column(&pi.mass_kg, "mass_kg")?;
            let iyy = column(&pi.iyy_kgm2, "iyy_kgm2")?;
            let knots = pi.mass_kg.as_ref().expect("read above");
            if mass.len() < 2 || iyy.len() != mass.len() {
                return Err(src.err(
                    knots.span(),
                    &key("mass_kg"),
                    format!(
                        "the table needs at least two masses and an Iyy for each (got {} and {})",
                        mass.len(),
                        iyy.len()
                    ),
                ));
            }
            if let Some(i) = (1..mass.len()).find(|&i| mass[i] <= mass[i - 1]) {
                return Err(src.err(
                    knots.get_ref()[i].span(),
                    &key(&format!("mass_kg[{i}]")),
                    format!(
                        "masses must be strictly increasing: {} after {}",
                        mass[i],
                        mass[i - 1]
                    ),
                ));
            }
            let table = InertiaTable::from_samples(&mass, &iyy);
            let (ignition, lowest) = masses;
            let lowest_name = if lowest > 0.0 {
                "lowest mass (its burnout mass)"
            } else {
                "lowest mass (a last stage without burnout_mass_kg: 0 kg)"
            };
            for (m, what) in [(lowest, lowest_name), (ignition, "ignition mass")] {
                let y = table.value(m);
                if y <= 0.0 {
                    return Err(src.err(
                        knots.span(),
                        &key("mass_kg"),
                        format!(
                            "Iyy at the stage's {what}, {m} kg, is {y} kg m^2 along the table's end slope (outside the knots {} to {} kg); give knots that reach it",
                            mass[0],
                            mass[mass.len() - 1]
                        ),
                    ));
                }
            }
            Ok(PitchInertia::Table {
                table: stored_once(&mut inertia.tables, table),
            })
        }
        other => Err(unknown_model(
            src,
            &pi.model,
            &key("model"),
            other,
            "\"linear\", \"table\"",
        )),
    }
}

fn parse_initial(
    src: &Src,
    i: &Spanned<RawInitial>,
    planet: &Planet,
    stages: &[StageDef],
) -> Result<Initial, VehicleFileError> {
    let r = i.get_ref();
    let radius = match (&r.radius_m, &r.altitude_m) {
        (Some(x), None) => src.num(x, "initial.radius_m", false)?,
        (None, Some(h)) => planet.radius + src.num(h, "initial.altitude_m", true)?,
        _ => {
            return Err(src.err(
                i.span(),
                "initial",
                "give exactly one of radius_m and altitude_m".into(),
            ))
        }
    };
    if radius < planet.radius {
        return Err(src.err(
            r.radius_m.as_ref().map(|x| x.span()).unwrap_or(i.span()),
            "initial.radius_m",
            format!(
                "{radius} m is below the planet's radius {} m",
                planet.radius
            ),
        ));
    }
    if radius > MAX_RADII * planet.radius {
        return Err(src.err(
            r.radius_m
                .as_ref()
                .or(r.altitude_m.as_ref())
                .map(|x| x.span())
                .unwrap_or(i.span()),
            "initial",
            format!(
                "the hand-over is {} planet radii from the centre; at most {MAX_RADII} (beyond, \
                the planet's gravity is not the only one that counts)",
                crate::output::human((radius / planet.radius * 10.0).round() / 10.0)
            ),
        ));
    }
    let speed = src.num(&r.speed_mps, "initial.speed_mps", false)?;
    let v_escape = (2.0 * planet.mu / radius).sqrt();
    if speed >= v_escape {
        return Err(src.err(
            r.speed_mps.span(),
            "initial.speed_mps",
            format!(
                "{} m/s is at or beyond the escape speed at the hand-over ({:.0} m/s): the \
                vehicle leaves the planet and has no orbit to reach",
                crate::output::human(speed),
                v_escape
            ),
        ));
    }
    let (fpa, flight_path) = parse_flight_path(src, &r.flight_path_deg)?;
    let mass = src
        .opt(&r.mass_kg, "initial.mass_kg", false)?
        .unwrap_or(stages[0].ignition_mass);
    let s1 = &stages[0];
    if mass > s1.ignition_mass + MASS_TOL_KG || s1.burnout_mass.is_some_and(|b| mass <= b) {
        return Err(src.err(
            r.mass_kg.as_ref().map(|x| x.span()).unwrap_or(i.span()),
            "initial.mass_kg",
            format!(
                "{mass} kg is not within stage 1's burn ({} kg at burnout, {} kg at ignition)",
                s1.burnout_mass.unwrap_or(0.0),
                s1.ignition_mass
            ),
        ));
    }
    Ok(Initial {
        radius,
        speed,
        flight_path_deg: fpa,
        flight_path,
        mass,
        mass_given: r.mass_kg.is_some(),
    })
}

/// `initial.flight_path_deg`: a number in [-90, 90] deg, or "optimal" (chosen by the optimum;
/// NaN until `ocp::hand_over::choose`).
fn parse_flight_path(
    src: &Src,
    v: &Spanned<toml::Value>,
) -> Result<(f64, crate::model::definition::FlightPath), VehicleFileError> {
    use crate::model::definition::FlightPath;
    let key = "initial.flight_path_deg";
    let fpa = match v.get_ref() {
        toml::Value::Float(x) => *x,
        toml::Value::Integer(i) => *i as f64,
        toml::Value::String(s) if s == "optimal" => return Ok((f64::NAN, FlightPath::Optimal)),
        toml::Value::String(s) => {
            return Err(src.err(
                v.span(),
                key,
                format!("must be a number of degrees or \"optimal\", got \"{s}\""),
            ))
        }
        other => {
            return Err(src.err(
                v.span(),
                key,
                format!(
                    "must be a number of degrees or \"optimal\", got {}",
                    other.type_str()
                ),
            ))
        }
    };
    if !fpa.is_finite() || !(-90.0..=90.0).contains(&fpa) {
        return Err(src.err(
            v.span(),
            key,
            format!("must be within [-90, 90] deg, got {fpa}"),
        ));
    }
    Ok((fpa, FlightPath::Given))
}

fn parse_target(
    src: &Src,
    t: &Spanned<RawTarget>,
    planet: &Planet,
) -> Result<Target, VehicleFileError> {
    let r = t.get_ref();
    let perigee_alt = src.num(&r.perigee_altitude_m, "target.perigee_altitude_m", false)?;
    let apogee_alt = src.num(&r.apogee_altitude_m, "target.apogee_altitude_m", false)?;
    let (rp, ra) = (planet.radius + perigee_alt, planet.radius + apogee_alt);
    if ra > MAX_RADII * planet.radius {
        return Err(src.err(
            r.apogee_altitude_m.span(),
            "target.apogee_altitude_m",
            format!(
                "the apogee is {} planet radii from the centre; at most {MAX_RADII} (beyond, \
                the planet's gravity is not the only one that counts)",
                crate::output::human((ra / planet.radius * 10.0).round() / 10.0)
            ),
        ));
    }
    let e = (ra - rp) / (ra + rp);
    if e > MAX_TARGET_ECCENTRICITY {
        return Err(src.err(
            r.apogee_altitude_m.span(),
            "target.apogee_altitude_m",
            format!(
                "the target's eccentricity is {e:.3}; at most {MAX_TARGET_ECCENTRICITY} (beyond, \
                an orbit is an escape in all but name; a geostationary transfer has 0.73)"
            ),
        ));
    }
    if perigee_alt < ATMOSPHERE_TOP_M {
        return Err(src.err(
            r.perigee_altitude_m.span(),
            "target.perigee_altitude_m",
            format!("{perigee_alt} m is inside the atmosphere (below {ATMOSPHERE_TOP_M} m)"),
        ));
    }
    if perigee_alt > apogee_alt {
        return Err(src.err(
            r.perigee_altitude_m.span(),
            "target.perigee_altitude_m",
            format!("perigee {perigee_alt} m is above the apogee {apogee_alt} m"),
        ));
    }
    let insertion = match r.insertion.as_ref().map(|s| s.get_ref().as_str()) {
        None | Some("optimal") | Some("perigee") if r.insertion_altitude_m.is_some() => {
            return Err(src.err(
                r.insertion_altitude_m.as_ref().unwrap().span(),
                "target.insertion_altitude_m",
                "belongs to insertion = \"altitude\"".into(),
            ))
        }
        None | Some("optimal") => Insertion::Optimal,
        Some("perigee") => Insertion::Perigee,
        Some("altitude") => {
            let Some(n) = r.insertion_altitude_m.as_ref() else {
                return Err(src.err(
                    r.insertion.as_ref().unwrap().span(),
                    "target.insertion",
                    "insertion = \"altitude\" needs insertion_altitude_m".into(),
                ));
            };
            let h = src.num(n, "target.insertion_altitude_m", false)?;
            // An orbit holds its altitudes from perigee to apogee only (1 m either side is
            // the file's rounding).
            if h < perigee_alt - 1.0 || h > apogee_alt + 1.0 {
                return Err(src.err(
                    n.span(),
                    "target.insertion_altitude_m",
                    format!(
                        "{h} m is not on the target orbit, which spans {perigee_alt} m \
                        (perigee) to {apogee_alt} m (apogee)"
                    ),
                ));
            }
            Insertion::Altitude(h.clamp(perigee_alt, apogee_alt))
        }
        Some(other) => {
            return Err(src.err(
                r.insertion.as_ref().unwrap().span(),
                "target.insertion",
                format!(
                    "unknown insertion \"{other}\"; known: \"optimal\", \"perigee\", \"altitude\""
                ),
            ))
        }
    };
    Ok(Target {
        perigee_alt,
        apogee_alt,
        insertion,
    })
}

/// Each stage's Iyy at ignition and burnout within IYY_RATIO of m l^2 / 3 (l its thrust moment
/// arm): an Iyy outside is a unit slip, and it sets epsilon, the pitch loop's time scale.
fn check_pitch_inertia(
    src: &Src,
    raw: &RawVehicle,
    d: &VehicleDef,
) -> Result<(), VehicleFileError> {
    let (lo, hi) = IYY_RATIO;
    for (k, st) in d.stages.iter().enumerate() {
        for m in [Some(st.ignition_mass), st.burnout_mass]
            .into_iter()
            .flatten()
        {
            let rod = m * st.moment_arm * st.moment_arm / 3.0;
            let iyy = d.iyy(k, m);
            let ratio = iyy / rod;
            if !(lo..=hi).contains(&ratio) {
                return Err(src.err(
                    raw.stage.get_ref()[k].get_ref().pitch_inertia.span(),
                    &format!("stage.{}.pitch_inertia", k + 1),
                    format!(
                        "Iyy at {} kg is {} kg m^2, {} times m l^2 / 3 = {} kg m^2 (a rod of \
                        twice the {} m thrust moment arm); a launcher's is within {} to {} of it",
                        crate::output::human(m),
                        crate::output::human(iyy),
                        crate::output::human(float_3(ratio)),
                        crate::output::human(float_3(rod)),
                        crate::output::human(st.moment_arm),
                        crate::output::human(lo),
                        crate::output::human(hi)
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// `x` to three significant digits.
fn float_3(x: f64) -> f64 {
    format!("{x:.2e}").parse().unwrap_or(x)
}

/// A hand-over slower than this share of the circular speed at its radius is a lift-off or the
/// early ascent: it has not the kinetic energy to trade for height, so its thrust must carry
/// its weight. A faster one (an upper stage handed over high) may have less thrust than
/// weight, as upper stages do: whether it reaches orbit is for the first guess to find.
pub(crate) const LIFT_OFF_SPEED_FRACTION: f64 = 0.1;

fn check_lift_off(src: &Src, raw: &RawVehicle, d: &VehicleDef) -> Result<(), VehicleFileError> {
    let r = d.initial.radius;
    let v_circular = (d.planet.mu / r).sqrt();
    if d.initial.speed >= LIFT_OFF_SPEED_FRACTION * v_circular {
        return Ok(());
    }
    let (tw, thrust, weight) = d.hand_over_thrust_to_weight();
    if tw <= 1.0 {
        let st = &raw.stage.get_ref()[0];
        let h = crate::output::human((r - d.planet.radius).round() / 1e3);
        return Err(src.err(
            st.get_ref().vacuum_thrust_per_engine_n.span(),
            "stage.1.vacuum_thrust_per_engine_n",
            format!(
                "thrust-to-weight at the hand-over is {tw:.3} ({thrust:.0} N of thrust at {h} km \
                against {weight:.0} N of weight there): a hand-over this slow ({:.0} m/s, under \
                {} of the circular speed) has no speed to trade for height, so it must exceed 1",
                d.initial.speed, LIFT_OFF_SPEED_FRACTION
            ),
        ));
    }
    Ok(())
}
