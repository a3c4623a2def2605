//! What a run records at each separation (paper 2.1's staging), declared once: each output's
//! field, its Parquet column for every separation, its unit, the conversion from SI and its
//! meaning; and `at_separation`, the rule that takes them from the state and the evaluation
//! just before the dropped mass leaves. `RunResult`, the GPU's state slots with the generated
//! WGSL `at_separation` and `store_separation`, the parts' columns, `simulate --json`, the
//! report's separation rows and docs/inputs.md's table are all read off this registry.
//!
//! A separation a run never reaches (a one-stage vehicle's first, a two-stage vehicle's
//! second, a run that ended before it) keeps NaN in every field, written null.

use super::closed_loop::Eval;
use super::peaks::Conversion;
use crate::model::MAX_STAGES;
use crate::num::Real;
use serde::{Deserialize, Serialize};

/// The most separations a run has: one fewer than the stages.
pub const MAX_SEPARATIONS: usize = MAX_STAGES - 1;

// The registry writes one column per separation, numbered 1 and 2.
const _: () = assert!(
    MAX_SEPARATIONS == 2,
    "separation_registry! names a column for each of 2 separations"
);

/// One output of the registry: a field of `AtSeparation` and its columns.
#[derive(Clone, Copy, Debug)]
pub struct SeparationOutput {
    /// The field of `AtSeparation` (and the GPU state's `S_SEP<k>_<FIELD>`).
    pub field: &'static str,
    /// The column of each separation, the first first.
    pub columns: [&'static str; MAX_SEPARATIONS],
    /// The report's label of each separation's column, with its unit.
    pub labels: [&'static str; MAX_SEPARATIONS],
    /// The column's unit, as docs/inputs.md writes it.
    pub unit: &'static str,
    pub conversion: Conversion,
    pub meaning: &'static str,
    /// The field's SI value at one separation.
    pub value: fn(&AtSeparation<f64>) -> f64,
}

impl SeparationOutput {
    /// Its column's value for the record `at`.
    pub fn column_value(&self, at: &AtSeparation<f64>) -> f64 {
        self.conversion.of((self.value)(at))
    }
}

/// Every column of every separation: (separation index from 0, its output), separation by
/// separation, each in the registry's order (the parts' order).
pub fn columns() -> impl Iterator<Item = (usize, &'static SeparationOutput)> {
    (0..MAX_SEPARATIONS).flat_map(|k| AtSeparation::OUTPUTS.iter().map(move |o| (k, o)))
}

macro_rules! separation_registry {
    (
        $( $(#[$fm:meta])* $f:ident => $pre:literal, $suf:literal, $label:literal,
            $unit:literal, $conv:ident, $meaning:literal; )*
    ) => {
        /// A run's record at one separation (the registry's outputs), kept by `at_separation`.
        #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
        pub struct AtSeparation<R> {
            $( $(#[$fm])* pub $f: R, )*
        }

        impl AtSeparation<f64> {
            /// A separation not reached.
            pub const NONE: AtSeparation<f64> = AtSeparation { $( $f: f64::NAN, )* };
            /// Every output with its columns, in the parts' order.
            pub const OUTPUTS: &'static [SeparationOutput] = &[
                $( SeparationOutput {
                    field: stringify!($f),
                    columns: [concat!($pre, "1", $suf), concat!($pre, "2", $suf)],
                    labels: [
                        concat!($label, " at separation 1 [", $unit, "]"),
                        concat!($label, " at separation 2 [", $unit, "]"),
                    ],
                    unit: $unit,
                    conversion: Conversion::$conv,
                    meaning: $meaning,
                    value: |s| s.$f,
                }, )*
            ];
        }

        impl<R: Copy> AtSeparation<R> {
            /// Every field by name, in the registry's order.
            pub fn named(&self) -> Vec<(&'static str, R)> {
                vec![$( (stringify!($f), self.$f), )*]
            }
            /// Every field from its name.
            pub fn from_fn(mut f: impl FnMut(&'static str) -> R) -> Self {
                AtSeparation { $( $f: f(stringify!($f)), )* }
            }
            /// Every field through `f`.
            pub fn map_fields<T>(&self, mut f: impl FnMut(R) -> T) -> AtSeparation<T> {
                AtSeparation { $( $f: f(self.$f), )* }
            }
        }
    };
}

separation_registry! {
    /// Time of the separation \[s\].
    t => "t_sep", "_s", "t", "s", Si, "time of the separation";
    /// Altitude above Re \[m\].
    h => "h_at_sep", "_km", "h", "km", Kilo, "altitude above Re at the separation";
    /// Speed (the state's V) \[m/s\].
    v => "v_at_sep", "_mps", "V", "m/s", Si, "speed V at the separation";
    /// Dynamic pressure \[Pa\].
    qbar => "qbar_at_sep", "_pa", "qbar", "Pa", Si, "dynamic pressure at the separation";
    /// Angle of attack the aerodynamics saw (air-relative in wind) \[rad\].
    alpha => "alpha_at_sep", "_deg", "alpha", "deg", Degrees,
        "angle of attack at the separation, against the air (the paper's alpha = 0 constraint is at the first)";
    /// Pitch rate \[rad/s\].
    q => "q_at_sep", "_degps", "q", "deg/s", Degrees, "pitch rate at the separation";
}

/// The record at a separation at time `t`, from the state `x` and the evaluation `e` there
/// under the stage that separates (before the dropped mass leaves), on a planet of radius
/// `radius` \[m\].
pub(crate) fn at_separation<R: Real>(t: R, x: &[R; 7], e: &Eval<R>, radius: R) -> AtSeparation<R> {
    AtSeparation {
        t,
        h: x[0] - radius,
        v: x[2],
        qbar: e.qbar,
        alpha: e.alpha,
        q: x[6],
    }
}

/// The separation outputs as a Markdown table, `k` for the separation's number (docs/inputs.md
/// holds it; a test keeps the two equal).
pub fn markdown_table() -> String {
    super::peaks::outputs_table(
        AtSeparation::OUTPUTS
            .iter()
            .map(|o| (o.columns[0].replacen('1', "<k>", 1), o.unit, o.meaning)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// docs/inputs.md holds the registry's table of the separation outputs.
    #[test]
    fn the_docs_hold_the_table_of_the_separations() {
        super::super::peaks::assert_the_docs_hold(&markdown_table(), "the separation outputs");
    }

    /// Every column is its own, names the separation's number once, and differs from every
    /// maximum's.
    #[test]
    fn every_separation_column_is_its_own() {
        let mut cols: Vec<&str> = AtSeparation::OUTPUTS
            .iter()
            .flat_map(|o| o.columns)
            .chain(super::super::peaks::Peaks::OUTPUTS.iter().map(|o| o.column))
            .collect();
        let n = cols.len();
        cols.sort_unstable();
        cols.dedup();
        assert_eq!(cols.len(), n);
        for o in AtSeparation::OUTPUTS {
            for (k, c) in o.columns.iter().enumerate() {
                let digits: String = c.chars().filter(char::is_ascii_digit).collect();
                assert_eq!(digits, (k + 1).to_string(), "{c}");
            }
        }
        for (o, (f, _)) in AtSeparation::OUTPUTS.iter().zip(AtSeparation::NONE.named()) {
            assert_eq!(o.field, f);
        }
    }
}
