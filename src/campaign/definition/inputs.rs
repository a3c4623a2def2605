//! Every input a campaign can disperse, in one registry: its spec key with the unit and
//! meaning of a deviation from nominal, the Parquet column with the unit and meaning of the
//! value flown, its physical domain, and how it applies to a run. Spec parsing and validation,
//! sampling, the parts' input columns, the report's table of realized inputs and `simulate`'s
//! flags (named after the columns) are all read off this table. Its order fixes each input's
//! random stream and Sobol dimension (a new input goes at the end) and the order in which the
//! inputs apply: the initial pitch and pitch rate follow the initial state before them.

use crate::model::VehicleDef;
use crate::sim::RunParams;

/// One dispersible input.
pub struct Input {
    /// The key under `[dispersions]` and in `[[case]]` tables: a deviation from nominal.
    pub key: &'static str,
    /// Unit of the deviation ("-" for a relative deviation of a scale).
    pub unit: &'static str,
    /// What a deviation means.
    pub meaning: &'static str,
    /// The column of a campaign's parts: the value flown (absolute state, factor for scales).
    pub column: &'static str,
    pub column_unit: &'static str,
    pub column_meaning: &'static str,
    /// The physical domain of the deviation for the vehicle flown, closed \[lo, hi\].
    pub domain: fn(&VehicleDef) -> (f64, f64),
    /// Apply a deviation to a run of the vehicle (the inputs before it in the registry
    /// applied already).
    pub apply: fn(&VehicleDef, &mut RunParams, f64),
    /// The value flown, from the deviation and the run it gave.
    pub flown: fn(&VehicleDef, f64, &RunParams) -> f64,
    /// The deviation that flies the value `flown`, given the run as applied so far (the
    /// inverse of `flown`, for `simulate`'s flags, which take flown values).
    pub deviation: fn(&VehicleDef, f64, &RunParams) -> f64,
}

impl Input {
    /// `simulate`'s flag for the input: its column with dashes.
    pub fn flag(&self) -> String {
        self.column.replace('_', "-")
    }
}

/// The inputs as a Markdown table (docs/inputs.md holds it; a test keeps the two equal): for
/// each, the spec key with the unit of its deviation, the Parquet column and `simulate`/`rerun`
/// flag with the unit of the value flown, and what each means.
pub fn markdown_table() -> String {
    let mut t = String::from(
        "| spec key (`[dispersions]`, `[[case]]`): a deviation | unit | column and `simulate` \
         flag: the value flown | unit | meaning of the deviation | meaning of the value |\n\
         |---|---|---|---|---|---|\n",
    );
    for i in &INPUTS {
        t.push_str(&format!(
            "| `{}` | {} | `{}`, `--{}` | {} | {} | {} |\n",
            i.key,
            if i.unit == "-" {
                "- (factor less 1)"
            } else {
                i.unit
            },
            i.column,
            i.flag(),
            i.column_unit,
            i.meaning,
            i.column_meaning
        ));
    }
    t
}

/// The deviation of a scale is the factor less one; the factor is what flies.
fn scale_flown(_: &VehicleDef, dev: f64, _: &RunParams) -> f64 {
    1.0 + dev
}
fn scale_deviation(_: &VehicleDef, factor: f64, _: &RunParams) -> f64 {
    factor - 1.0
}
/// A shift flies as given (its nominal is zero).
fn shift(_: &VehicleDef, dev: f64, _: &RunParams) -> f64 {
    dev
}
/// Scales of mass properties and propulsion: positive, up to 1000 times nominal.
fn positive_scale(_: &VehicleDef) -> (f64, f64) {
    (1e-6 - 1.0, 999.0)
}
/// Scales that may vanish (aerodynamics, density): 0 to 1000 times nominal.
fn vanishing_scale(_: &VehicleDef) -> (f64, f64) {
    (-1.0, 999.0)
}
/// Jet and gust altitudes within 100 km of their own.
fn altitude_shift(_: &VehicleDef) -> (f64, f64) {
    (-100.0, 100.0)
}

/// The registry (its order is the inputs' random streams: append only).
pub const INPUTS: [Input; 18] = [
    Input {
        key: "h0_m",
        unit: "m",
        meaning: "initial altitude above Re, added to the vehicle's (the paper's: 893 m)",
        column: "h0_m",
        column_unit: "m",
        column_meaning: "initial altitude above Re",
        domain: |v| (-(v.initial.radius - v.planet.radius), 1e5),
        apply: |v, p, d| p.r0 = v.planet.radius + (p.r0 - v.planet.radius) + d,
        flown: |v, _, p| p.r0 - v.planet.radius,
        deviation: |v, h, p| h - (p.r0 - v.planet.radius),
    },
    Input {
        key: "v0_mps",
        unit: "m/s",
        meaning: "initial speed, added to the vehicle's (the paper's: 118.63 m/s)",
        column: "v0_mps",
        column_unit: "m/s",
        column_meaning: "initial speed",
        domain: |v| (1.0 - v.initial.speed, 8000.0 - v.initial.speed),
        apply: |_, p, d| p.v0 += d,
        flown: |_, _, p| p.v0,
        deviation: |_, v, p| v - p.v0,
    },
    Input {
        key: "gamma0_deg",
        unit: "deg",
        meaning: "initial flight-path angle, added to the vehicle's (the paper's: 78 deg)",
        column: "gamma0_deg",
        column_unit: "deg",
        column_meaning: "initial flight-path angle",
        domain: |v| {
            (
                1.0 - v.initial.flight_path_deg,
                90.0 - v.initial.flight_path_deg,
            )
        },
        apply: |_, p, d| p.gamma0 += d.to_radians(),
        flown: |_, _, p| p.gamma0.to_degrees(),
        deviation: |_, g, p| g - p.gamma0.to_degrees(),
    },
    Input {
        key: "theta0_deg",
        unit: "deg",
        meaning: "initial angle of attack: theta0 = gamma0 + value (0 = the paper's alpha0)",
        column: "alpha0_deg",
        column_unit: "deg",
        column_meaning: "initial angle of attack, theta0 - gamma0",
        domain: |_| (-90.0, 90.0),
        apply: |_, p, d| p.theta0 = p.gamma0 + d.to_radians(),
        flown: shift,
        deviation: shift,
    },
    Input {
        key: "q0_degps",
        unit: "deg/s",
        meaning: "initial pitch rate, added to -V0 cos(gamma0)/r0 (docs/model.md R8)",
        column: "q0_degps",
        column_unit: "deg/s",
        column_meaning: "initial pitch rate",
        domain: |_| (-10.0, 10.0),
        apply: |_, p, d| p.q0 = -p.v0 * p.gamma0.cos() / p.r0 + d.to_radians(),
        flown: |_, _, p| p.q0.to_degrees(),
        deviation: |_, q, p| q - (-p.v0 * p.gamma0.cos() / p.r0).to_degrees(),
    },
    Input {
        key: "m0_kg",
        unit: "kg",
        meaning: "initial mass, added to the vehicle's (the paper's: 1 569 340.69 kg)",
        column: "m0_kg",
        column_unit: "kg",
        column_meaning: "initial mass",
        domain: |v| {
            (
                v.staging_mass() + 1.0 - v.initial.mass,
                1e7 - v.initial.mass,
            )
        },
        apply: |_, p, d| p.m0 += d,
        flown: |_, _, p| p.m0,
        deviation: |_, m, p| m - p.m0,
    },
    Input {
        key: "iyy_scale",
        unit: "-",
        meaning: "pitch inertia of the true vehicle: Iyy x (1 + value)",
        column: "iyy_scale",
        column_unit: "factor",
        column_meaning: "pitch inertia of the true vehicle",
        domain: positive_scale,
        apply: |_, p, d| p.iyy_scale = 1.0 + d,
        flown: scale_flown,
        deviation: scale_deviation,
    },
    Input {
        key: "cl_scale",
        unit: "-",
        meaning: "C_L x (1 + value)",
        column: "cl_scale",
        column_unit: "factor",
        column_meaning: "C_L (before the tied aero_scale)",
        domain: vanishing_scale,
        apply: |_, p, d| p.cl_scale = 1.0 + d,
        flown: scale_flown,
        deviation: scale_deviation,
    },
    Input {
        key: "cd_scale",
        unit: "-",
        meaning: "C_D x (1 + value)",
        column: "cd_scale",
        column_unit: "factor",
        column_meaning: "C_D (before the tied aero_scale)",
        domain: vanishing_scale,
        apply: |_, p, d| p.cd_scale = 1.0 + d,
        flown: scale_flown,
        deviation: scale_deviation,
    },
    Input {
        key: "cm_scale",
        unit: "-",
        meaning: "C_M x (1 + value)",
        column: "cm_scale",
        column_unit: "factor",
        column_meaning: "C_M (before the tied aero_scale)",
        domain: vanishing_scale,
        apply: |_, p, d| p.cm_scale = 1.0 + d,
        flown: scale_flown,
        deviation: scale_deviation,
    },
    Input {
        key: "aero_scale",
        unit: "-",
        meaning: "C_L, C_D and C_M together x (1 + value) (tied, on top of the three above)",
        column: "aero_scale",
        column_unit: "factor",
        column_meaning: "C_L, C_D and C_M together",
        domain: vanishing_scale,
        apply: |_, p, d| {
            let k = 1.0 + d;
            p.set_aero(p.cl_scale, p.cd_scale, p.cm_scale, k);
        },
        flown: scale_flown,
        deviation: scale_deviation,
    },
    Input {
        key: "density_scale",
        unit: "-",
        meaning: "atmospheric density x (1 + value)",
        column: "density_scale",
        column_unit: "factor",
        column_meaning: "atmospheric density",
        domain: vanishing_scale,
        apply: |_, p, d| p.density_scale = 1.0 + d,
        flown: scale_flown,
        deviation: scale_deviation,
    },
    Input {
        key: "thrust_scale",
        unit: "-",
        meaning: "vacuum thrust x (1 + value), mass flow follows",
        column: "thrust_scale",
        column_unit: "factor",
        column_meaning: "vacuum thrust (mass flow follows)",
        domain: positive_scale,
        apply: |_, p, d| p.thrust_scale = 1.0 + d,
        flown: scale_flown,
        deviation: scale_deviation,
    },
    Input {
        key: "exhaust_velocity_scale",
        unit: "-",
        meaning: "exhaust velocity x (1 + value)",
        column: "exhaust_velocity_scale",
        column_unit: "factor",
        column_meaning: "exhaust velocity (Isp)",
        domain: positive_scale,
        apply: |_, p, d| p.exhaust_velocity_scale = 1.0 + d,
        flown: scale_flown,
        deviation: scale_deviation,
    },
    Input {
        key: "wind_scale",
        unit: "-",
        meaning: "the [wind] table and jet x (1 + value); below -1 the wind reverses (head for \
            tail)",
        column: "wind_scale",
        column_unit: "factor",
        column_meaning: "the wind table and jet",
        domain: |_| (-1001.0, 999.0),
        apply: |_, p, d| p.wind.scale = 1.0 + d,
        flown: scale_flown,
        deviation: scale_deviation,
    },
    Input {
        key: "wind_peak_alt_km",
        unit: "km",
        meaning: "added to the jet's peak altitude",
        column: "wind_peak_alt_shift_km",
        column_unit: "km",
        column_meaning: "shift of the jet's peak altitude",
        domain: altitude_shift,
        apply: |_, p, d| p.wind.jet_alt_shift_km = d,
        flown: shift,
        deviation: shift,
    },
    Input {
        key: "gust_amplitude_mps",
        unit: "m/s",
        meaning: "added to the 1-cosine gust's amplitude (signed: + tail, - head)",
        column: "gust_amplitude_shift_mps",
        column_unit: "m/s",
        column_meaning: "added to the gust's amplitude",
        domain: |_| (-200.0, 200.0),
        apply: |_, p, d| p.wind.gust_amplitude_shift_mps = d,
        flown: shift,
        deviation: shift,
    },
    Input {
        key: "gust_alt_km",
        unit: "km",
        meaning: "added to the gust's onset altitude",
        column: "gust_alt_shift_km",
        column_unit: "km",
        column_meaning: "shift of the gust's onset altitude",
        domain: altitude_shift,
        apply: |_, p, d| p.wind.gust_alt_shift_km = d,
        flown: shift,
        deviation: shift,
    },
];

/// The number of inputs.
pub const N: usize = INPUTS.len();

/// One run's deviations, in registry order (0: nominal).
pub type Deviations = [f64; N];

/// The registry index of spec key `key`.
pub fn index(key: &str) -> Option<usize> {
    INPUTS.iter().position(|i| i.key == key)
}

/// Every spec key, comma-separated (for messages).
pub fn keys() -> String {
    INPUTS.iter().map(|i| i.key).collect::<Vec<_>>().join(", ")
}

/// The run the deviations give (the paper's nominal run where they are 0).
pub fn run_params(v: &VehicleDef, dev: &Deviations, alpha_constraint: bool) -> RunParams {
    let mut p = RunParams::nominal(v);
    for (input, d) in INPUTS.iter().zip(dev) {
        (input.apply)(v, &mut p, *d);
    }
    p.alpha_constraint = alpha_constraint;
    p
}

/// The values flown (the parts' columns, registry order) of a run and its deviations.
pub fn flown(v: &VehicleDef, dev: &Deviations, p: &RunParams) -> [f64; N] {
    std::array::from_fn(|j| (INPUTS[j].flown)(v, dev[j], p))
}

/// The first input whose deviation lies outside its physical domain, or None: such a run is
/// not flown (status invalid_input).
pub fn domain_violation(v: &VehicleDef, dev: &Deviations) -> Option<&'static str> {
    INPUTS
        .iter()
        .zip(dev)
        .find(|(input, d)| {
            let (lo, hi) = (input.domain)(v);
            !(lo..=hi).contains(*d)
        })
        .map(|(input, _)| input.key)
}

/// The deviations that fly the given values (column name -> value flown; the others
/// nominal), with the run they give: `simulate`'s inputs. The first column whose deviation
/// leaves the physical domain is an error naming the flag, the value and the domain.
pub fn from_flown(
    v: &VehicleDef,
    values: &[(usize, f64)],
    alpha_constraint: bool,
) -> Result<(Deviations, RunParams), String> {
    let mut dev = [0.0; N];
    let mut p = RunParams::nominal(v);
    for (j, input) in INPUTS.iter().enumerate() {
        if let Some((_, x)) = values.iter().find(|(k, _)| *k == j) {
            let x = *x;
            if !x.is_finite() {
                return Err(format!(
                    "--{} must be a finite number, got {x}",
                    input.flag()
                ));
            }
            dev[j] = (input.deviation)(v, x, &p);
            let (lo, hi) = (input.domain)(v);
            if !(lo..=hi).contains(&dev[j]) {
                // The domain's ends as flown values.
                let end = |d: f64| {
                    let mut q = p;
                    (input.apply)(v, &mut q, d);
                    (input.flown)(v, d, &q)
                };
                return Err(format!(
                    "--{} {x}: outside the physical domain [{}, {}] {} of the {}",
                    input.flag(),
                    end(lo),
                    end(hi),
                    input.column_unit,
                    input.column_meaning
                ));
            }
        }
        (input.apply)(v, &mut p, dev[j]);
    }
    p.alpha_constraint = alpha_constraint;
    Ok((dev, p))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_and_columns_are_unique_and_zero_deviations_fly_the_nominal_run() {
        let mut k: Vec<_> = INPUTS.iter().map(|i| i.key).collect();
        let mut c: Vec<_> = INPUTS.iter().map(|i| i.column).collect();
        k.sort();
        k.dedup();
        c.sort();
        c.dedup();
        assert_eq!((k.len(), c.len()), (N, N));
        let v = VehicleDef::als();
        assert_eq!(run_params(v, &[0.0; N], false), RunParams::default());
        for input in &INPUTS {
            let (lo, hi) = (input.domain)(v);
            assert!(lo < 0.0 && 0.0 < hi, "{}: 0 in its domain", input.key);
        }
    }

    #[test]
    fn flown_values_give_back_their_deviations() {
        let mut dev = [0.0; N];
        for (j, d) in dev.iter_mut().enumerate() {
            *d = 0.01 * (j as f64 + 1.0);
        }
        let v = VehicleDef::als();
        let p = run_params(v, &dev, false);
        let f = flown(v, &dev, &p);
        let values: Vec<(usize, f64)> = f.iter().copied().enumerate().collect();
        let (back, q) = from_flown(v, &values, false).expect("in domain");
        for j in 0..N {
            assert!((back[j] - dev[j]).abs() < 1e-9, "{}", INPUTS[j].key);
        }
        assert!((q.r0 - p.r0).abs() < 1e-6 && (q.q0 - p.q0).abs() < 1e-15);
        let e = from_flown(v, &[(index("m0_kg").unwrap(), 5e5)], false).unwrap_err();
        assert!(
            e.contains("--m0-kg 500000: outside the physical domain ["),
            "{e}"
        );
    }
}
