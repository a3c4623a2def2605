//! The combined feedback law of paper section 7.1:
//!
//!   theta_cmd = theta_ref(m) + K_thetar dr + K_thetaV dV + K_thetagamma dgamma
//!   beta      = beta_ref(m) + K_br dr + K_bV dV + K_bgamma dgamma
//!             + K_btheta (theta - theta_cmd) + K_bq tau_p (q - q_ref)
//!
//! with dx = x - x_ref(m), everything indexed by the current mass in the current stage
//! (extrapolated outside the table), q_ref = 0 as in the paper (or the reference's own pitch
//! rate with `pitch_rate_reference`), and the angle-of-attack constraint (paper 7.4): from the
//! moment 95% of the stage-1 propellant is burnt until staging, theta_cmd = gamma.
//!
//! The attitude term K_btheta (theta - theta_cmd) is limited to the gimbal's own travel,
//! +-beta_max (docs/model.md, "Slews"): a step in the command larger than the gimbal can
//! answer (the hand-over's alpha_ref(t0), the alpha switch, a new stage's alpha_ref) is flown
//! as a slew at the rate the pitch-rate term settles to, K_btheta e / (K_bq tau_p) with
//! e = beta_max / K_btheta, instead of a saturated step. Within the limit the law is the
//! paper's, unchanged.

use super::schedule::{Cursor, ScheduleRows, ScheduleValues, StageIndex};
use crate::num::{Lanes, Mask, Real};

/// Options of the law.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct LawOptions {
    /// Track the reference's pitch rate instead of q_ref = 0 (beyond the paper).
    pub pitch_rate_reference: bool,
    /// Diagnostic (CPU only, `ascentmc simulate --no-outer-loop`): fly without the six
    /// neighboring-optimal corrections, to show what the outer loop does.
    #[serde(default)]
    pub no_outer_loop: bool,
    /// The paper's law as printed: the attitude term not limited to the gimbal's travel, so
    /// a command step beyond it saturates the gimbal instead of being flown as a slew
    /// (`ascentmc paper`; a spec's `unlimited_attitude`, `simulate --unlimited-attitude`).
    #[serde(default)]
    pub unlimited_attitude: bool,
}

/// The gimbal command and its parts at one state.
#[derive(Clone, Copy, Debug)]
pub struct Command<R> {
    /// The commanded gimbal angle before any limit \[rad\].
    pub beta: R,
    pub theta_cmd: R,
    /// The pitch-loop gains in force at this mass, dimensional: d(beta)/d(theta) \[rad/rad\]
    /// and d(beta)/d(q) = K_bq tau_p \[s\] (the step control reads the loop's speed off them).
    pub k_theta: R,
    pub k_q: R,
}

/// Evaluate the law (one run or lanes). `x` = (r, phi, V, gamma, m, theta, q) in the stage
/// `ix` of the schedule `rows` (the cursor keeps each lane's interval); `alpha_switch` set
/// where the commanded pitch is gamma (the run's alpha constraint is active); `gimbal_limit`
/// \[rad\] bounds the attitude term (+inf: no limit).
#[inline(always)]
pub(crate) fn command<R: Lanes>(
    rows: &ScheduleRows,
    ix: &StageIndex<R>,
    cursor: &mut Cursor<R>,
    x: &[R; 7],
    alpha_switch: R::Mask,
    opts: &LawOptions,
    gimbal_limit: f64,
) -> Command<R> {
    let s = rows.at(ix, cursor, x[4]);
    let limit = if opts.unlimited_attitude {
        f64::INFINITY
    } else {
        gimbal_limit
    };
    // Without the outer loop the reference state is the run's own: dr = dV = dgamma = 0.
    let s = if opts.no_outer_loop {
        ScheduleValues {
            r: x[0],
            v: x[2],
            gamma: x[3],
            ..s
        }
    } else {
        s
    };
    let k = LawConstants {
        tau_p: R::splat(rows.tau_p),
        attitude_limit: R::splat(limit),
        q_ref: R::Mask::splat(opts.pitch_rate_reference),
    };
    command_given(&s, x, alpha_switch, &k)
}

/// What the law reads besides the schedule: the pitch time scale tau_p \[s\], the limit on
/// the attitude term \[rad\] (+inf: none), and whether q_ref is the reference's pitch rate.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LawConstants<R: Real> {
    pub tau_p: R,
    pub attitude_limit: R,
    pub q_ref: R::Mask,
}

/// The law (paper 7.1) at the state `x` from the schedule's values `s` at its mass.
#[inline(always)]
pub(crate) fn command_given<R: Real>(
    s: &ScheduleValues<R>,
    x: &[R; 7],
    alpha_switch: R::Mask,
    k: &LawConstants<R>,
) -> Command<R> {
    let (r, v, gamma, theta, q) = (x[0], x[2], x[3], x[5], x[6]);
    let (dr, dv, dg) = (r - s.r, v - s.v, gamma - s.gamma);
    let theta_cmd = alpha_switch.select(
        gamma,
        s.theta + s.k_thetar * dr + s.k_thetav * dv + s.k_thetagamma * dg,
    );
    let q_ref = k.q_ref.select(s.q_ref, R::splat(0.0));
    let k_q = s.k_bq * k.tau_p;
    let limit = k.attitude_limit;
    let beta = s.beta
        + s.k_br * dr
        + s.k_bv * dv
        + s.k_bgamma * dg
        + (s.k_btheta * (theta - theta_cmd)).clamp_to(-limit, limit)
        + k_q * (q - q_ref);
    Command {
        beta,
        theta_cmd,
        k_theta: s.k_btheta,
        k_q,
    }
}
