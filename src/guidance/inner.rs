//! The inner (pitch) loop from singular perturbation theory (paper ch. 5): at a point of the
//! outer (reference) solution, the linearised inner problem in stretched time
//! tau = t / tau_p (eqs. 5.3-5.6) for (dtheta, dq, dlambda_theta, dlambda_q), q scaled by tau_p,
//! and the gains of the stable eigen-pair (eqs. 5.7-5.8): dbeta = K_btheta dtheta + K_bq dq.
//!
//! The Hamiltonian is H = lambda_x . f(x, theta, beta) + lambda_theta q + lambda_q g2, with
//! g2 = (M - T l sin beta) / (Iyy_n M_ref) (eq. 3.1g) and lambda_x the outer solution's
//! normalised costates. Every coefficient is a derivative of H or g2 taken by automatic
//! differentiation (docs/model.md R6). The gimbal perturbation comes from the linearised
//! H_beta = 0, dbeta = -(H_betatheta dtheta + g2_beta dlambda_q) / B_beta, where B_beta is
//! - `Consistent`: the true H_betabeta;
//! - `Paper`: the paper's printed B_beta (eq. 5.5), which adds the theta-curvature of drag
//!   and lift, -lambda_V D_thetatheta / m - lambda_gamma L_thetatheta / (m V) (docs/model.md R6).

use crate::dynamics::slow_rates;
use crate::model::{Stage, Vehicle};
use nalgebra::{Complex, SVector};
use num_dual::{hessian, DualNum};
use serde::{Deserialize, Serialize};

/// Which B_beta the linearised H_beta = 0 uses (docs/model.md R6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Variant {
    /// The paper's printed B_beta (its gains and tables were computed this way).
    #[default]
    Paper,
    /// The true H_betabeta.
    Consistent,
}

/// Which boundary layer the gains stabilise.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layer {
    /// Forward-time stable (initial layer): eigenvalues with negative real part.
    Forward,
    /// Backward-time stable (terminal layer before staging): positive real part.
    Backward,
}

impl Layer {
    pub fn name(self) -> &'static str {
        match self {
            Layer::Forward => "forward-stable",
            Layer::Backward => "backward-stable",
        }
    }
}

/// The eigenvalue structure of the inner matrix (the paper's four cases).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum EigenCase {
    /// Case 1: A24 A31 = 0, repeated real roots (generalised eigenvector).
    RepeatedReal,
    /// Case 2: A24 A31 > 0, four complex roots (real and imaginary parts of one eigenvector).
    Complex,
    /// Case 3: A24 A31 < 0 and -A34 > sqrt(-A24 A31): four distinct real roots.
    DistinctReal,
}

/// Why no inner gains exist at a point.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum InnerError {
    #[error(
        "case 4 (zero or imaginary eigenvalues: A34 = {a34:e}, A24 A31 = {a24a31:e}): the \
        stable-eigenvector construction fails at this node"
    )]
    Case4 { a34: f64, a24a31: f64 },
    #[error("B_beta = 0: the linearised H_beta = 0 cannot be solved for dbeta")]
    SingularBbeta,
    #[error("the {layer} layer has {found} eigenvalues on its side of the imaginary axis, not 2")]
    Layer { layer: &'static str, found: usize },
    #[error("the {layer} layer's eigenvectors do not span (dtheta, dq): det = {det:e}")]
    Degenerate { layer: &'static str, det: f64 },
    #[error(
        "the pitch-loop matrix is not finite (the pitch inertia, moment arm or aerodynamic \
        moment overflows f64 at this node): no gains"
    )]
    NonFinite,
}

/// A point of the outer solution: slow state (SI), normalised costates, controls.
#[derive(Clone, Copy, Debug)]
pub struct OuterPoint {
    pub stage: Stage,
    pub r: f64,
    pub v: f64,
    pub gamma: f64,
    pub m: f64,
    pub lambda: [f64; 4],
    pub theta: f64,
    pub beta: f64,
    pub lambda_q: f64,
}

/// The linearised inner problem at one point.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct InnerSystem {
    /// The 4x4 matrix of eq. 5.6 (rows dtheta, dq, dlambda_theta, dlambda_q).
    pub a: [[f64; 4]; 4],
    /// dbeta = kt dtheta + kl dlambda_q (eq. 5.5 solved for dbeta).
    pub dbeta_dtheta: f64,
    pub dbeta_dlambda_q: f64,
    pub case: EigenCase,
}

/// Inner gains (non-dimensional, q scaled by tau_p).
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct InnerGains {
    pub k_btheta: f64,
    pub k_bq: f64,
}

/// lambda_x . f and g2 at (theta, beta), normalised, for second derivatives.
fn h_and_g2<D: DualNum<f64> + Copy>(
    veh: &Vehicle,
    p: &OuterPoint,
    theta: D,
    beta: D,
) -> (D, D, D, D) {
    let sc = veh.scales();
    let (vs, ts) = (sc.velocity(), sc.time());
    let alpha = theta - p.gamma;
    let (d, f) = slow_rates(
        veh,
        p.stage,
        D::from(p.r),
        D::from(p.v),
        D::from(p.gamma),
        D::from(p.m),
        alpha,
        beta,
    );
    let n = crate::ocp::hamiltonian::to_normalised(&sc, &d);
    let lf = n[0] * p.lambda[0] + n[1] * p.lambda[1] + n[2] * p.lambda[2] + n[3] * p.lambda[3];
    let iyy_n = veh.iyy(p.stage, p.m) / sc.iyy_ref;
    let g2 = (f.moment - f.thrust * veh.moment_arm * beta.sin())
        / (iyy_n * sc.moment_ref(veh.moment_arm));
    // Drag and lift parts of lambda . f, for the paper's B_beta.
    let drag_part = -f.drag / p.m * (p.lambda[1] * ts / vs);
    let lift_part = f.lift / (p.m * p.v) * (p.lambda[2] * ts);
    (lf, g2, drag_part, lift_part)
}

/// Build the linearised inner system at `p` for vehicle `veh` (its Iyy scale included).
pub fn inner_system(
    veh: &Vehicle,
    p: &OuterPoint,
    variant: Variant,
) -> Result<InnerSystem, InnerError> {
    let x = SVector::<f64, 2>::new(p.theta, p.beta);
    let (_, _, hh) = hessian(|v| h_and_g2(veh, p, v[0], v[1]).0, &x);
    let (_, gg, g2h) = hessian(|v| h_and_g2(veh, p, v[0], v[1]).1, &x);
    let (_, _, dh) = hessian(|v| h_and_g2(veh, p, v[0], v[1]).2, &x);
    let (_, _, lh) = hessian(|v| h_and_g2(veh, p, v[0], v[1]).3, &x);
    let lq = p.lambda_q;
    // Full-H second derivatives (lambda_x . f + lambda_q g2).
    let h_tt = hh[(0, 0)] + lq * g2h[(0, 0)];
    let h_tb = hh[(0, 1)] + lq * g2h[(0, 1)];
    let h_bb = hh[(1, 1)] + lq * g2h[(1, 1)];
    let (g2_t, g2_b) = (gg[0], gg[1]);
    // The paper's B_beta: the drag and lift theta-curvatures enter with the printed signs,
    // -lambda_V D_thth / m - lambda_gamma L_thth / (m V); drag_part = -lambda_V D / m, so its
    // curvature is -lambda_V D_thth / m, and lift_part's curvature is +lambda_gamma L_thth/(m V).
    let b_beta = match variant {
        Variant::Consistent => h_bb,
        Variant::Paper => h_bb + dh[(0, 0)] - lh[(0, 0)],
    };
    if b_beta == 0.0 || !b_beta.is_finite() {
        return Err(InnerError::SingularBbeta);
    }
    let kt = -h_tb / b_beta;
    let kl = -g2_b / b_beta;
    let a21 = g2_t + g2_b * kt;
    let a24 = g2_b * kl;
    let a31 = -(h_tt + h_tb * kt);
    let a34 = -(g2_t + h_tb * kl);
    let a = [
        [0.0, 1.0, 0.0, 0.0],
        [a21, 0.0, 0.0, a24],
        [a31, 0.0, 0.0, a34],
        [0.0, 0.0, -1.0, 0.0],
    ];
    let prod = a24 * a31;
    let scale = a34 * a34;
    let case = if prod.abs() <= 1e-14 * scale {
        EigenCase::RepeatedReal
    } else if prod > 0.0 {
        EigenCase::Complex
    } else if -a34 > (-prod).sqrt() {
        EigenCase::DistinctReal
    } else {
        return Err(InnerError::Case4 { a34, a24a31: prod });
    };
    if case == EigenCase::RepeatedReal && a34 >= 0.0 {
        return Err(InnerError::Case4 { a34, a24a31: prod });
    }
    Ok(InnerSystem {
        a,
        dbeta_dtheta: kt,
        dbeta_dlambda_q: kl,
        case,
    })
}

impl InnerSystem {
    /// The four eigenvalues, lambda^2 = -A34 +- sqrt(-A24 A31) (the paper's closed form).
    pub fn eigenvalues(&self) -> [Complex<f64>; 4] {
        let (a24, a31, a34) = (self.a[1][3], self.a[2][0], self.a[2][3]);
        let d = Complex::new(-a24 * a31, 0.0).sqrt();
        let l1 = (Complex::new(-a34, 0.0) + d).sqrt();
        let l2 = (Complex::new(-a34, 0.0) - d).sqrt();
        [l1, -l1, l2, -l2]
    }

    /// The two eigenvalues of the requested layer (Re < 0 forward, Re > 0 backward).
    fn layer_eigenvalues(&self, layer: Layer) -> Result<[Complex<f64>; 2], InnerError> {
        let ev = self.eigenvalues();
        let want = |z: &Complex<f64>| match layer {
            Layer::Forward => z.re < 0.0,
            Layer::Backward => z.re > 0.0,
        };
        let mut out: Vec<Complex<f64>> = ev.iter().copied().filter(want).collect();
        if out.len() != 2 {
            return Err(InnerError::Layer {
                layer: layer.name(),
                found: out.len(),
            });
        }
        out.sort_by(|a, b| a.im.total_cmp(&b.im));
        Ok([out[0], out[1]])
    }

    /// Eigenvector (or generalised eigenvector) components. For an eigenvalue mu of eq. 5.6,
    /// v = (1, mu, -mu w, w) with w = (mu^2 - A21) / A24 (rows 1, 2 and 4 of (mu I - A) v = 0).
    pub fn eigvec(&self, mu: Complex<f64>) -> [Complex<f64>; 4] {
        let (a21, a24) = (self.a[1][0], self.a[1][3]);
        let w = (mu * mu - a21) / a24;
        [Complex::new(1.0, 0.0), mu, -mu * w, w]
    }

    /// Gains of eq. 5.8 for a boundary layer: with the layer's eigenvectors v1, v2 (case 3:
    /// two real eigenvectors; case 2: real and imaginary parts of one complex eigenvector;
    /// case 1: an eigenvector and a generalised eigenvector), dtheta and dq fix (alpha_1,
    /// alpha_2) of eq. 5.7, which fix dlambda_q, which fixes dbeta by eq. 5.5.
    pub fn gains(&self, layer: Layer) -> Result<InnerGains, InnerError> {
        // A non-finite matrix would send the decompositions below into an endless iteration.
        if !(self.a.iter().flatten().all(|x| x.is_finite())
            && self.dbeta_dtheta.is_finite()
            && self.dbeta_dlambda_q.is_finite())
        {
            return Err(InnerError::NonFinite);
        }
        let [m1, m2] = self.layer_eigenvalues(layer)?;
        let (v1, v2): ([f64; 4], [f64; 4]) = match self.case {
            EigenCase::DistinctReal => {
                (self.eigvec(m1).map(|c| c.re), self.eigvec(m2).map(|c| c.re))
            }
            EigenCase::Complex => {
                let v = self.eigvec(m2);
                (v.map(|c| c.re), v.map(|c| c.im))
            }
            EigenCase::RepeatedReal => {
                let mu = m1.re;
                let v = self.eigvec(Complex::new(mu, 0.0)).map(|c| c.re);
                // Generalised eigenvector: (A - mu I) u = v, solved by least squares.
                let mut m = nalgebra::Matrix4::<f64>::zeros();
                for i in 0..4 {
                    for j in 0..4 {
                        m[(i, j)] = self.a[i][j] - if i == j { mu } else { 0.0 };
                    }
                }
                let u = m
                    .svd(true, true)
                    .solve(&nalgebra::Vector4::from(v), 1e-12)
                    .map_err(|_| InnerError::Degenerate {
                        layer: layer.name(),
                        det: 0.0,
                    })?;
                (v, [u[0], u[1], u[2], u[3]])
            }
        };
        // [dtheta, dq] = V12 [a1, a2];  dlambda_q = [v1_4, v2_4] [a1, a2].
        let det = v1[0] * v2[1] - v2[0] * v1[1];
        let scale = (v1[0].abs() + v1[1].abs()) * (v2[0].abs() + v2[1].abs());
        if !(det.abs() > 1e-12 * scale) {
            return Err(InnerError::Degenerate {
                layer: layer.name(),
                det,
            });
        }
        let inv = [[v2[1] / det, -v2[0] / det], [-v1[1] / det, v1[0] / det]];
        let c_theta = v1[3] * inv[0][0] + v2[3] * inv[1][0];
        let c_q = v1[3] * inv[0][1] + v2[3] * inv[1][1];
        Ok(InnerGains {
            k_btheta: self.dbeta_dtheta + self.dbeta_dlambda_q * c_theta,
            k_bq: self.dbeta_dlambda_q * c_q,
        })
    }
}

/// Forward- and backward-stable gains at one outer point.
pub fn gains_at(
    veh: &Vehicle,
    p: &OuterPoint,
    variant: Variant,
) -> Result<(InnerGains, InnerGains), InnerError> {
    let s = inner_system(veh, p, variant)?;
    Ok((s.gains(Layer::Forward)?, s.gains(Layer::Backward)?))
}
