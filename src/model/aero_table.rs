//! Tabulated aerodynamics: C_L, C_D and C_M over Mach x alpha, as a vehicle file gives them
//! (`[aerodynamics] model = "table"`, docs/vehicle.md), interpolated C1 so that the
//! optimal-control solver's Newton iterations and dual numbers see continuous derivatives:
//! bicubic Hermite in each cell of the grid, with the knots' slopes from the parabola through
//! each knot and its two neighbours along each axis (one-sided at the ends; the cross slope the
//! same rule applied to the Mach slopes along alpha). The rule reproduces polynomials of
//! degree two in each axis exactly (Appendix A's C_D is quadratic in alpha, its C_L and C_M
//! linear).
//!
//! Outside the table's box (Mach or alpha beyond the first or last knot) the coefficients are
//! those of the nearest point of the box, and the evaluation says so (`Coefficients::outside`):
//! the closed loop ends such a run as `out_of_table` unless the dynamic pressure is below the
//! table's `clamp_below_qbar_pa` (sim::Status::OutOfTable), and a reference that leaves the
//! box is refused.

use super::knots::{lift, KnotIndex};
use crate::num::{Mask, Real};
use serde::Serialize;

/// The Hermite basis on \[0, 1\] in the power basis: h00, h10, h01, h11, each as the
/// coefficients of 1, t, t^2, t^3.
const HERMITE: [[f64; 4]; 4] = [
    [1.0, 0.0, -3.0, 2.0],
    [0.0, 1.0, -2.0, 1.0],
    [0.0, 0.0, 3.0, -2.0],
    [0.0, 0.0, -1.0, 1.0],
];

/// Values a cell lookup returns: Mach and alpha of its corner and its widths, the table's
/// clamp floor, then 16 bicubic coefficients for each of C_L, C_D, C_M.
pub(crate) const CELL_VALUES: usize = 5 + 48;

/// One aerodynamic table over Mach x alpha.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AeroTable {
    /// Mach knots, strictly increasing.
    pub mach: Vec<f64>,
    /// Angle-of-attack knots \[deg\], strictly increasing.
    pub alpha_deg: Vec<f64>,
    /// One row per Mach knot, one column per alpha knot.
    pub cl: Vec<Vec<f64>>,
    pub cd: Vec<Vec<f64>>,
    pub cm: Vec<Vec<f64>>,
    /// Below this dynamic pressure \[Pa\] a flight outside the box is flown on with the
    /// nearest edge's coefficients; at or above it, the run ends `out_of_table`.
    pub clamp_below_qbar_pa: f64,
    /// Per cell (Mach cell i, alpha cell j at i (n_alpha - 1) + j), what a lookup returns
    /// (`CELL_VALUES`): its corner and widths, the clamp floor, then the bicubic coefficients
    /// c_kl of t^k u^l, C_L then C_D then C_M.
    #[serde(skip)]
    cells: Vec<[f64; CELL_VALUES]>,
    /// The knots' index, for a lookup without search.
    #[serde(skip)]
    mach_index: KnotIndex,
    #[serde(skip)]
    alpha_index: KnotIndex,
    /// An upper bound on |dC_M/d alpha| \[1/deg\] over the whole table.
    #[serde(skip)]
    cm_slope_bound: f64,
}

impl AeroTable {
    /// A table from its knots and values (rows per Mach knot). The caller checks them (strictly
    /// increasing knots, at least two of each, every row as long as the alpha knots, finite).
    pub fn new(
        mach: Vec<f64>,
        alpha_deg: Vec<f64>,
        cl: Vec<Vec<f64>>,
        cd: Vec<Vec<f64>>,
        cm: Vec<Vec<f64>>,
        clamp_below_qbar_pa: f64,
    ) -> AeroTable {
        let (nm, na) = (mach.len(), alpha_deg.len());
        let mut cells = vec![[0.0; CELL_VALUES]; (nm - 1) * (na - 1)];
        for i in 0..nm - 1 {
            for j in 0..na - 1 {
                cells[i * (na - 1) + j][..5].copy_from_slice(&[
                    mach[i],
                    mach[i + 1] - mach[i],
                    alpha_deg[j],
                    alpha_deg[j + 1] - alpha_deg[j],
                    clamp_below_qbar_pa,
                ]);
            }
        }
        let mut cm_slope_bound: f64 = 0.0;
        for (c, grid) in [&cl, &cd, &cm].into_iter().enumerate() {
            let slopes = Slopes::of(&mach, &alpha_deg, grid);
            for i in 0..nm - 1 {
                for j in 0..na - 1 {
                    let k = bicubic(&mach, &alpha_deg, grid, &slopes, i, j);
                    let cell = &mut cells[i * (na - 1) + j];
                    cell[5 + 16 * c..5 + 16 * c + 16].copy_from_slice(&k);
                    if c == 2 {
                        // |d/du sum c_kl t^k u^l| <= sum l |c_kl| on the unit square.
                        let b: f64 = (0..16).map(|n| (n % 4) as f64 * k[n].abs()).sum();
                        cm_slope_bound = cm_slope_bound.max(b / (alpha_deg[j + 1] - alpha_deg[j]));
                    }
                }
            }
        }
        AeroTable {
            mach_index: KnotIndex::of(&mach),
            alpha_index: KnotIndex::of(&alpha_deg),
            mach,
            alpha_deg,
            cl,
            cd,
            cm,
            clamp_below_qbar_pa,
            cells,
            cm_slope_bound,
        }
    }

    /// An upper bound on |dC_M/d alpha| \[1/deg\] anywhere in the table (the step control's
    /// pitch-mode bound, sim::step).
    pub fn cm_slope_bound(&self) -> f64 {
        self.cm_slope_bound
    }

    /// Every cell, `CELL_VALUES` numbers each, cell (i, j) at i (alpha knots - 1) + j: the
    /// layout the shaders read.
    pub(crate) fn cells(&self) -> impl Iterator<Item = &[f64; CELL_VALUES]> + '_ {
        self.cells.iter()
    }

    /// Whether (Mach, alpha \[deg\]) lies in the table's box (the knots' range, ends included;
    /// NaN lies outside).
    pub fn contains(&self, mach: f64, alpha_deg: f64) -> bool {
        let inside = |k: &[f64], x: f64| x >= k[0] && x <= k[k.len() - 1];
        inside(&self.mach, mach) && inside(&self.alpha_deg, alpha_deg)
    }

    /// The cell of (Mach, alpha) (the nearest cell outside the box), as `CELL_VALUES` numbers.
    #[inline]
    pub(crate) fn cell(&self, mach: f64, alpha_deg: f64) -> &[f64; CELL_VALUES] {
        let i = self.mach_index.interval(&self.mach, mach);
        let j = self.alpha_index.interval(&self.alpha_deg, alpha_deg);
        &self.cells[i * (self.alpha_deg.len() - 1) + j]
    }
}

/// The knots' slopes of one coefficient: along Mach, along alpha, and the cross slope.
struct Slopes {
    dm: Vec<Vec<f64>>,
    da: Vec<Vec<f64>>,
    dma: Vec<Vec<f64>>,
}

impl Slopes {
    fn of(mach: &[f64], alpha: &[f64], f: &[Vec<f64>]) -> Slopes {
        // dm[i][j]: slope along Mach at (i, j), from each alpha knot's column.
        let columns: Vec<Vec<f64>> = (0..alpha.len())
            .map(|j| {
                let col: Vec<f64> = f.iter().map(|row| row[j]).collect();
                parabola_slopes(mach, &col)
            })
            .collect();
        let dm: Vec<Vec<f64>> = (0..mach.len())
            .map(|i| columns.iter().map(|c| c[i]).collect())
            .collect();
        let da: Vec<Vec<f64>> = f.iter().map(|row| parabola_slopes(alpha, row)).collect();
        let dma: Vec<Vec<f64>> = dm.iter().map(|row| parabola_slopes(alpha, row)).collect();
        Slopes { dm, da, dma }
    }
}

/// The slope at each knot of the parabola through it and its neighbours (one-sided at the
/// ends; the secant with two knots): exact for polynomials of degree two.
pub(crate) fn parabola_slopes(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    if n == 2 {
        let d = (y[1] - y[0]) / (x[1] - x[0]);
        return vec![d, d];
    }
    // Derivative at x[at] of the parabola through knots i, i + 1, i + 2.
    let through = |i: usize, at: usize| {
        let (x0, x1, x2) = (x[i], x[i + 1], x[i + 2]);
        let z = x[at];
        y[i] * (2.0 * z - x1 - x2) / ((x0 - x1) * (x0 - x2))
            + y[i + 1] * (2.0 * z - x0 - x2) / ((x1 - x0) * (x1 - x2))
            + y[i + 2] * (2.0 * z - x0 - x1) / ((x2 - x0) * (x2 - x1))
    };
    (0..n)
        .map(|k| match k {
            0 => through(0, 0),
            k if k == n - 1 => through(n - 3, n - 1),
            k => through(k - 1, k),
        })
        .collect()
}

/// The bicubic coefficients c_kl (of t^k u^l, at 4 k + l) of cell (i, j), t and u its local
/// coordinates in \[0, 1\].
fn bicubic(
    mach: &[f64],
    alpha: &[f64],
    f: &[Vec<f64>],
    s: &Slopes,
    i: usize,
    j: usize,
) -> [f64; 16] {
    let (wm, wa) = (mach[i + 1] - mach[i], alpha[j + 1] - alpha[j]);
    // g[a][b]: a, b in (value at 0, slope at 0, value at 1, slope at 1) along t and u.
    let mut g = [[0.0; 4]; 4];
    for (a, (di, dt)) in [(0, false), (0, true), (1, false), (1, true)]
        .into_iter()
        .enumerate()
    {
        for (b, (dj, du)) in [(0, false), (0, true), (1, false), (1, true)]
            .into_iter()
            .enumerate()
        {
            let (ii, jj) = (i + di, j + dj);
            g[a][b] = match (dt, du) {
                (false, false) => f[ii][jj],
                (true, false) => s.dm[ii][jj] * wm,
                (false, true) => s.da[ii][jj] * wa,
                (true, true) => s.dma[ii][jj] * wm * wa,
            };
        }
    }
    let mut c = [0.0; 16];
    for k in 0..4 {
        for l in 0..4 {
            let mut sum = 0.0;
            for (a, ga) in g.iter().enumerate() {
                for (b, gab) in ga.iter().enumerate() {
                    sum += HERMITE[a][k] * HERMITE[b][l] * gab;
                }
            }
            c[4 * k + l] = sum;
        }
    }
    c
}

/// C_L, C_D, C_M of Appendix A's model or a table (before the run's scales and the stage's
/// drag factor), with whether the point lay outside the table's box.
#[derive(Clone, Copy, Debug)]
pub struct Coefficients<R> {
    pub cl: R,
    pub cd: R,
    pub cm: R,
    /// 1 where the point was outside the box (its coefficients are the nearest edge's), else 0.
    pub outside: R,
    /// The table's `clamp_below_qbar_pa` (0 for Appendix A).
    pub clamp_below_qbar: R,
}

/// Every table of a vehicle (stages refer to theirs by index), and whether some stage flies
/// Appendix A's model instead.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct AeroTables {
    pub tables: Vec<AeroTable>,
    pub appendix_a: bool,
}

crate::num::shared_lane_field!(AeroTables);

impl AeroTables {
    /// The coefficients at Mach `mach` and alpha `a_d` \[deg\] from table `index` (each run's
    /// own; a negative index, a stage on Appendix A, reads table 0 for a value its caller
    /// discards).
    #[inline(always)]
    pub fn at<R: Real>(&self, index: R, mach: R, a_d: R) -> Coefficients<R> {
        let v = R::gather_values([index, mach, a_d], |[k, m, a]| {
            *self.tables[if k > 0.0 { k as usize } else { 0 }].cell(m, a)
        });
        let zero = R::splat(0.0);
        let one = R::splat(1.0);
        let t = local(mach, v[0], v[1]);
        let u = local(a_d, v[2], v[3]);
        // Outside the box: t or u beyond [0, 1] (as `contains`, except at a last knot itself,
        // where the product by 1/w may leave t or u a few ulp above 1).
        let out = t.lt(zero).or(t.gt(one)).or(u.lt(zero)).or(u.gt(one));
        // There the nearest edge's: the local coordinates held to the cell.
        let (t, u) = (t.clamp(0.0, 1.0), u.clamp(0.0, 1.0));
        let (t2, u2) = (t * t, u * u);
        let powers = ([t, t2, t2 * t], [u, u2, u2 * u]);
        Coefficients {
            cl: eval_bicubic(&v[5..21], &powers),
            cd: eval_bicubic(&v[21..37], &powers),
            cm: eval_bicubic(&v[37..53], &powers),
            outside: R::select(out, one, zero),
            clamp_below_qbar: lift(v[4]),
        }
    }
}

// (Functions, not closures: the lane engine's target-feature code inlines only what is
// marked so.)

/// (x - x0) / w, the cell's local coordinate, with the cell's numbers as constants.
#[inline(always)]
fn local<R: Real>(x: R, x0: R::Value, w: R::Value) -> R {
    x.add_value(-x0)
        .mul_value(<R::Value as Real>::splat(1.0) / w)
}

/// sum_k t^k (sum_l c_kl u^l) from the powers (t, t^2, t^3), (u, u^2, u^3): the coefficients
/// enter as constants.
#[inline(always)]
fn eval_bicubic<R: Real>(c: &[R::Value], (t, u): &([R; 3], [R; 3])) -> R {
    bicubic_row(c, u, 0)
        + t[0] * bicubic_row(c, u, 1)
        + t[1] * bicubic_row(c, u, 2)
        + t[2] * bicubic_row(c, u, 3)
}

/// sum_l c_kl u^l.
#[inline(always)]
fn bicubic_row<R: Real>(c: &[R::Value], u: &[R; 3], k: usize) -> R {
    u[0].mul_value(c[4 * k + 1]).add_value(c[4 * k])
        + u[1].mul_value(c[4 * k + 2])
        + u[2].mul_value(c[4 * k + 3])
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    fn grid(mach: &[f64], alpha: &[f64], f: impl Fn(f64, f64) -> f64) -> Vec<Vec<f64>> {
        mach.iter()
            .map(|m| alpha.iter().map(|a| f(*m, *a)).collect())
            .collect()
    }

    fn table(mach: &[f64], alpha: &[f64], f: impl Fn(f64, f64) -> f64 + Copy) -> AeroTables {
        AeroTables {
            tables: vec![AeroTable::new(
                mach.to_vec(),
                alpha.to_vec(),
                grid(mach, alpha, f),
                grid(mach, alpha, |m, a| 2.0 * f(m, a)),
                grid(mach, alpha, |m, a| -f(m, a)),
                0.0,
            )],
            appendix_a: false,
        }
    }

    /// Quadratics in each axis (their product included) come back exactly, between the knots
    /// of an uneven grid.
    #[test]
    fn biquadratics_are_reproduced_exactly() {
        let mach = [0.0, 0.4, 0.9, 1.0, 1.7, 3.0];
        let alpha = [-10.0, -4.0, 0.0, 1.5, 6.0, 10.0];
        let f = |m: f64, a: f64| (0.3 - 0.2 * m + 0.05 * m * m) * (1.0 + 0.1 * a - 0.01 * a * a);
        let t = table(&mach, &alpha, f);
        for i in 0..=29 {
            for j in 0..=19 {
                let (m, a) = (0.1 * i as f64, -10.0 + j as f64);
                let c = t.at(0.0, m, a);
                assert!((c.cl - f(m, a)).abs() < 1e-12, "C_L at ({m}, {a})");
                assert!((c.cm + f(m, a)).abs() < 1e-12, "C_M at ({m}, {a})");
                assert_eq!(c.outside, 0.0);
            }
        }
    }

    /// C1: value and both slopes agree on either side of every knot line (dual numbers).
    #[test]
    fn the_interpolant_is_c1_across_knots() {
        let mach = [0.0, 0.5, 0.8, 1.2, 2.0];
        let alpha = [-8.0, -2.0, 0.0, 3.0, 8.0];
        let f = |m: f64, a: f64| (3.0 * m).sin() * (0.2 * a).cos() + 0.1 * a;
        let t = table(&mach, &alpha, f);
        let eps = 1e-9;
        let at = |m: f64, a: f64| {
            let dm = t.at(
                Dual64::from(0.0),
                Dual64::from(m).derivative(),
                Dual64::from(a),
            );
            let da = t.at(
                Dual64::from(0.0),
                Dual64::from(m),
                Dual64::from(a).derivative(),
            );
            (dm.cl.re, dm.cl.eps, da.cl.eps)
        };
        for &m in &mach[1..4] {
            for a in [-5.0, 1.0, 6.0] {
                let (lo, hi) = (at(m - eps, a), at(m + eps, a));
                assert!(
                    (lo.0 - hi.0).abs() < 1e-7
                        && (lo.1 - hi.1).abs() < 1e-6
                        && (lo.2 - hi.2).abs() < 1e-6,
                    "Mach knot {m}: {lo:?} {hi:?}"
                );
            }
        }
        for &a in &alpha[1..4] {
            for m in [0.3, 1.0, 1.5] {
                let (lo, hi) = (at(m, a - eps), at(m, a + eps));
                assert!(
                    (lo.0 - hi.0).abs() < 1e-7
                        && (lo.1 - hi.1).abs() < 1e-6
                        && (lo.2 - hi.2).abs() < 1e-6,
                    "alpha knot {a}: {lo:?} {hi:?}"
                );
            }
        }
    }

    /// Outside the box: the nearest edge's value, flagged; inside, not flagged.
    #[test]
    fn outside_the_box_is_the_edge_and_flagged() {
        let mach = [0.0, 1.0, 2.0];
        let alpha = [-5.0, 0.0, 5.0];
        let f = |m: f64, a: f64| m + 0.1 * a;
        let t = table(&mach, &alpha, f);
        for (m, a, edge) in [
            (2.5, 1.0, (2.0, 1.0)),
            (1.0, 9.0, (1.0, 5.0)),
            (-0.5, -7.0, (0.0, -5.0)),
        ] {
            let c = t.at(0.0, m, a);
            assert_eq!(c.outside, 1.0, "({m}, {a})");
            assert!((c.cl - f(edge.0, edge.1)).abs() < 1e-12, "({m}, {a})");
            assert!(!t.tables[0].contains(m, a));
        }
        let c = t.at(0.0, 2.0, 5.0);
        assert_eq!(c.outside, 0.0);
        assert!(t.tables[0].contains(2.0, 5.0));
    }

    /// The C_M slope bound holds on a fine sample of the table.
    #[test]
    fn the_moment_slope_bound_bounds_the_slope() {
        let mach = [0.0, 0.5, 1.0, 1.5, 3.0];
        let alpha = [-10.0, -3.0, 0.0, 4.0, 10.0];
        let f = |m: f64, a: f64| (2.0 * m).cos() * 0.01 * a + 0.002 * a * a;
        let t = table(&mach, &alpha, f);
        let bound = t.tables[0].cm_slope_bound();
        let mut worst: f64 = 0.0;
        for i in 0..=60 {
            for j in 0..=80 {
                let (m, a) = (0.05 * i as f64, -10.0 + 0.25 * j as f64);
                let c = t.at(
                    Dual64::from(0.0),
                    Dual64::from(m),
                    Dual64::from(a).derivative(),
                );
                worst = worst.max(c.cm.eps.abs());
            }
        }
        assert!(
            worst <= bound && bound < 4.0 * worst,
            "{worst} vs bound {bound}"
        );
    }
}
