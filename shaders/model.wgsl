// The vehicle and environment model of docs/model.md in WGSL, mirroring src/model/ (the Rust model
// is the source of truth; tests/gpu_model_points.rs and tests/gpu_parity.rs keep the two
// honest). Written over the real type `R` the host defines (`alias R = f32;` or `f64`);
// transcendentals always run in f32 (naga's f64 transcendentals are not usable, DESIGN.md).
// Constants come from the generated prelude (src/gpu/prelude.rs).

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

// Speed of sound [m/s], h in km, held above 160 km (Appendix A, docs/model.md R4). The same
// polynomial as Appendix A, expanded about SOUND_SHIFT_KM by the host for f32 accuracy.
fn sound_speed_r(h_km: R) -> R {
    let x = min(h_km, R(SOUND_HOLD_KM)) - R(SOUND_SHIFT_KM);
    var p = R(SOUND_S_6);
    p = p * x + R(SOUND_S_5);
    p = p * x + R(SOUND_S_4);
    p = p * x + R(SOUND_S_3);
    p = p * x + R(SOUND_S_2);
    p = p * x + R(SOUND_S_1);
    p = p * x + R(SOUND_S_0);
    return p * R(SOUND_A0);
}

// Density [kg/m^3] (Appendix A, a3 per docs/model.md R1).
fn density_r(h: R) -> R {
    let poly = h * (R(RHO_A_0) + h * (R(RHO_A_1) + h * (R(RHO_A_2) + h * R(RHO_A_3))));
    let alpha1 = -h * R(RHO_B_1) - R(RHO_B_0) + exp_r(-poly) * R(RHO_B_0);
    return exp_r(alpha1) * R(RHO_B_2);
}

struct Forces {
    sound_speed: R,
    density: R,
    pressure: R,
    mach: R,
    qbar: R,
    cl: R,
    cd: R,
    cm: R,
    thrust: R,
    lift: R,
    drag: R,
    moment: R,
    // 1 outside the stage's aerodynamic table at a dynamic pressure it may not clamp, else 0
    // (mirrors model::Forces::outside).
    outside: R,
}

// C_L, C_D, C_M before the run's scales and the stage's drag factor, whether the point lay
// outside the table, and the table's clamp floor (mirrors model::aero_table::Coefficients).
struct Aero {
    cl: R,
    cd: R,
    cm: R,
    outside: R,
    floor: R,
}

// Appendix A's coefficients (mirrors model::aero: C_L per degree (R7), C_M2 per R2).
fn aero_appendix_a(mach: R, a_d: R) -> Aero {
    let cl = (mach * R(CL_M) + R(CL_0)) * a_d;
    let s = atan_r((mach - R(CD0_D_4)) * R(CD0_D_3)) * R(CD0_D_2) + R(CD0_D_1);
    let dm7 = mach - R(CD0_D_7);
    let cd0 = s * (exp_r(dm7 * dm7 * R(CD0_D_6)) * R(CD0_D_5) + R(1.0)) + R(CD0_D_0);
    let cd = cd0 + (mach * R(CDK_M) + R(CDK_0)) * a_d * a_d;
    let cm1 = mach * a_d * R(CM1_P_0) + a_d * R(CM1_P_1) + mach * R(CM1_P_2) + R(CM1_P_3);
    let dm = mach - R(CM2_MACH0);
    let width = -atan_r(dm * R(CM2_M2)) * R(2.0 / PI) + R(CM2_M1);
    let cm2 = (a_d * R(CM2_E_0) + R(CM2_E_1)) * exp_r(-(dm * dm) * width / R(CM2_WN));
    return Aero(cl, cd, cm1 + cm2, R(0.0), R(0.0));
}

// Forces and moment at altitude h_km, speed v [m/s], alpha [rad] in stage 1 or 2 (mirrors
// model::vehicle::forces; the coefficients from aero_at, which each kernel defines: Appendix A
// or the stage's table).
fn forces_r(veh: Veh, stage: u32, h_km: R, vel: R, alpha: R) -> Forces {
    var f: Forces;
    // The vehicle's atmosphere (density, speed of sound): each kernel defines atm_at over its
    // buffers (Appendix A's fit, or a table: model::atmosphere_table).
    let atm = atm_at(h_km);
    f.sound_speed = atm.y;
    let rho0 = atm.x;
    f.density = rho0 * veh.dens;
    f.pressure = rho0 * f.sound_speed * f.sound_speed / R(GAMMA_AIR) * veh.dens;
    f.mach = vel / f.sound_speed;
    f.qbar = f.density * vel * vel * R(0.5);
    let a_d = alpha * R(180.0 / PI);
    let engines = stage_data(stage, SD_ENGINES);
    let dfac = stage_data(stage, SD_DRAG_FACTOR);
    let c = aero_at(stage, f.mach, a_d);
    f.cl = c.cl * veh.cl;
    f.cd = c.cd * (dfac * veh.cd);
    f.cm = c.cm * veh.cm;
    let qs = f.qbar * stage_data(stage, SD_S_REF);
    f.thrust = (stage_data(stage, SD_TVAC) * veh.ts - f.pressure * stage_data(stage, SD_EXIT_AREA)) * engines;
    f.lift = qs * f.cl;
    f.drag = qs * f.cd;
    f.moment = qs * f.cm * stage_data(stage, SD_CBAR);
    f.outside = select(R(0.0), c.outside, f.qbar >= c.floor);
    return f;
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

// The airflow (mirrors model::wind::airflow): air-relative speed, the angle delta from the
// inertial to the air-relative velocity, its cosine and sine; still air exactly for w = 0.
struct Air {
    speed: R,
    delta: R,
    cd: R,
    sd: R,
}

fn airflow(vel: R, gamma: R, w: R) -> Air {
    if (w == R(0.0)) { return Air(vel, R(0.0), R(1.0), R(0.0)); }
    let ua = vel - w * cos_r(gamma);
    let wa = w * sin_r(gamma);
    let va = sqrt_r(ua * ua + wa * wa);
    if (!(va > R(1e-9))) { return Air(va, R(0.0), R(1.0), R(0.0)); }
    return Air(va, atan2_r(wa, ua), ua / va, wa / va);
}
