//! Multiple shooting for the reduced problem: the trajectory is cut into arcs (a few in each
//! stage), each integrated from its own unknown start; continuity, the staging conditions at
//! every separation and the terminal conditions close the system (paper 3.3). The Jacobian is
//! exact: each arc is integrated in dual numbers seeded on its start and its duration.

use super::hamiltonian::{hamiltonian_at, rates, Phase};
use super::problem::{Problem, TargetOrbit};
use nalgebra::{DMatrix, DVector, U1};
use num_dual::{DualNum, DualSVec64};
use rayon::prelude::*;

/// Dual number carrying derivatives with respect to an arc's 8 start values and its duration.
pub type ArcDual = DualSVec64<9>;

/// The arc layout and integration grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// Arcs in each stage flown, from the start's stage to the last (the paper's: 2 and 3).
    pub per_stage: Vec<usize>,
    /// RK4 steps in each arc.
    pub steps: Vec<usize>,
}

impl Layout {
    pub fn arcs(&self) -> usize {
        self.per_stage.iter().sum()
    }
    /// Separations the solve crosses.
    pub fn stagings(&self) -> usize {
        self.per_stage.len() - 1
    }
    /// The place among the flown stages (0: the start's) of arc `k`.
    pub fn stage_of_arc(&self, k: usize) -> usize {
        let mut first = 0;
        for (j, n) in self.per_stage.iter().enumerate() {
            if k < first + n {
                return j;
            }
            first += n;
        }
        panic!("arc {k} beyond the layout's {} arcs", self.arcs())
    }
    /// The first arc of flown stage `j`.
    pub fn first_arc(&self, j: usize) -> usize {
        self.per_stage[..j].iter().sum()
    }
    /// Choose steps per arc for a step of about `dt` seconds, given `per_stage` arcs over
    /// stages of `seconds` each.
    pub fn new(per_stage: &[usize], seconds: &[f64], dt: f64) -> Self {
        assert_eq!(per_stage.len(), seconds.len(), "one duration per stage");
        let mut steps = Vec::new();
        for (&n, &s) in per_stage.iter().zip(seconds) {
            for _ in 0..n {
                steps.push(((s / n as f64) / dt).ceil().max(4.0) as usize);
            }
        }
        Layout {
            per_stage: per_stage.to_vec(),
            steps,
        }
    }
}

/// Positions of the unknowns in the vector X: lambda(t0) (4), the nodes of arcs 1.. (8
/// each), one nu per separation crossed, the true anomaly of insertion nu_f, t_f.
#[derive(Clone, Copy, Debug)]
pub struct Columns {
    pub arcs: usize,
    pub stagings: usize,
    /// Whether gamma(t0) is an unknown (`Start::free_gamma`): it then takes lambda_gamma(t0)'s
    /// column, and lambda_gamma(t0) is held.
    pub free_gamma: bool,
}

impl Columns {
    /// Start of the node unknowns of arc k >= 1.
    pub fn node(&self, k: usize) -> usize {
        4 + 8 * (k - 1)
    }
    /// The multiplier of separation `j` (0: the first the solve crosses; the paper's nu_10).
    pub(crate) fn nu_staging(&self, j: usize) -> usize {
        debug_assert!(j < self.stagings);
        4 + 8 * (self.arcs - 1) + j
    }
    /// The true anomaly of insertion on the target orbit.
    pub(crate) fn anomaly(&self) -> usize {
        4 + 8 * (self.arcs - 1) + self.stagings
    }
    pub fn t_f(&self) -> usize {
        self.anomaly() + 1
    }
    pub fn len(&self) -> usize {
        self.t_f() + 1
    }
    /// Never true (t_f is always an unknown); for API symmetry with `len`.
    pub fn is_empty(&self) -> bool {
        false
    }
    /// Columns of the 8 start values of arc k (None where fixed: the state at t0, or with a
    /// free gamma(t0) the state but gamma, and lambda_gamma(t0)).
    pub fn start(&self, k: usize) -> [Option<usize>; 8] {
        if k == 0 && self.free_gamma {
            [None, None, Some(2), None, Some(0), Some(1), None, Some(3)]
        } else if k == 0 {
            [None, None, None, None, Some(0), Some(1), Some(2), Some(3)]
        } else {
            std::array::from_fn(|i| Some(self.node(k) + i))
        }
    }
}

/// Integrate y' = duration * rates(y) over s in [0, 1] with `steps` RK4 steps.
pub(crate) fn integrate_arc<T: DualNum<f64> + Copy>(
    ph: &Phase,
    y0: [T; 8],
    duration: T,
    steps: usize,
) -> [T; 8] {
    let h = 1.0 / steps as f64;
    let mut y = y0;
    let f = |y: &[T; 8]| {
        let r = rates(ph, y);
        r.map(|v| v * duration)
    };
    for _ in 0..steps {
        y = crate::integrate::rk4_step(&mut |_, y: &[T; 8]| f(y), 0.0, &y, h);
    }
    y
}

/// The multiple-shooting system of one problem.
#[derive(Clone, Debug)]
pub struct Shooting {
    pub problem: Problem,
    pub layout: Layout,
    pub cols: Columns,
}

/// One arc as laid out by X.
struct ArcSpec {
    phase: Phase,
    y0: [f64; 8],
    duration: f64,
    steps: usize,
    /// d duration / d t_f (0 for stage-1 arcs).
    dur_dtf: f64,
}

impl Shooting {
    pub fn new(problem: Problem, layout: Layout) -> Self {
        assert_eq!(
            layout.per_stage.len(),
            problem.flown_stages().len(),
            "the layout has arcs in every stage flown"
        );
        let cols = Columns {
            arcs: layout.arcs(),
            stagings: layout.stagings(),
            free_gamma: problem.start.free_gamma.is_some(),
        };
        Shooting {
            problem,
            layout,
            cols,
        }
    }

    /// Number of unknowns (= number of residuals).
    pub fn len(&self) -> usize {
        self.cols.len()
    }
    /// Never true (there is always t_f to solve for).
    pub fn is_empty(&self) -> bool {
        self.cols.is_empty()
    }

    fn arc_specs(&self, x: &DVector<f64>) -> Vec<ArcSpec> {
        let p = &self.problem;
        let z0 = p.start.normalised(&p.scales());
        let stages = p.flown_stages();
        let fixed = p.stage_durations();
        let t_last = p.last_stage_ignition();
        let tf = x[self.cols.t_f()];
        let last = stages.len() - 1;
        (0..self.layout.arcs())
            .map(|k| {
                let y0 = match (k, p.start.free_gamma) {
                    (0, None) => [z0[0], z0[1], z0[2], z0[3], x[0], x[1], x[2], x[3]],
                    (0, Some(l)) => [z0[0], z0[1], x[2], z0[3], x[0], x[1], l, x[3]],
                    _ => std::array::from_fn(|i| x[self.cols.node(k) + i]),
                };
                let j = self.layout.stage_of_arc(k);
                let n = self.layout.per_stage[j] as f64;
                let (duration, dur_dtf) = if j < last {
                    (fixed[j] / n, 0.0)
                } else {
                    ((tf - t_last) / n, 1.0 / n)
                };
                ArcSpec {
                    phase: p.phase(stages[j]),
                    y0,
                    duration,
                    steps: self.layout.steps[k],
                    dur_dtf,
                }
            })
            .collect()
    }

    /// Ends of every arc (f64).
    pub(crate) fn arc_ends(&self, x: &DVector<f64>) -> Vec<[f64; 8]> {
        self.arc_specs(x)
            .par_iter()
            .map(|a| integrate_arc(&a.phase, a.y0, a.duration, a.steps))
            .collect()
    }

    /// Starts of every arc (f64), with each arc's phase and duration.
    pub(crate) fn arc_starts(&self, x: &DVector<f64>) -> Vec<([f64; 8], Phase, f64, usize)> {
        self.arc_specs(x)
            .into_iter()
            .map(|a| (a.y0, a.phase, a.duration, a.steps))
            .collect()
    }

    /// The residual vector F(X).
    pub fn residual(&self, x: &DVector<f64>) -> DVector<f64> {
        let ends = self.arc_ends(x);
        self.assemble(x, &ends, None).0
    }

    /// F(X) and its Jacobian.
    pub fn residual_and_jacobian(&self, x: &DVector<f64>) -> (DVector<f64>, DMatrix<f64>) {
        let specs = self.arc_specs(x);
        let duals: Vec<([f64; 8], [[f64; 9]; 8])> = specs
            .par_iter()
            .map(|a| {
                let y0: [ArcDual; 8] =
                    std::array::from_fn(|i| ArcDual::from_re(a.y0[i]).derivative(i));
                let dur = ArcDual::from_re(a.duration).derivative(8);
                let e = integrate_arc(&a.phase, y0, dur, a.steps);
                let re = e.map(|v| v.re);
                let d = e.map(|v| {
                    let g = v.eps.unwrap_generic(nalgebra::Const::<9>, U1);
                    std::array::from_fn(|j| g[j])
                });
                (re, d)
            })
            .collect();
        let ends: Vec<[f64; 8]> = duals.iter().map(|d| d.0).collect();
        let sens: Vec<[[f64; 9]; 8]> = duals.iter().map(|d| d.1).collect();
        let (f, j) = self.assemble(x, &ends, Some((&specs, &sens)));
        (f, j.expect("jacobian requested"))
    }

    /// Assemble residuals (and, given arc sensitivities, the Jacobian).
    #[allow(clippy::type_complexity)]
    fn assemble(
        &self,
        x: &DVector<f64>,
        ends: &[[f64; 8]],
        sens: Option<(&[ArcSpec], &[[[f64; 9]; 8]])>,
    ) -> (DVector<f64>, Option<DMatrix<f64>>) {
        let p = &self.problem;
        let c = self.cols;
        let n = c.len();
        let k_arcs = self.layout.arcs();
        let mut f = DVector::zeros(n);
        let mut jac = sens.map(|_| DMatrix::zeros(n, n));
        let node = |k: usize| -> [f64; 8] { std::array::from_fn(|i| x[c.node(k) + i]) };
        let tf_col = c.t_f();
        // d(arc end)/dX, added into row `row` scaled by `w` for output component `i`.
        let add_end = |jac: &mut DMatrix<f64>, row: usize, k: usize, i: usize, w: f64| {
            let (specs, s) = sens.unwrap();
            for (jj, col) in c.start(k).iter().enumerate() {
                if let Some(col) = col {
                    jac[(row, *col)] += w * s[k][i][jj];
                }
            }
            if specs[k].dur_dtf != 0.0 {
                jac[(row, tf_col)] += w * s[k][i][8] * specs[k].dur_dtf;
            }
        };
        let mut row = 0;
        let stages = p.flown_stages();
        for k in 0..k_arcs - 1 {
            let j = self.layout.stage_of_arc(k);
            let staging_here = self.layout.stage_of_arc(k + 1) != j;
            let mut target = ends[k];
            if staging_here {
                target[3] -= p.dropped_normalised(stages[j]);
                target[7] += x[c.nu_staging(j)];
            }
            let next = node(k + 1);
            for i in 0..8 {
                f[row + i] = next[i] - target[i];
                if let Some(jm) = jac.as_mut() {
                    jm[(row + i, c.node(k + 1) + i)] += 1.0;
                    add_end(jm, row + i, k, i, -1.0);
                    if staging_here && i == 7 {
                        jm[(row + i, c.nu_staging(j))] -= 1.0;
                    }
                }
            }
            row += 8;
            if staging_here {
                // H continuous across staging: H(end of the stage) - H(start of the next).
                let (h1, g1) = h_and_grad(&p.phase(stages[j]), &ends[k]);
                let (h2, g2) = h_and_grad(&p.phase(stages[j + 1]), &next);
                f[row] = h1 - h2;
                if let Some(jm) = jac.as_mut() {
                    for i in 0..8 {
                        add_end(jm, row, k, i, g1[i]);
                        jm[(row, c.node(k + 1) + i)] -= g2[i];
                    }
                }
                row += 1;
            }
        }
        // Terminal conditions: on the orbit at nu_f (3), nu_f's condition, lambda_m = -1,
        // H(t_f) = 0.
        let yf = ends[k_arcs - 1];
        let orbit = p.terminal();
        let seeds: [DualSVec64<9>; 9] = std::array::from_fn(|i| {
            let v = if i < 8 { yf[i] } else { x[c.anomaly()] };
            DualSVec64::from_re(v).derivative(i)
        });
        let yd: [DualSVec64<9>; 8] = std::array::from_fn(|i| seeds[i]);
        let term = terminal_residual(&yd, seeds[8], &orbit);
        let (hf, ghf) = h_and_grad(&p.phase(p.last_stage()), &yf);
        for (i, t) in term.iter().enumerate() {
            f[row + i] = t.re;
            if let Some(j) = jac.as_mut() {
                let g = t.eps.unwrap_generic(nalgebra::Const::<9>, U1);
                for q in 0..8 {
                    add_end(j, row + i, k_arcs - 1, q, g[q]);
                }
                j[(row + i, c.anomaly())] += g[8];
            }
        }
        row += term.len();
        f[row] = hf;
        if let Some(j) = jac.as_mut() {
            for (q, g) in ghf.iter().enumerate().take(8) {
                add_end(j, row, k_arcs - 1, q, *g);
            }
        }
        row += 1;
        debug_assert_eq!(row, n);
        (f, jac)
    }
}

/// H at the optimal control and its gradient in y.
pub(crate) fn h_and_grad(ph: &Phase, y: &[f64; 8]) -> (f64, [f64; 8]) {
    let yd: [DualSVec64<8>; 8] = std::array::from_fn(|i| DualSVec64::from_re(y[i]).derivative(i));
    let h = hamiltonian_at(ph, &yd);
    let g = h.eps.unwrap_generic(nalgebra::Const::<8>, U1);
    (h.re, std::array::from_fn(|i| g[i]))
}

/// The terminal conditions at the state and costates `y` with the true anomaly of insertion
/// `nu` (normalised units). With psi = (r, V, gamma) - orbit(nu) and J = -m(t_f), the
/// transversality conditions (eq. 3.6d) make (lambda_r, lambda_V, lambda_gamma)(t_f) the
/// multipliers of psi, so they are eliminated:
/// - psi = 0: the state is on the orbit at nu (3 rows);
/// - nu's own condition: where the optimum chooses it, d(nu . psi)/d nu = 0, that is
///   lambda . (d orbit / d nu) = 0, written divided by e (`TargetOrbit::tangent`) so that it
///   holds as e -> 0; where the insertion is fixed, nu = nu_fixed;
/// - lambda_m(t_f) = -1.
///
/// Every target from circular to e -> 1 is regular here, where the paper's
/// psi_13 = ... + 1 - e_f^2 loses its gradient at e_f = 0.
pub(crate) fn terminal_residual<T: DualNum<f64> + Copy>(
    y: &[T; 8],
    nu: T,
    orbit: &TargetOrbit,
) -> [T; 5] {
    let z = orbit.state(nu);
    let anomaly = match orbit.fixed_anomaly {
        Some(fixed) => nu - fixed,
        None => {
            let d = orbit.tangent(nu);
            y[4] * d[0] + y[5] * d[1] + y[6] * d[2]
        }
    };
    [y[0] - z[0], y[1] - z[1], y[2] - z[2], anomaly, y[7] + 1.0]
}
