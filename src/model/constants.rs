//! The constants of the paper's model kinds, SI units, with their source: Appendix A's
//! atmosphere fit and its analytic aerodynamics (a vehicle file chooses them with
//! `[atmosphere] model = "paper"` and `[aerodynamics] model = "appendix_a"`). The vehicle's own
//! numbers (planet, masses, engines, areas, inertia, hand-over state, target) are not here:
//! they are read from its file (vehicles/als.toml for the paper's, docs/vehicle.md).
//!
//! "paper" is the dissertation the project reproduces; docs/model.md describes the model and
//! records the reconstructions R1-R10 where the paper's text is wrong or silent.

/// Ratio of specific heats (Appendix A).
pub(crate) const GAMMA_AIR: f64 = 1.4;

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
