//! The pitch moment of inertia over mass: the paper's linear fit (Iyy = A m / m_t + B, paper
//! 2.1) or a table a vehicle file gives (Iyy at mass knots), interpolated C1 (cubic Hermite
//! with Fritsch-Carlson slopes: no overshoot, so a table of positive values stays positive
//! between its knots), over any number of the model.
//!
//! Outside the knots (a documented rule, docs/vehicle.md): Iyy goes on along the end
//! interval's slope (C1 at the end knots). The vehicle file is refused where that line is not
//! positive at the stage's lowest mass or its ignition mass (definition::parse).

use super::knots::{held_to, hermite, hermite_weights, lift, monotone_slopes, KnotIndex};
use crate::num::Real;
use serde::Serialize;

/// Pitch moment of inertia over mass, as a stage's `pitch_inertia` gives it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "model", rename_all = "snake_case")]
pub enum PitchInertia {
    /// Iyy = a m / m_t + b (paper 2.1), m_t the normalising mass.
    Linear {
        /// \[kg m^2\]
        a: f64,
        /// \[kg m^2\]
        b: f64,
    },
    /// The vehicle's inertia table of this index (`VehicleDef::inertia`).
    Table { table: usize },
}

/// Iyy at mass knots, with the Hermite slopes at each knot.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InertiaTable {
    /// Stack mass \[kg\], strictly increasing.
    pub mass_kg: Vec<f64>,
    /// Iyy \[kg m^2\] and its slope \[m^2\] at each knot.
    pub iyy_kgm2: Vec<f64>,
    pub slope: Vec<f64>,
    /// The knots' index, for a lookup without search.
    #[serde(skip)]
    index: KnotIndex,
}

/// The numbers of one cell: (m0, width, Iyy and slope at both ends).
pub(crate) const CELL: usize = 6;

impl InertiaTable {
    /// A table from samples (mass \[kg\], Iyy \[kg m^2\]); the caller checks them (at least
    /// two, masses strictly increasing, values finite and positive).
    pub fn from_samples(mass_kg: &[f64], iyy_kgm2: &[f64]) -> InertiaTable {
        InertiaTable {
            mass_kg: mass_kg.to_vec(),
            iyy_kgm2: iyy_kgm2.to_vec(),
            slope: monotone_slopes(mass_kg, iyy_kgm2),
            index: KnotIndex::of(mass_kg),
        }
    }

    /// The cell of mass `m` \[kg\]: (m0, width, Iyy and slope at both ends); the first or last
    /// cell outside the knots.
    #[inline]
    fn cell(&self, m: f64) -> [f64; CELL] {
        self.cell_at(self.index.interval(&self.mass_kg, m))
    }

    /// Every cell in mass order, `CELL` numbers each: the layout the shaders read.
    pub(crate) fn cells(&self) -> impl Iterator<Item = [f64; CELL]> + '_ {
        (0..self.mass_kg.len() - 1).map(|i| self.cell_at(i))
    }

    /// Cell `i` (from knot i to knot i + 1).
    #[inline]
    fn cell_at(&self, i: usize) -> [f64; CELL] {
        [
            self.mass_kg[i],
            self.mass_kg[i + 1] - self.mass_kg[i],
            self.iyy_kgm2[i],
            self.slope[i],
            self.iyy_kgm2[i + 1],
            self.slope[i + 1],
        ]
    }

    /// Iyy \[kg m^2\] at mass `m` \[kg\] (one run).
    pub fn value(&self, m: f64) -> f64 {
        hermite_in_cell(m, self.cell(m))
    }
}

/// The cubic Hermite of a cell (m0, w, y0, d0, y1, d1) at `m`, and outside the cell the end's
/// value plus its slope times the distance (m - xc is zero inside).
#[inline(always)]
fn hermite_in_cell<R: Real>(m: R, [m0, w, y0, d0, y1, d1]: [R; 6]) -> R {
    let top = m0 + w;
    let xc = held_to(m, m0, top);
    let [b00, b10, b01, b11] = hermite_weights((xc - m0) / w);
    let b = [b00, b10 * w, b01, b11 * w];
    hermite(&b, y0, d0, y1, d1) + (m - xc) * R::select(m.lt(m0), d0, d1)
}

/// The vehicle's inertia tables (`PitchInertia::Table` indexes them), and whether some stage
/// uses the linear fit.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct InertiaTables {
    pub tables: Vec<InertiaTable>,
    pub linear: bool,
}

crate::num::shared_lane_field!(InertiaTables);

impl InertiaTables {
    /// Iyy \[kg m^2\] at mass `m` \[kg\] from table `index` of each run (lane), or `linear`
    /// where the index is negative (the stage's linear fit, already evaluated).
    #[inline(always)]
    pub fn at<R: Real>(&self, index: R, m: R, linear: R) -> R {
        let v = R::gather_values([index, m], |[k, m]| {
            self.tables[if k > 0.0 { k as usize } else { 0 }].cell(m)
        });
        let zero = R::splat(0.0);
        let [m0, w, y0, d0, y1, d1] = v;
        let cell = [lift(m0), lift(w), lift(y0), lift(d0), lift(y1), lift(d1)];
        let t = hermite_in_cell(m, cell);
        if self.linear {
            R::select(index.lt(zero), linear, t)
        } else {
            t
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    /// Linear data come back as the line, inside and outside the knots.
    #[test]
    fn a_table_of_a_line_is_the_line() {
        let line = |m: f64| 5.47844e8 * m / 1.3e6 + 2.622e6;
        let mass = [2.0e5, 5.0e5, 9.0e5, 1.4e6];
        let t = InertiaTable::from_samples(&mass, &mass.map(line));
        for m in [1.0e5, 2.0e5, 3.3e5, 7.7e5, 1.4e6, 1.5e6] {
            assert!(
                (t.value(m) - line(m)).abs() <= 1e-9 * line(m),
                "m = {m}: {} vs {}",
                t.value(m),
                line(m)
            );
        }
    }

    /// C1: value and slope agree on either side of every knot (dual numbers), and the slope
    /// at a knot is the Fritsch-Carlson slope.
    #[test]
    fn the_interpolant_is_c1_across_knots() {
        let mass = [1.0e5, 2.0e5, 4.5e5, 6.0e5, 1.0e6];
        let iyy = [1.0e6, 1.6e6, 4.0e6, 4.1e6, 9.0e6];
        let t = InertiaTables {
            tables: vec![InertiaTable::from_samples(&mass, &iyy)],
            linear: false,
        };
        let at = |m: f64| {
            let y = t.at(
                Dual64::from_re(0.0),
                Dual64::new(m, 1.0),
                Dual64::from_re(0.0),
            );
            (y.re, y.eps)
        };
        for (k, m) in mass.iter().enumerate() {
            let h = 1e-6 * m;
            let (below, here, above) = (at(m - h), at(*m), at(m + h));
            // Each side's value carried to the knot along its own slope is the knot's value.
            for (side, step) in [(below, h), (above, -h)] {
                let carried = side.0 + side.1 * step;
                assert!((carried - iyy[k]).abs() < 1e-9 * iyy[k], "value at {m}");
            }
            assert!(
                (below.1 - above.1).abs() < 1e-4 * (1.0 + below.1.abs()),
                "slope at {m}: {below:?} {above:?}"
            );
            // At the knot itself: its value and its Fritsch-Carlson slope (the derivative
            // passes through the cell's end, not the clamp).
            assert_eq!(here.0, iyy[k]);
            let d = t.tables[0].slope[k];
            assert!(
                (here.1 - d).abs() < 1e-9 * (1.0 + d.abs()),
                "slope at {m}: {here:?} vs {d}"
            );
        }
        // Between knots, no overshoot on monotone data.
        for i in 0..=1000 {
            let m = 1.0e5 + 9.0e5 * i as f64 / 1000.0;
            let (y, _) = at(m);
            assert!((1.0e6..=9.0e6).contains(&y), "m = {m}: {y}");
        }
    }

    /// A stage on the linear fit reads its own line where the vehicle also has tables.
    #[test]
    fn a_negative_index_reads_the_linear_fit() {
        let t = InertiaTables {
            tables: vec![InertiaTable::from_samples(&[1.0, 2.0], &[3.0, 5.0])],
            linear: true,
        };
        assert_eq!(t.at(-1.0, 1.5, 42.0), 42.0);
        assert!((t.at(0.0, 1.5, 42.0) - 4.0).abs() < 1e-12);
        assert!((t.at(0.0, 3.0, 42.0) - 7.0).abs() < 1e-12);
    }
}
