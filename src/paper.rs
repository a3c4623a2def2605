//! The paper's printed numbers (MODEL.md "Targets"), for side-by-side comparison in reports
//! and tests. Never used to seed or steer a solver.

/// One printed row: a (Re), e, perigee (km), apogee (km), m_f (kg), t_f (s).
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct PaperRow {
    pub table: &'static str,
    pub case: &'static str,
    pub a_re: f64,
    pub e: f64,
    pub perigee_km: f64,
    pub apogee_km: f64,
    pub m_f_kg: f64,
    pub t_f_s: f64,
}

/// Table 4.1: the point-mass optimum.
pub const TABLE_4_1: PaperRow = PaperRow { table: "4.1", case: "point mass optimum", a_re: 1.0334, e: 9.8354e-3, perigee_km: 148.164, apogee_km: 277.813, m_f_kg: 149_920.0, t_f_s: 477.20 };

/// Tables 7.1-7.4 (closed loop).
pub const TABLES_7: [PaperRow; 9] = [
    PaperRow { table: "7.1", case: "feedback, no alpha constraint", a_re: 1.0334, e: 9.8498e-3, perigee_km: 148.069, apogee_km: 277.908, m_f_kg: 149_880.0, t_f_s: 477.22 },
    PaperRow { table: "7.2", case: "+5% altitude at t0", a_re: 1.0334, e: 9.7167e-3, perigee_km: 148.946, apogee_km: 277.031, m_f_kg: 149_980.0, t_f_s: 477.17 },
    PaperRow { table: "7.2", case: "+5% V0", a_re: 1.0334, e: 9.7182e-3, perigee_km: 148.937, apogee_km: 277.040, m_f_kg: 150_410.0, t_f_s: 476.93 },
    PaperRow { table: "7.2", case: "+5% gamma0", a_re: 1.0334, e: 9.7017e-3, perigee_km: 149.045, apogee_km: 276.932, m_f_kg: 149_880.0, t_f_s: 477.22 },
    PaperRow { table: "7.2", case: "+2% m0", a_re: 1.0334, e: 9.8781e-3, perigee_km: 147.883, apogee_km: 278.094, m_f_kg: 153_010.0, t_f_s: 480.64 },
    PaperRow { table: "7.3", case: "feedback, alpha = 0 at staging", a_re: 1.0334, e: 9.8994e-3, perigee_km: 147.742, apogee_km: 278.235, m_f_kg: 149_720.0, t_f_s: 477.31 },
    PaperRow { table: "7.4", case: "eps_b / sqrt(10) (Iyy / 10)", a_re: 1.0334, e: 9.9374e-3, perigee_km: 147.492, apogee_km: 278.484, m_f_kg: 149_710.0, t_f_s: 477.32 },
    PaperRow { table: "7.4", case: "eps_b", a_re: 1.0334, e: 9.8994e-3, perigee_km: 147.742, apogee_km: 278.235, m_f_kg: 149_720.0, t_f_s: 477.31 },
    PaperRow { table: "7.4", case: "eps_b x sqrt(10) (Iyy x 10)", a_re: 1.0334, e: 9.9058e-3, perigee_km: 147.700, apogee_km: 278.276, m_f_kg: 149_650.0, t_f_s: 477.35 },
];

/// Other printed figures: staging time (s), max gimbal in the optimum (deg).
pub const STAGING_TIME_S: f64 = 103.199;
pub const MAX_GIMBAL_DEG: f64 = 2.2;
