//! The paper's printed numbers (docs/model.md and the paper's tables), for side-by-side comparison in reports
//! and tests. Never used to seed or steer a solver.

/// The six compared terminal quantities, in the CLI contract's keys.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Terminal {
    pub a_re: f64,
    pub e: f64,
    pub perigee_km: f64,
    pub apogee_km: f64,
    pub m_f_kg: f64,
    pub t_f_s: f64,
}

/// One printed row.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct PaperRow {
    pub table: &'static str,
    pub case: &'static str,
    pub values: Terminal,
}

#[allow(clippy::too_many_arguments)]
const fn row(
    table: &'static str,
    case: &'static str,
    a_re: f64,
    e: f64,
    perigee_km: f64,
    apogee_km: f64,
    m_f_kg: f64,
    t_f_s: f64,
) -> PaperRow {
    PaperRow {
        table,
        case,
        values: Terminal {
            a_re,
            e,
            perigee_km,
            apogee_km,
            m_f_kg,
            t_f_s,
        },
    }
}

/// Table 4.1: the point-mass optimum.
pub const TABLE_4_1: PaperRow = row(
    "4.1",
    "point mass optimum",
    1.0334,
    9.8354e-3,
    148.164,
    277.813,
    149_920.0,
    477.20,
);

/// Tables 7.1-7.4 (closed loop).
pub(crate) const TABLES_7: [PaperRow; 9] = [
    row(
        "7.1",
        "feedback, no alpha constraint",
        1.0334,
        9.8498e-3,
        148.069,
        277.908,
        149_880.0,
        477.22,
    ),
    row(
        "7.2",
        "+5% altitude at t0",
        1.0334,
        9.7167e-3,
        148.946,
        277.031,
        149_980.0,
        477.17,
    ),
    row(
        "7.2", "+5% V0", 1.0334, 9.7182e-3, 148.937, 277.040, 150_410.0, 476.93,
    ),
    row(
        "7.2",
        "+5% gamma0",
        1.0334,
        9.7017e-3,
        149.045,
        276.932,
        149_880.0,
        477.22,
    ),
    row(
        "7.2", "+2% m0", 1.0334, 9.8781e-3, 147.883, 278.094, 153_010.0, 480.64,
    ),
    row(
        "7.3",
        "feedback, alpha = 0 at staging",
        1.0334,
        9.8994e-3,
        147.742,
        278.235,
        149_720.0,
        477.31,
    ),
    row(
        "7.4",
        "eps_b / sqrt(10) (Iyy / 10)",
        1.0334,
        9.9374e-3,
        147.492,
        278.484,
        149_710.0,
        477.32,
    ),
    row(
        "7.4", "eps_b", 1.0334, 9.8994e-3, 147.742, 278.235, 149_720.0, 477.31,
    ),
    row(
        "7.4",
        "eps_b x sqrt(10) (Iyy x 10)",
        1.0334,
        9.9058e-3,
        147.700,
        278.276,
        149_650.0,
        477.35,
    ),
];

/// Other printed figures: staging time (s), max gimbal in the optimum (deg).
pub const STAGING_TIME_S: f64 = 103.199;
/// The printed inner-loop gains (non-dimensional, q scaled by tau_p): forward-stable at t0
/// K_btheta and K_bq, backward-stable at staging K_btheta and K_bq (paper ch. 5).
pub const INNER_GAINS: [f64; 4] = [1.1335, 0.2684, 1.0506, -0.1980];
pub const MAX_GIMBAL_DEG: f64 = 2.2;
