//! Every physical constant of the model, in one place, SI units, with its source.
//!
//! "paper" is the dissertation the project reproduces; docs/model.md describes the model and
//! records the reconstructions R1-R10 where the paper's text is wrong or silent.

/// Earth radius Re \[m\] (paper 2.1).
pub const RE: f64 = 6_377_940.0;
/// Surface gravity g0 \[m/s^2\] (paper 2.1).
pub(crate) const G0: f64 = 9.807;
/// Gravitational parameter mu = g0 Re^2 \[m^3/s^2\] (paper 2.1).
pub const MU: f64 = G0 * RE * RE;

/// Vacuum thrust per engine \[N\] (paper 2.1; Appendix A prints 2 585 879, docs/model.md keeps 2 585 880).
pub(crate) const TVAC_PER_ENGINE: f64 = 2_585_880.0;
/// Exhaust velocity c \[m/s\] (paper 2.1).
pub(crate) const EXHAUST_VELOCITY: f64 = 4217.0;
/// Nozzle exit area per engine Ae \[m^2\] (Appendix A).
pub(crate) const EXIT_AREA_PER_ENGINE: f64 = 3.751467368;
/// Engines burning in stage 1 (paper 2.1).
pub(crate) const ENGINES_STAGE1: f64 = 10.0;
/// Engines burning in stage 2 (paper 2.1).
pub(crate) const ENGINES_STAGE2: f64 = 3.0;

/// Iyy fit Iyy = A m / m_t + B: coefficient A \[kg m^2\] (paper 2.1).
pub(crate) const IYY_A: f64 = 5.47844e8;
/// Iyy fit: coefficient B \[kg m^2\] (paper 2.1).
pub(crate) const IYY_B: f64 = 2.62200e6;

/// Initial (full-fuel) mass m0 \[kg\] (paper 2.1); also m_t (docs/model.md R5).
pub const M0: f64 = 1_569_340.69;
/// m_t, "total mass with full fuel load", the Iyy-fit and normalisation mass (docs/model.md R5: = m0).
pub(crate) const M_T: f64 = M0;
/// Mass just before staging m_s- \[kg\] (paper 2.1).
pub const M_STAGE_MINUS: f64 = 936_518.0;
/// Mass dropped at staging \[kg\] (paper 2.1).
pub(crate) const M_DROPPED_AT_STAGING: f64 = 98_582.0;

/// Reference area S \[m^2\] (Appendix A).
pub const S_REF: f64 = 131.306369;
/// Reference length cbar \[m\] (Appendix A).
pub const CBAR: f64 = 84.205877;
/// Ratio of specific heats (Appendix A).
pub(crate) const GAMMA_AIR: f64 = 1.4;

/// Thrust moment arm l \[m\] (docs/model.md R3: fitted to the paper's printed K_btheta values).
pub(crate) const MOMENT_ARM: f64 = 34.2;

/// Initial radius r0 \[m\] (paper 2.1).
pub(crate) const R0: f64 = 6_378_833.0;
/// Initial velocity V0 \[m/s\] (paper 2.1).
pub const V0: f64 = 118.63;
/// Initial flight-path and pitch angle \[deg\] (paper 2.1).
pub(crate) const GAMMA0_DEG: f64 = 78.0;

/// Target perigee altitude, 80 nmi \[m\] (paper 2.1; docs/model.md target orbit).
pub const PERIGEE_TARGET: f64 = 148_164.0;
/// Target apogee altitude, 150 nmi \[m\] (paper 2.1; docs/model.md target orbit).
pub(crate) const APOGEE_TARGET: f64 = 277_813.0;

/// Speed of sound polynomial: a = A0 * sum c_i h^i, h in km (Appendix A).
pub(crate) const SOUND_A0: f64 = 332.9494352;
/// Speed of sound polynomial coefficients c_0..c_6 (Appendix A).
pub(crate) const SOUND_C: [f64; 7] = [
    1.02207711387,
    -2.62500934305e-2,
    1.42474099963e-3,
    -2.98404907679e-5,
    2.74897035390e-7,
    -1.09152741878e-9,
    1.47617851753e-12,
];
/// Altitude above which the speed of sound is held constant \[km\] (docs/model.md R4).
pub(crate) const SOUND_HOLD_KM: f64 = 160.0;

/// Density model a1..a4 (Appendix A; a3 per docs/model.md R1: -8.33000535e-5, not the printed e-3).
pub(crate) const RHO_A: [f64; 4] = [-3.48643241e-2, 3.50991865e-3, -8.33000535e-5, 1.15219733e-6];
/// Density model b1, b2, b3 (Appendix A).
pub(crate) const RHO_B: [f64; 3] = [1.02280550, 0.12122693, 1.225];

/// Lift slope C_L = (CL_0 + CL_M M) a_d, a_d in degrees (Appendix A; docs/model.md R7).
pub(crate) const CL_0: f64 = 0.043;
/// Mach term of the lift slope (Appendix A).
pub(crate) const CL_M: f64 = 1.625e-3;
/// Induced drag factor k = K_M M + K_0 (Appendix A).
pub(crate) const CDK_M: f64 = -3.125e-5;
/// Induced drag factor constant (Appendix A).
pub(crate) const CDK_0: f64 = 1.3e-3;
/// Zero-lift drag D0..D7 (Appendix A).
pub(crate) const CD0_D: [f64; 8] = [0.160, 0.215, 0.129, 10.0, 0.850, 0.814, -0.800, 0.750];
/// C_M1 = P1 M a_d + P2 a_d + P3 M + P4 (Appendix A, printed as L1..L4).
pub(crate) const CM1_P: [f64; 4] = [
    -0.27101094838599e-3,
    0.11682570862606e-1,
    0.16851032948609e-2,
    0.35751730216124e-2,
];
/// C_M2 = (E1 a_d + E2) exp(...) (Appendix A).
pub(crate) const CM2_E: [f64; 2] = [0.31816920579938e-2, 0.35019268019610e-1];
/// C_M2 transonic bump: M0 (Appendix A).
pub(crate) const CM2_MACH0: f64 = 1.3713067220255;
/// C_M2 width factor M1 (Appendix A; docs/model.md R2 reading).
pub(crate) const CM2_M1: f64 = 1.5;
/// C_M2 atan sharpness M2 (Appendix A; docs/model.md R2 reading).
pub(crate) const CM2_M2: f64 = 1.0e6;
/// C_M2 width wn (Appendix A).
pub(crate) const CM2_WN: f64 = 0.84593773937827;

/// Fraction of the stage-1 propellant burnt at which the alpha constraint switches the
/// commanded pitch to gamma (paper 7.4).
pub const ALPHA_SWITCH_FRACTION: f64 = 0.95;
