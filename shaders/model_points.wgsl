// Smoke kernel: evaluate the atmosphere and aerodynamic model (shaders/model.wgsl, R = f32)
// at many (h, V, alpha, stage) points. One invocation per point; 12 outputs per point in the
// order of src/gpu/model_points.rs.

struct VehicleParams {
    cl_scale: f32,
    cd_scale: f32,
    cm_scale: f32,
    density_scale: f32,
    moment_arm: f32,
    thrust_scale: f32,
    exhaust_velocity_scale: f32,
    iyy_scale: f32,
    // The stage slots' data (src/gpu/prelude.rs, stages_values), four to a row.
    sd: array<vec4<f32>, SD_ROWS>,
}

// The smoke kernel evaluates Appendix A's atmosphere only (src/gpu/model_points.rs refuses a
// tabulated one; the closed loop's kernel flies tables). The same for the aerodynamics.
fn atm_at(h_km: R) -> vec2<R> {
    return vec2<R>(density_r(h_km), sound_speed_r(h_km));
}

// Appendix A's aerodynamics only (src/gpu/model_points.rs refuses tables).
fn aero_at(stage: u32, mach: R, a_d: R) -> Aero {
    return aero_appendix_a(mach, a_d);
}

fn stage_data(stage: u32, k: u32) -> R {
    let i = (stage - 1u) * SD_N + k;
    return vp.sd[i / 4u][i % 4u];
}

@group(0) @binding(0) var<uniform> vp: VehicleParams;
@group(0) @binding(1) var<storage, read> points: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> out: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= arrayLength(&points)) {
        return;
    }
    let p = points[i];
    let veh = Veh(vp.cl_scale, vp.cd_scale, vp.cm_scale, vp.density_scale, vp.moment_arm, vp.thrust_scale, vp.exhaust_velocity_scale, vp.iyy_scale, 1.0, 0.0, 0.0, 0.0);
    let f = forces_r(veh, u32(p.w), p.x, p.y, p.z);
    let o = i * 12u;
    out[o + 0u] = f.mach;
    out[o + 1u] = f.sound_speed;
    out[o + 2u] = f.density;
    out[o + 3u] = f.pressure;
    out[o + 4u] = f.qbar;
    out[o + 5u] = f.cl;
    out[o + 6u] = f.cd;
    out[o + 7u] = f.cm;
    out[o + 8u] = f.thrust;
    out[o + 9u] = f.lift;
    out[o + 10u] = f.drag;
    out[o + 11u] = f.moment;
}
