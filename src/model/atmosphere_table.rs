//! Tabulated atmospheres: density and speed of sound over altitude, interpolated C1 (cubic
//! Hermite in ln(rho) and a between the knots, so that the optimal-control solver's Newton
//! iterations and dual numbers see continuous derivatives), over any number of the model. The
//! US Standard Atmosphere 1976 is one such table, sampled from the standard's equations at
//! load; a vehicle file may give its own.
//!
//! Outside the knots (a documented rule, docs/vehicle.md): below the first, ln(rho) and a go on
//! along their end slopes; above the last, ln(rho) along its end slope (an exponential decay
//! with the top's scale height) and a is held.

use super::knots::{held_to, hermite, hermite_weights, monotone_slopes, KnotIndex};
use crate::num::{Kernels, Real};
use serde::Serialize;

/// Knots and values of a tabulated atmosphere, with the Hermite slopes at each knot.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AtmosphereTable {
    /// Altitudes above the planet's radius \[km\], strictly increasing.
    pub h_km: Vec<f64>,
    /// ln of density \[kg/m^3\] and its slope \[1/km\].
    pub ln_rho: Vec<f64>,
    pub ln_rho_slope: Vec<f64>,
    /// Speed of sound \[m/s\] and its slope \[m/s per km\].
    pub sound: Vec<f64>,
    pub sound_slope: Vec<f64>,
    /// The density at each knot, exp(ln rho) (a number type that loses digits of a large
    /// argument takes the density from the cell's knot: Kernels::exp_from).
    #[serde(skip)]
    rho_at_knot: Vec<f64>,
    /// The knots' index, for a lookup without search.
    #[serde(skip)]
    index: KnotIndex,
}

/// The numbers of one cell: (h0, width, ln rho and slope at both ends, a and slope at both
/// ends, the density at h0).
pub(crate) const CELL: usize = 11;

impl AtmosphereTable {
    /// A table from samples (altitude \[km\], density \[kg/m^3\], speed of sound \[m/s\]):
    /// slopes by Fritsch-Carlson, so the interpolant is C1 and keeps each sequence's
    /// monotonicity. The caller checks the samples (strictly increasing altitudes, positive
    /// values, at least two).
    pub fn from_samples(h_km: &[f64], rho: &[f64], sound: &[f64]) -> AtmosphereTable {
        let ln_rho: Vec<f64> = rho.iter().map(|r| r.ln()).collect();
        AtmosphereTable {
            h_km: h_km.to_vec(),
            rho_at_knot: ln_rho.iter().map(|l| l.exp()).collect(),
            ln_rho_slope: monotone_slopes(h_km, &ln_rho),
            ln_rho,
            sound_slope: monotone_slopes(h_km, sound),
            sound: sound.to_vec(),
            index: KnotIndex::of(h_km),
        }
    }

    /// The US Standard Atmosphere 1976 to 86 km, isothermal above (at the 86 km temperature,
    /// 186.87 K), sampled every 0.25 km to 100 km and every 1 km to 200 km, with knots at the
    /// standard's layer boundaries; slopes from the standard's equations (the mean of both
    /// sides at a boundary, where the standard's temperature has a kink).
    pub fn us1976() -> AtmosphereTable {
        let mut h: Vec<f64> = (0..400).map(|i| i as f64 * 0.25).collect();
        h.extend((100..=200).map(|i| i as f64));
        h.extend(us1976::boundaries_km());
        h.sort_by(f64::total_cmp);
        h.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        let d = 1e-4;
        let f = |z: f64| {
            let (rho, a) = us1976::at(z);
            (rho.ln(), a)
        };
        let (mut lr, mut ls, mut a, mut az) = (vec![], vec![], vec![], vec![]);
        for &z in &h {
            let (l0, a0) = f(z);
            let (lp, ap) = f(z + d);
            let (lm, am) = f((z - d).max(0.0));
            let dz = z + d - (z - d).max(0.0);
            lr.push(l0);
            ls.push((lp - lm) / dz);
            a.push(a0);
            az.push((ap - am) / dz);
        }
        AtmosphereTable {
            index: KnotIndex::of(&h),
            rho_at_knot: lr.iter().map(|l| l.exp()).collect(),
            h_km: h,
            ln_rho: lr,
            ln_rho_slope: ls,
            sound: a,
            sound_slope: az,
        }
    }

    /// Cell `i` (from knot i to knot i + 1) as its `CELL` numbers.
    fn cell_at(&self, i: usize) -> [f64; CELL] {
        [
            self.h_km[i],
            self.h_km[i + 1] - self.h_km[i],
            self.ln_rho[i],
            self.ln_rho_slope[i],
            self.ln_rho[i + 1],
            self.ln_rho_slope[i + 1],
            self.sound[i],
            self.sound_slope[i],
            self.sound[i + 1],
            self.sound_slope[i + 1],
            self.rho_at_knot[i],
        ]
    }

    /// Every cell in altitude order, `CELL` numbers each: the layout the shaders read.
    pub(crate) fn cells(&self) -> impl Iterator<Item = [f64; CELL]> + '_ {
        (0..self.h_km.len() - 1).map(|i| self.cell_at(i))
    }

    /// The cell of altitude `x` \[km\] (the first or last cell outside the knots).
    fn cell(&self, x: f64) -> [f64; CELL] {
        self.cell_at(self.index.interval(&self.h_km, x))
    }

    /// (ln density, speed of sound) at altitude `h_km`, C1 in the altitude.
    #[inline(always)]
    pub fn at<R: Real>(&self, h_km: R) -> (R, R) {
        let (ln_rho, sound, _) = self.in_cell(h_km);
        (ln_rho, sound)
    }

    /// (density, speed of sound) at altitude `h_km`: exp of `at`'s ln density, with the
    /// cell's knot for the number types that take it (Kernels::exp_from).
    #[inline(always)]
    pub fn density_and_sound<R: Real, K: Kernels<R>>(&self, h_km: R) -> (R, R) {
        let (ln_rho, sound, (l0, rho0)) = self.in_cell(h_km);
        (K::exp_from(ln_rho, l0, rho0), sound)
    }

    /// `at`, with the cell's (ln rho, rho) at its first knot.
    #[inline(always)]
    fn in_cell<R: Real>(&self, h_km: R) -> (R, R, (R, R)) {
        let [h0, w, l0, ml0, l1, ml1, a0, ma0, a1, ma1, rho0] = h_km.gather(|x| self.cell(x));
        let top = h0 + w;
        // Inside the cell the Hermite cubic; outside the knots the end value plus the rule's
        // straight line (x - xc is zero inside).
        let xc = held_to(h_km, h0, top);
        let [b00, b10, b01, b11] = hermite_weights((xc - h0) / w);
        let b = [b00, b10 * w, b01, b11 * w];
        let beyond = h_km - xc;
        let below = h_km.lt(h0);
        let zero = R::splat(0.0);
        let ln_rho = hermite(&b, l0, ml0, l1, ml1) + beyond * R::select(below, ml0, ml1);
        let sound = hermite(&b, a0, ma0, a1, ma1) + beyond * R::select(below, ma0, zero);
        (ln_rho, sound, (l0, rho0))
    }
}

/// The US Standard Atmosphere 1976 (NOAA/NASA/USAF, 1976), lower atmosphere to 86 km
/// geometric (84.852 km geopotential), isothermal above.
pub mod us1976 {
    /// Earth radius for geopotential altitude \[km\].
    const R0_KM: f64 = 6356.766;
    /// Standard gravity \[m/s^2\], molar mass of air \[kg/mol\], gas constant \[J/(mol K)\],
    /// ratio of specific heats.
    const G0: f64 = 9.80665;
    const M: f64 = 0.028_964_4;
    const R_STAR: f64 = 8.314_32;
    const GAMMA: f64 = 1.4;
    /// Sea-level pressure \[Pa\].
    const P0: f64 = 101_325.0;
    /// Layer bases: geopotential altitude \[km\], temperature \[K\], lapse rate \[K/km\]; the
    /// last row the top of the standard's lower atmosphere (86 km geometric), isothermal above.
    const LAYERS: [(f64, f64, f64); 8] = [
        (0.0, 288.15, -6.5),
        (11.0, 216.65, 0.0),
        (20.0, 216.65, 1.0),
        (32.0, 228.65, 2.8),
        (47.0, 270.65, 0.0),
        (51.0, 270.65, -2.8),
        (71.0, 214.65, -2.0),
        (84.852, 186.946, 0.0),
    ];

    /// Pressure at the base of layer `b` with temperature `t` at geopotential `hk` \[km\] in it.
    fn pressure_in(b: usize, p_b: f64, hk: f64) -> (f64, f64) {
        let (h_b, t_b, l_b) = LAYERS[b];
        let t = t_b + l_b * (hk - h_b);
        let p = if l_b == 0.0 {
            p_b * (-G0 * M * (hk - h_b) * 1e3 / (R_STAR * t_b)).exp()
        } else {
            p_b * (t_b / t).powf(G0 * M / (R_STAR * l_b * 1e-3))
        };
        (p, t)
    }

    /// The layer boundaries in geometric altitude \[km\].
    pub fn boundaries_km() -> Vec<f64> {
        LAYERS[1..]
            .iter()
            .map(|(h, _, _)| R0_KM * h / (R0_KM - h))
            .collect()
    }

    /// Density \[kg/m^3\] and speed of sound \[m/s\] at geometric altitude `z_km` (>= 0).
    pub fn at(z_km: f64) -> (f64, f64) {
        let hk = R0_KM * z_km / (R0_KM + z_km);
        let mut p_b = P0;
        let mut b = 0;
        while b + 1 < LAYERS.len() && hk >= LAYERS[b + 1].0 {
            p_b = pressure_in(b, p_b, LAYERS[b + 1].0).0;
            b += 1;
        }
        let (p, t) = pressure_in(b, p_b, hk);
        (p * M / (R_STAR * t), (GAMMA * R_STAR * t / M).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The standard's tabulated values (US Standard Atmosphere 1976, Table I; geometric
    /// altitude): density to 4 digits and speed of sound to 0.1 m/s.
    #[test]
    fn us1976_matches_the_standards_tables() {
        for (z, rho, a) in [
            (0.0, 1.2250, 340.29),
            (5.0, 0.73643, 320.55),
            (10.0, 0.41351, 299.53),
            (20.0, 0.088910, 295.07),
            (30.0, 0.018410, 301.71),
            (50.0, 0.0010269, 329.80),
            (70.0, 8.2829e-5, 297.06),
            (86.0, 6.958e-6, 274.10),
        ] {
            let (r, s) = us1976::at(z);
            assert!((r / rho - 1.0).abs() < 2e-3, "z = {z}: rho {r} vs {rho}");
            assert!((s - a).abs() < 0.1, "z = {z}: a {s} vs {a}");
            // And the table through its interpolation, between knots too.
        }
        // The table against the standard's equations between its knots, over the flight's
        // altitudes: C1 smoothing of the standard's temperature kinks costs at most 1e-3 in
        // density and 0.2 m/s in the speed of sound, next to the layer boundaries.
        let t = AtmosphereTable::us1976();
        let (mut worst_rho, mut worst_a) = (0.0f64, 0.0f64);
        for i in 0..2000 {
            let z = 0.0613 + i as f64 * 0.1;
            let (lr, ts) = t.at(z);
            let (r2, s2) = us1976::at(z);
            worst_rho = worst_rho.max((lr.exp() / r2 - 1.0).abs());
            worst_a = worst_a.max((ts - s2).abs());
        }
        println!(
            "US 1976 table against its equations: density {worst_rho:.2e}, a {worst_a:.3} m/s"
        );
        assert!(worst_rho < 1e-3 && worst_a < 0.2, "{worst_rho} {worst_a}");
    }

    /// C1 at the knots (value and slope continuous from both sides), and the rule outside.
    #[test]
    fn the_interpolant_is_c1_and_extends_by_its_rule() {
        let t = AtmosphereTable::from_samples(
            &[0.0, 10.0, 25.0, 60.0],
            &[1.2, 0.4, 0.04, 3e-4],
            &[340.0, 300.0, 296.0, 310.0],
        );
        use num_dual::Dual64;
        for k in [10.0, 25.0] {
            let (l_lo, a_lo) = t.at(Dual64::new(k - 1e-9, 1.0));
            let (l_hi, a_hi) = t.at(Dual64::new(k + 1e-9, 1.0));
            assert!((l_lo.re - l_hi.re).abs() < 1e-8 && (l_lo.eps - l_hi.eps).abs() < 1e-6);
            assert!((a_lo.re - a_hi.re).abs() < 1e-6 && (a_lo.eps - a_hi.eps).abs() < 1e-5);
        }
        let (l, a) = t.at(80.0);
        assert!((a - 310.0).abs() < 1e-12, "a held above the table");
        let (l60, _) = t.at(60.0);
        assert!(l < l60, "density decays above the table");
        assert!(t.at(5.0).0 < 1.2f64.ln() && t.at(5.0).0 > 0.4f64.ln());
    }
}
