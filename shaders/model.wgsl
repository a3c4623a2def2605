// What every kernel that evaluates the vehicle shares besides the generated model
// (shaders/generated/model.wgsl, from src/model by src/gpu/codegen): the transcendentals, the
// run's vehicle and the forces' lookups. Written over the real type `R` the host defines
// (`alias R = f32;` or `f64`); transcendentals always run in f32 (naga's f64 transcendentals
// are not usable, DESIGN.md). Constants come from the generated prelude (src/gpu/prelude.rs).

fn sin_r(x: R) -> R { return R(sin(f32(x))); }
fn cos_r(x: R) -> R { return R(cos(f32(x))); }
fn exp_r(x: R) -> R { return R(exp(f32(x))); }
fn atan_r(x: R) -> R { return R(atan(f32(x))); }
fn sqrt_r(x: R) -> R { return R(sqrt(f32(x))); }

// The run's vehicle: its scales (mirrors model::Vehicle). The stage's own numbers (engines,
// areas, thrust, Iyy fit) come from `stage_data(stage, SD_...)`, which each kernel defines
// over its buffers (src/gpu/prelude.rs, stage_values).
struct Veh {
    cl: R,
    cd: R,
    cm: R,
    dens: R,
    arm: R,
    // Scales on the stage's vacuum thrust and exhaust velocity.
    ts: R,
    es: R,
    iyy: R,
    // The run's wind (mirrors model::wind::WindProfile::at with the run's WindRun applied).
    wscale: R,
    jet_alt: R,
    gust_amp: R,
    gust_alt: R,
}

// Forces and moment at altitude h_km, air-relative speed vel [m/s] and angle of attack alpha
// [rad] in `stage` (model::vehicle::forces): the flight condition in the kernel's atmosphere
// (atm_at: Appendix A's fit or a table), then the forces with the kernel's coefficients
// (aero_at: Appendix A or the stage's table). flight_condition and forces_given are generated
// from the Rust (shaders/generated/model.wgsl).
fn forces_r(veh: Veh, stage: u32, h_km: R, vel: R, alpha: R) -> Forces {
    let atm = atm_at(h_km);
    let fc = flight_condition(veh, stage, atm.x, atm.y, vel, alpha);
    return forces_given(veh, stage, fc, aero_at(stage, fc.mach, fc.alpha_deg));
}

// atan2 from atan_r, quadrants by hand (the x > 0 case is the one flight meets).
fn atan2_r(y: R, x: R) -> R {
    if (x > R(0.0)) { return atan_r(y / x); }
    if (x < R(0.0)) {
        if (y >= R(0.0)) { return atan_r(y / x) + R(PI); }
        return atan_r(y / x) - R(PI);
    }
    if (y > R(0.0)) { return R(PI / 2.0); }
    if (y < R(0.0)) { return R(-PI / 2.0); }
    return R(0.0);
}
