//! A run's maxima, declared once: each output's field, its value before the first sample, its
//! Parquet column (name, unit and the conversion from SI) and its meaning; and the samples
//! the dense peaks keep between steps. The lane engine's and the scalar path's `Ordinary`,
//! `RunResult`, the GPU's state layout with its WGSL struct, load and store, the parts'
//! columns, `simulate --json` and docs/inputs.md's table of the maxima are all read off this
//! registry; `maxima::record` says how each is kept, once for every engine.

use super::maxima::NO_SAMPLE;
use crate::num::lane_struct;
use serde::{Deserialize, Serialize};

/// How a column is written from the field's SI value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Conversion {
    /// As it is.
    Si,
    /// Radians to degrees.
    Degrees,
    /// Metres to kilometres.
    Kilo,
}

impl Conversion {
    /// The column's value of the SI value `v`.
    #[inline]
    pub fn of(self, v: f64) -> f64 {
        match self {
            Conversion::Si => v,
            Conversion::Degrees => v.to_degrees(),
            Conversion::Kilo => v / 1e3,
        }
    }
}

/// One output of the registry: a field of `Peaks` and its column.
#[derive(Clone, Copy, Debug)]
pub struct Output {
    /// The field of `Peaks` (and the GPU state's `S_<FIELD>`).
    pub field: &'static str,
    pub column: &'static str,
    /// The column's unit, as docs/inputs.md writes it.
    pub unit: &'static str,
    pub conversion: Conversion,
    pub meaning: &'static str,
    /// The field's SI value in a run's maxima.
    pub value: fn(&Peaks<f64>) -> f64,
}

macro_rules! peaks_registry {
    (
        outputs {
            $( $(#[$fm:meta])* $f:ident = $start:expr =>
                $col:literal, $unit:literal, $conv:ident, $meaning:literal; )*
        }
        samples {
            $( $(#[$sm:meta])* $s:ident = $sstart:expr; )*
        }
    ) => {
        lane_struct! {
            /// A run's maxima (the registry's outputs), kept by `maxima::record`.
            #[derive(Serialize, Deserialize)]
            pub struct Peaks<R> {
                $( $(#[$fm])* pub $f: R, )*
            }
        }

        lane_struct! {
            /// What the dense peaks keep of the last two samples between steps
            /// (StepControl::dense_peaks).
            pub(crate) struct Samples<R> {
                $( $(#[$sm])* pub $s: R, )*
            }
        }

        impl Peaks<f64> {
            /// Before the first sample.
            pub const START: Peaks<f64> = Peaks { $( $f: $start, )* };
            /// Every output with its column, in the parts' order.
            pub const OUTPUTS: &'static [Output] = &[
                $( Output {
                    field: stringify!($f),
                    column: $col,
                    unit: $unit,
                    conversion: Conversion::$conv,
                    meaning: $meaning,
                    value: |p| p.$f,
                }, )*
            ];
        }

        impl Samples<f64> {
            /// Before the first sample.
            pub const START: Samples<f64> = Samples { $( $s: $sstart, )* };
        }

        impl<R: Copy> Peaks<R> {
            /// Every field by name, in the registry's order.
            pub fn named(&self) -> Vec<(&'static str, R)> {
                vec![$( (stringify!($f), self.$f), )*]
            }
            /// Every field from its name.
            pub fn from_fn(mut f: impl FnMut(&'static str) -> R) -> Self {
                Peaks { $( $f: f(stringify!($f)), )* }
            }
            /// Every field through `f`.
            pub fn map_fields<T>(&self, mut f: impl FnMut(R) -> T) -> Peaks<T> {
                Peaks { $( $f: f(self.$f), )* }
            }
        }

        impl<R: Copy> Samples<R> {
            /// Every field by name, in the registry's order.
            pub fn named(&self) -> Vec<(&'static str, R)> {
                vec![$( (stringify!($s), self.$s), )*]
            }
            /// Every field from its name.
            pub fn from_fn(mut f: impl FnMut(&'static str) -> R) -> Self {
                Samples { $( $s: f(stringify!($s)), )* }
            }
        }
    };
}

peaks_registry! {
    outputs {
        max_qbar = 0.0 => "max_qbar_pa", "Pa", Si, "largest dynamic pressure";
        /// Largest qbar |alpha| \[Pa rad\]: the aerodynamic load indicator (normal force per
        /// unit C_N_alpha and area) read first by loads engineers; alpha air-relative.
        max_qbar_alpha = 0.0 => "max_qbar_alpha_pa_deg", "Pa deg", Degrees,
            "largest qbar |alpha|, alpha against the air: the aerodynamic load indicator";
        /// When and at what altitude above Re \[s, m\] it occurred.
        t_max_qbar_alpha = f64::NAN => "max_qbar_alpha_t_s", "s", Si,
            "time of the largest qbar |alpha|";
        h_max_qbar_alpha = f64::NAN => "max_qbar_alpha_h_km", "km", Kilo,
            "altitude above Re of the largest qbar |alpha|";
        /// Angle of attack at the run's maximum dynamic pressure \[rad\] (the condition design
        /// winds are checked at).
        alpha_at_max_qbar = f64::NAN => "alpha_at_max_qbar_deg", "deg", Degrees,
            "angle of attack at the largest dynamic pressure";
        max_abs_alpha = 0.0 => "max_abs_alpha_deg", "deg", Degrees,
            "largest |angle of attack|";
        /// Largest gimbal angle flown (at most the limit) \[rad\].
        max_abs_beta = 0.0 => "max_abs_beta_deg", "deg", Degrees,
            "largest |gimbal angle| flown (at most the limit)";
        /// Largest gimbal angle commanded, before the limit \[rad\].
        max_abs_beta_cmd = 0.0 => "max_abs_beta_cmd_deg", "deg", Degrees,
            "largest |gimbal angle| commanded, before the limit";
        max_abs_q = 0.0 => "max_abs_q_degps", "deg/s", Degrees, "largest |pitch rate|";
        /// Largest specific force along the body axis (thrust less the axial aerodynamic
        /// force, per unit mass) over the planet's surface gravity g0 \[g\].
        max_axial_accel_g = 0.0 => "max_axial_accel_g", "g", Si,
            "largest acceleration along the body axis (thrust less axial drag, per unit mass) in units of the planet's surface gravity";
        t_max_axial_accel = f64::NAN => "max_axial_accel_t_s", "s", Si,
            "time of the largest axial acceleration";
    }
    samples {
        /// The last two samples' times (NO_SAMPLE's time 0 before there are two).
        t0 = 0.0;
        t1 = 0.0;
        /// qbar |alpha| at them.
        qa0 = NO_SAMPLE;
        qa1 = NO_SAMPLE;
        /// The altitude at the last.
        h1 = 0.0;
        /// qbar at them.
        qb0 = NO_SAMPLE;
        qb1 = NO_SAMPLE;
        /// alpha at them (alpha at max qbar at the parabola's vertex).
        al0 = 0.0;
        al1 = 0.0;
        /// |alpha| at them (max |alpha| at its parabola's vertex).
        aa0 = NO_SAMPLE;
        aa1 = NO_SAMPLE;
        /// q and its rate q' at the last, the rate under the law of the step ahead (max |q| at
        /// the extremum of the step's cubic Hermite interpolant).
        q1 = 0.0;
        dq1 = 0.0;
    }
}

/// The maxima as a Markdown table (docs/inputs.md holds it; a test keeps the two equal).
pub fn markdown_table() -> String {
    outputs_table(Peaks::OUTPUTS.iter().map(|o| (o.column, o.unit, o.meaning)))
}

/// A registry's outputs, (column, unit, meaning) each, as docs/inputs.md's Markdown table, a
/// meaning's `|` escaped.
pub(crate) fn outputs_table<'a>(
    rows: impl IntoIterator<Item = (impl std::fmt::Display, &'a str, &'a str)>,
) -> String {
    let mut t = String::from("| column | unit | meaning |\n|---|---|---|\n");
    for (column, unit, meaning) in rows {
        t.push_str(&format!(
            "| `{column}` | {unit} | {} |\n",
            meaning.replace('|', "\\|")
        ));
    }
    t
}

/// docs/inputs.md holds `table`, the registry's table of `what`; a panic that shows the
/// table where it does not.
#[cfg(test)]
pub(crate) fn assert_the_docs_hold(table: &str, what: &str) {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/inputs.md"))
        .expect("docs/inputs.md");
    assert!(
        doc.contains(table),
        "docs/inputs.md's table of {what} differs from the registry's; it should read:\n{table}"
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    /// docs/inputs.md holds the registry's table of the maxima.
    #[test]
    fn the_docs_hold_the_table_of_the_maxima() {
        assert_the_docs_hold(&markdown_table(), "the maxima");
    }

    /// Every output has a column of its own, and the fields and samples have distinct names
    /// (the GPU's `Maxima` holds both).
    #[test]
    fn every_output_has_its_own_column_and_name() {
        let mut cols: Vec<&str> = Peaks::OUTPUTS.iter().map(|o| o.column).collect();
        cols.sort_unstable();
        cols.dedup();
        assert_eq!(cols.len(), Peaks::OUTPUTS.len());
        let mut names: Vec<&str> = Peaks::START.named().iter().map(|p| p.0).collect();
        names.extend(Samples::START.named().iter().map(|p| p.0));
        let n = names.len();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), n);
        for (o, (f, _)) in Peaks::OUTPUTS.iter().zip(Peaks::START.named()) {
            assert_eq!(o.field, f);
        }
    }
}
