//! The independent check of a reference: its controls flown open-loop by another integrator
//! and code path (dimensional reduced equations, DOPRI5, cubic Hermite controls).

use super::reference::{Reference, Sample};
use crate::model::Stage;

impl Reference {
    /// Fly the solved controls open-loop with an independent integrator and code path: the
    /// dimensional reduced equations (dynamics::reduced_rhs), theta(t) and beta(t) interpolated
    /// (cubic Hermite) from the samples, adaptive Dormand-Prince 5(4) at rtol 1e-11. Returns the
    /// largest differences at the final time: (|dr| m, |dV| m/s, |dgamma| rad, |dm| kg).
    pub fn reintegration_check(&self) -> [f64; 4] {
        let x = self.reintegrated_final_state();
        let l = self.last();
        [
            (x[0] - l.r).abs(),
            (x[2] - l.v).abs(),
            (x[3] - l.gamma).abs(),
            (x[4] - l.m).abs(),
        ]
    }

    /// The final (r, phi, V, gamma, m) of the independent re-integration (see
    /// `reintegration_check`).
    pub fn reintegrated_final_state(&self) -> [f64; 5] {
        use crate::dynamics::reduced_rhs;
        let veh = self.problem.vehicle;
        let s = &self.samples;
        let segments: Vec<(usize, usize, Stage)> = self
            .problem
            .flown_stages()
            .into_iter()
            .map(|st| {
                let r = self.stage_range(st);
                (r.start, r.end - 1, st)
            })
            .collect();
        let mut x = [s[0].r, s[0].phi, s[0].v, s[0].gamma, s[0].m];
        for (a, b, stage) in segments {
            if a != 0 {
                x[4] = s[a].m; // the staging mass drop
            }
            let ctrl = |t: f64| -> (f64, f64) {
                let i = match s[a..=b].binary_search_by(|p| p.t.partial_cmp(&t).unwrap()) {
                    Ok(i) => (a + i).min(b - 1),
                    Err(i) => (a + i).saturating_sub(1).clamp(a, b - 1),
                };
                let (p0, p1) = (&s[i], &s[i + 1]);
                let h = p1.t - p0.t;
                let u = ((t - p0.t) / h).clamp(0.0, 1.0);
                // Hermite with finite-difference slopes (Catmull-Rom), within the segment.
                let slope = |j: usize, f: &dyn Fn(&Sample) -> f64| {
                    let (l, r) = (j.max(a + 1) - 1, (j + 1).min(b));
                    (f(&s[r]) - f(&s[l])) / (s[r].t - s[l].t)
                };
                let herm = |f: &dyn Fn(&Sample) -> f64| {
                    crate::integrate::hermite(f(p0), slope(i, f), f(p1), slope(i + 1, f), h, u)
                };
                (herm(&|p| p.theta), herm(&|p| p.beta))
            };
            let mut f = |t: f64, x: &[f64; 5]| {
                let (th, be) = ctrl(t);
                reduced_rhs(&veh, stage, x, th, be)
            };
            x = crate::integrate::dopri5(
                &mut f,
                s[a].t,
                s[b].t,
                &x,
                1e-11,
                &[1e-6, 1e-12, 1e-9, 1e-12, 1e-6],
            );
        }
        x
    }
}
