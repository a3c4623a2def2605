//! The GPU's parity tolerances against the CPU, per output and shader precision (f64 state,
//! f32 deviation form): tests/gpu_parity.rs holds every output to them, and tests/campaign.rs
//! a GPU campaign's perigee.

/// In wind the air-relative angle of attack goes through the shader's f32 transcendentals
/// (atan2, sin, cos of the airflow), so the f64 state's parity in wind is looser on what
/// depends on alpha: 2-3x the worst measured in wind (given beside it), never tighter than
/// the still-air tolerance of the default step control (`kink_tolerance`).
pub fn wind_tolerance(name: &str) -> (f64, f64) {
    let (a, b) = kink_tolerance(name);
    let (wa, wb) = match name {
        "sep.alpha" => (1.2e-6, 8e-6),   // 4.7e-7 / 3.0e-6
        "max_abs_alpha" => (8e-7, 4e-6), // 2.6e-7 / 1.3e-6
        "max_abs_beta" | "max_abs_beta_cmd" => (1.1e-4, 3e-5), // 3.6e-5 / 1.2e-5
        "max_abs_q" => (2.6e-4, 4.5e-4), // 8.6e-5 / 1.7e-4
        "max_qbar" => (2.8, 10.0),       // 0.92 / 3.9 (default steps)
        // In the gust the default steps are short (sim::ordinary::through_gust) and the peak is
        // a parabola's vertex through samples ~0.15 s apart: the f32 form's differences are
        // amplified (2.6 Pa rad, 0.15% of the peak, measured with the default step control).
        "max_qbar_alpha" => (7.1, 6.5), // 2.36 / 2.6
        "m_f_kg" => (0.032, 1.2),       // 1.05e-2 / 0.52
        "phi_f_rad" => (6e-8, 1.5e-6),  // 2.1e-8 / 5.5e-7
        "gamma_f_rad" => (1e-8, 4e-6),  // 3.6e-9 / 1.6e-6
        "theta_f_rad" => (2e-7, 2e-4),  // 6.3e-8 / 8.0e-5
        "q_f_radps" => (1.5e-8, 3e-4),  // 5.3e-9 / 1.6e-4
        "r_f_m" => (5e-4, 0.3),         // 1.6e-4 / 0.10
        "v_f_mps" => (6e-7, 2e-3),      // 1.9e-7 / 8.8e-4
        // t_max_axial_accel: 5.2e-6 / 3.3e-4 (the paper vehicle peaks at cutoff).
        "t_f_s" | "t_max_axial_accel" => (1.5e-5, 1e-3), // 5.0e-6 / 3.8e-4
        "saturated_s" => (6e-6, 6e-5),                   // 2.1e-6 / 2.1e-5
        "sep.q" => (2e-8, 8e-7),                         // 6.8e-9 / 2.8e-7
        "sep.h" => (0.1, 1.8),                           // 3.4e-2 / 0.60
        "sep.v" => (1.2e-3, 0.031),                      // 3.8e-4 / 1.0e-2
        _ => (0.0, 0.0),
    };
    (a.max(wa), b.max(wb))
}

/// The default step control (steps up to 2 s that end at the gimbal limit's crossings and on
/// the schedule's nodes, peaks between samples): a step ends at the gimbal limit's crossing,
/// located from the command at the step's ends, so which side of the limit the end falls on
/// is decided in round-off, and so is how the next step's time beyond the limit is split. The
/// largest qbar |alpha| is a parabola's vertex, y1 - b^2 / 4a, which carries the samples'
/// differences (the f32 transcendentals) about twice over. Steps are about 1 s: where the two
/// sides take different steps, they differ by the integration error (alpha at max qbar is
/// taken at the parabola's vertex, so a near-tie between two samples no longer moves it by a
/// step: 4.3e-7 / 2.2e-4 rad, within `tolerance`), and where a whole node interval's error estimate sits near 1 (late in stage 2) whether each
/// interval takes one step or two is decided in the f32 form's round-off, interval after
/// interval. Those are looser here (the worst measured beside them on lavapipe, Mesa 22.3.6;
/// 0: within the bound of the step control before); the rest as `tolerance`.
pub fn kink_tolerance(name: &str) -> (f64, f64) {
    let (a, b) = tolerance(name);
    // f64: 3x the worst measured (beside it, with the f32 form's) with steps that cross the
    // schedule's nodes (land_on_nodes off, issue 23's second part): the error estimate then
    // rejects and retries at many more places (48 per run against 30), and each is a decision
    // the two sides can take apart in round-off; from there they differ by the integration
    // error, within issue 23's accuracy bounds (m_f 0.01 kg, perigee 1 m).
    let (ka, kb) = match name {
        "saturated_s" => (2e-5, 2e-4),                       // 6.8e-6 / 6.5e-5
        "max_qbar_alpha" => (0.25, 2.0),                     // 8.1e-2 / 0.75
        "max_qbar" => (0.08, 0.0),                           // 2.7e-2
        "max_abs_alpha" => (8e-6, 1.2e-5),                   // 2.6e-6 / 4.6e-6
        "max_abs_beta" | "max_abs_beta_cmd" => (9e-5, 3e-4), // 2.9e-5 / 1.2e-4
        "max_abs_q" => (3e-5, 0.0),                          // 1.0e-5 / 7.8e-5
        "sep.alpha" => (1.8e-6, 0.0),                        // 6.0e-7
        "sep.q" => (7.5e-7, 0.0),                            // 2.5e-7 / 3.9e-7
        "sep.t" => (0.0, 2.5e-5),                            // 0 / 8.4e-6
        "sep.h" => (0.06, 1.8),                              // 2.0e-2 / 0.60
        "sep.v" => (6e-4, 0.03),                             // 2.0e-4 / 1.0e-2
        "sep.qbar" => (0.06, 1.2),                           // 1.9e-2 / 0.39
        "perigee_m" | "apogee_m" => (0.065, 0.0),            // 2.1e-2
        "m_f_kg" => (0.015, 0.0),                            // 4.9e-3
        "e" => (1e-8, 0.0),                                  // 3.3e-9
        "phi_f_rad" => (4.5e-8, 0.0),                        // 1.5e-8
        "gamma_f_rad" => (9e-8, 0.0),                        // 2.9e-8
        "theta_f_rad" => (1e-5, 0.0),                        // 3.4e-6
        "q_f_radps" => (3e-5, 0.0),                          // 9.9e-6
        "r_f_m" => (1e-2, 0.0),                              // 3.1e-3
        "v_f_mps" => (1.2e-5, 0.0),                          // 3.8e-6
        "steps" => (15.0, 400.0),                            // 2 / 156
        "rejected_steps" => (24.0, 350.0),                   // 8 / 136
        "rhs_evaluations" => (110.0, 3000.0),                // 36 / 931
        _ => (0.0, 0.0),
    };
    (a.max(ka), b.max(kb))
}

/// Parity tolerance of each output for runs that reach orbit, (f64 state, f32 deviation form),
/// under the step control before the default changed (steps <= 0.2 s, no kink events, peaks
/// at step ends): 2-3x the worst deviation measured on lavapipe (Mesa 22.3.6), which is given
/// beside it.
pub fn tolerance(name: &str) -> (f64, f64) {
    match name {
        "perigee_m" | "apogee_m" => (8e-3, 15.0), // measured 3.0e-3 / 6.74
        // a at the end is fixed by the end-location rule (secant to 1e-6 s or 1e-6 m in a), not by
        // the trajectory: measured 1.4e-6..1.1e-4 (f64) across builds, 1.5 (f32); 1e-6 s is ~0.05 m of a.
        "a_m" => (0.05, 4.0),
        "r_f_m" => (3e-4, 0.3),          // 9.8e-5 / 0.10
        "m_f_kg" => (0.01, 1.2),         // 4.0e-3 / 0.53
        "t_f_s" => (6e-6, 1e-3),         // 2.2e-6 / 3.8e-4
        "e" => (1.2e-9, 2.5e-6),         // 4.5e-10 / 9.6e-7
        "phi_f_rad" => (1e-8, 1.5e-6),   // 3.8e-9 / 5.5e-7
        "v_f_mps" => (3e-7, 2e-3),       // 1.2e-7 / 8.8e-4
        "gamma_f_rad" => (2e-9, 4e-6),   // 8.1e-10 / 1.4e-6
        "theta_f_rad" => (2e-8, 2e-4),   // 7.0e-9 / 8.0e-5
        "q_f_radps" => (2e-9, 3e-4),     // 5.9e-10 / 9.8e-5
        "max_qbar" => (0.03, 4.0),       // 1.1e-2 / 1.6
        "max_qbar_alpha" => (5e-3, 0.3), // 1.9e-3 / 0.11
        // Where a maximum falls is an argmax over accepted steps: a near-tie between two steps
        // moves it by one step (0.2 s, ~100 m of altitude), measured 0.2 s / 84 m / 6.3e-5 rad
        // (f64, in wind) and 0.6 s / 216 m / 1.7e-3 rad (f32).
        "t_max_qbar_alpha" => (0.5, 1.5),
        "h_max_qbar_alpha" => (250.0, 600.0),
        "alpha_at_max_qbar" => (2e-4, 5e-3),
        "max_abs_alpha" => (4e-8, 4e-6), // 1.5e-8 / 1.4e-6
        "max_abs_beta" | "max_abs_beta_cmd" => (6e-7, 3e-5), // 2.2e-7 / 1.2e-5
        // 4.9e-7 with the tolerances of issue 23's second part (one run's step sequence parts).
        "max_abs_q" => (1.5e-6, 1e-4), // 4.3e-8 / 3.4e-5
        // Through the shader's f32 sin and cos of gamma and theta - gamma; in wind 4.9e-7 /
        // 2.0e-5, with the default steps 4.5e-7 / 1.9e-5.
        "max_axial_accel_g" => (1.2e-6, 5e-5), // 4.2e-7 / 1.9e-5
        // The paper's vehicle peaks at cutoff: t_f's.
        "t_max_axial_accel" => (6e-6, 1e-3), // 2.1e-6 / 3.4e-4
        "sep.alpha" => (2.5e-8, 8e-6),       // 9.0e-9 / 2.9e-6
        "sep.q" => (5e-9, 8e-7),             // 1.7e-9 / 2.8e-7
        // The state at each separation: its time as t_stage's; altitude r - Re carries the
        // f32 form's round-off of r (half a metre at 6 400 km).
        "sep.t" => (1e-9, 1e-5),          // 0 / 3.8e-6
        "sep.h" => (4e-3, 1.5),           // 1.4e-3 / 0.55
        "sep.v" => (2e-4, 0.03),          // 7.3e-5 / 9.5e-3
        "sep.qbar" => (7.5e-3, 0.7),      // 2.5e-3 / 0.23
        "t_stage_s" => (1e-9, 1e-5),      // 0 / 3.8e-6
        "saturated_s" => (2e-7, 6e-5),    // 6.3e-8 / 2.1e-5
        "steps" => (2.0, 40.0),           // 0 / 15
        "rejected_steps" => (2.0, 120.0), // 0 / 59
        // Four per step attempt of the two bounds above, and two secant iterations at cutoff.
        "rhs_evaluations" => (24.0, 648.0),
        other => panic!("no parity tolerance for {other}"),
    }
}
