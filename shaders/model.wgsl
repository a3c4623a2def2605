// The vehicle and environment model of MODEL.md in f32, mirroring src/model/ (the Rust model
// is the source of truth; tests/gpu_model_points.rs keeps the two honest). Constants come from
// the generated prelude (src/gpu/prelude.rs).

struct VehicleParams {
    cl_scale: f32,
    cd_scale: f32,
    cm_scale: f32,
    density_scale: f32,
    moment_arm: f32,
    tvac_per_engine: f32,
    exhaust_velocity: f32,
    iyy_scale: f32,
}

// Speed of sound [m/s], h in km, held above 160 km (Appendix A, MODEL.md R4). The same
// polynomial as Appendix A, expanded about SOUND_SHIFT_KM by the host for f32 accuracy.
fn sound_speed(h_km: f32) -> f32 {
    let x = min(h_km, f32(SOUND_HOLD_KM)) - f32(SOUND_SHIFT_KM);
    var p = f32(SOUND_S_6);
    p = p * x + f32(SOUND_S_5);
    p = p * x + f32(SOUND_S_4);
    p = p * x + f32(SOUND_S_3);
    p = p * x + f32(SOUND_S_2);
    p = p * x + f32(SOUND_S_1);
    p = p * x + f32(SOUND_S_0);
    return p * f32(SOUND_A0);
}

// Density [kg/m^3] (Appendix A, a3 per MODEL.md R1).
fn density(h_km: f32) -> f32 {
    let h = h_km;
    let poly = h * (f32(RHO_A_0) + h * (f32(RHO_A_1) + h * (f32(RHO_A_2) + h * f32(RHO_A_3))));
    let alpha1 = -h * f32(RHO_B_1) - f32(RHO_B_0) + exp(-poly) * f32(RHO_B_0);
    return exp(alpha1) * f32(RHO_B_2);
}

fn lift_coefficient(mach: f32, a_d: f32) -> f32 {
    return (mach * f32(CL_M) + f32(CL_0)) * a_d;
}

fn zero_lift_drag(mach: f32) -> f32 {
    let s = atan((mach - f32(CD0_D_4)) * f32(CD0_D_3)) * f32(CD0_D_2) + f32(CD0_D_1);
    let dm = mach - f32(CD0_D_7);
    let bump = exp(dm * dm * f32(CD0_D_6)) * f32(CD0_D_5) + 1.0;
    return s * bump + f32(CD0_D_0);
}

fn drag_coefficient(mach: f32, a_d: f32) -> f32 {
    let k = mach * f32(CDK_M) + f32(CDK_0);
    return zero_lift_drag(mach) + k * a_d * a_d;
}

// C_M = C_M1 + C_M2 (Appendix A, exponent per MODEL.md R2), positive nose-up.
fn moment_coefficient(mach: f32, a_d: f32) -> f32 {
    let cm1 = mach * a_d * f32(CM1_P_0) + a_d * f32(CM1_P_1) + mach * f32(CM1_P_2) + f32(CM1_P_3);
    let dm = mach - f32(CM2_MACH0);
    let width = -atan(dm * f32(CM2_M2)) * f32(2.0 / PI) + f32(CM2_M1);
    let cm2 = (a_d * f32(CM2_E_0) + f32(CM2_E_1)) * exp(-(dm * dm) * width / f32(CM2_WN));
    return cm1 + cm2;
}

struct Forces {
    sound_speed: f32,
    density: f32,
    pressure: f32,
    mach: f32,
    qbar: f32,
    cl: f32,
    cd: f32,
    cm: f32,
    thrust: f32,
    lift: f32,
    drag: f32,
    moment: f32,
}

// Forces and moment at altitude h_km, speed v [m/s], alpha [rad], in stage 1 or 2
// (mirrors Vehicle::forces).
fn forces(veh: VehicleParams, stage: u32, h_km: f32, v: f32, alpha: f32) -> Forces {
    var f: Forces;
    f.sound_speed = sound_speed(h_km);
    f.density = density(h_km) * veh.density_scale;
    f.pressure = density(h_km) * f.sound_speed * f.sound_speed / f32(GAMMA_AIR) * veh.density_scale;
    f.mach = v / f.sound_speed;
    f.qbar = f.density * v * v * 0.5;
    let a_d = alpha * f32(180.0 / PI);
    var engines = f32(ENGINES_STAGE1);
    var drag_factor = 1.0;
    if (stage == 2u) {
        engines = f32(ENGINES_STAGE2);
        drag_factor = 0.5;
    }
    f.cl = lift_coefficient(f.mach, a_d) * veh.cl_scale;
    f.cd = drag_coefficient(f.mach, a_d) * (drag_factor * veh.cd_scale);
    f.cm = moment_coefficient(f.mach, a_d) * veh.cm_scale;
    let qs = f.qbar * f32(S_REF);
    f.thrust = (veh.tvac_per_engine - f.pressure * f32(EXIT_AREA_PER_ENGINE)) * engines;
    f.lift = qs * f.cl;
    f.drag = qs * f.cd;
    f.moment = qs * f.cm * f32(CBAR);
    return f;
}
