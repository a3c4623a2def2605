// The closed loop of src/sim/ (the Rust model is the source of truth; tests/gpu_parity.rs keeps
// the two honest): the 7-state vehicle (paper eq. 2.1) flown by the combined law of paper 7.1
// with fixed-step RK4, staging and the alpha switch on exact steps, the end where a = a_f located
// by secant iteration on the step length. One invocation flies one run; a run's integration is
// split over several dispatches (its state lives in `state`).
//
// Precision: `R` is f64 where the adapter has SHADER_F64 (the host prepends `alias R = f64;`),
// else f32 in deviation form: each state component is an anchor x0 (a multiple of a power of
// two QX[i]) plus a small deviation dx that takes the increments; after every step the part of
// dx above QX[i] moves into the anchor, exactly (floor keeps compilers from reassociating it
// away, which defeats Kahan summation on llvmpipe). Transcendentals are always evaluated in f32
// (naga's f64 transcendentals are not usable, DESIGN.md GPU notes). Constants and every buffer
// index come from the generated prelude (src/gpu/prelude.rs, src/gpu/engine.rs); the model
// functions (forces_r and its parts) from shaders/model.wgsl, shared with the smoke kernel.

struct Dispatch {
    count: u32,
    steps: u32,
    first: u32,
    pad: u32,
}

@group(0) @binding(0) var<uniform> disp: Dispatch;
@group(0) @binding(1) var<storage, read> globals: array<R>;
@group(0) @binding(2) var<storage, read> sched: array<R>;
@group(0) @binding(3) var<storage, read> params: array<R>;
@group(0) @binding(4) var<storage, read_write> state: array<R>;

fn mass_flow(v: Veh, stage: u32) -> R {
    var engines = R(ENGINES_STAGE1);
    if (stage == 2u) { engines = R(ENGINES_STAGE2); }
    return engines * v.tvac / v.ev;
}

// Schedule value `field` at mass m in `stage` (uniform mass grid, linear, extrapolated).
struct Sv {
    r: R, v: R, gamma: R, theta: R, beta: R,
    kbt: R, kbq: R, kbr: R, kbv: R, kbg: R, ktr: R, ktv: R, ktg: R, qref: R,
}

fn sched_at(stage: u32, m: R) -> Sv {
    var off = u32(globals[G_SCHED_OFF1]);
    var n = u32(globals[G_SCHED_N1]);
    if (stage == 2u) {
        off = u32(globals[G_SCHED_OFF2]);
        n = u32(globals[G_SCHED_N2]);
    }
    let m0 = sched[off];
    let mn = sched[off + n - 1u];
    let u = (m0 - m) / (m0 - mn) * R(f32(n - 1u));
    let i = u32(clamp(floor(u), R(0.0), R(f32(n - 2u))));
    let ma = sched[off + i];
    let mb = sched[off + i + 1u];
    let w = (m - ma) / (mb - ma);
    var o: array<R, 15>;
    for (var k = 1u; k < 15u; k++) {
        let a = sched[off + k * n + i];
        let b = sched[off + k * n + i + 1u];
        o[k] = a + w * (b - a);
    }
    return Sv(o[1], o[2], o[3], o[4], o[5], o[6], o[7], o[8], o[9], o[10], o[11], o[12], o[13], o[14]);
}

// The combined law (mirrors guidance::law::command); returns (beta clamped, theta_cmd, beta raw).
fn law(stage: u32, x: array<R, 7>, sw: bool) -> vec3<R> {
    let s = sched_at(stage, x[4]);
    let dr = x[0] - s.r;
    let dv = x[2] - s.v;
    let dg = x[3] - s.gamma;
    var theta_cmd = s.theta + s.ktr * dr + s.ktv * dv + s.ktg * dg;
    if (sw) { theta_cmd = x[3]; }
    var q_ref = R(0.0);
    if (globals[G_PITCH_RATE_REF] > R(0.5)) { q_ref = s.qref; }
    let beta = s.beta + s.kbr * dr + s.kbv * dv + s.kbg * dg + s.kbt * (x[5] - theta_cmd) + s.kbq * globals[G_TAU_P] * (x[6] - q_ref);
    let lim = globals[G_GIMBAL_LIMIT];
    return vec3<R>(clamp(beta, -lim, lim), theta_cmd, beta);
}

// The derivative at a state with what the bookkeeping needs from the same evaluation.
struct Deriv {
    d: array<R, 7>,
    beta: R,
    qbar: R,
}

fn rhs(v: Veh, stage: u32, x: array<R, 7>, sw: bool) -> array<R, 7> {
    return rhs_full(v, stage, x, sw).d;
}

// Full 7-state equations (mirrors dynamics::full_rhs_with_forces) under the law.
fn rhs_full(v: Veh, stage: u32, x: array<R, 7>, sw: bool) -> Deriv {
    let beta = law(stage, x, sw).x;
    let r = x[0];
    let vel = x[2];
    let gamma = x[3];
    let m = x[4];
    let alpha = x[5] - gamma;
    let f = forces_r(v, stage, (r - R(RE)) * R(1e-3), vel, alpha);
    let rr = R(RE) / r;
    let g = rr * rr * R(G0);
    let sg = sin_r(gamma);
    let cg = cos_r(gamma);
    let ab = alpha + beta;
    var d: array<R, 7>;
    d[0] = vel * sg;
    d[1] = vel * cg / r;
    d[2] = (f.thrust * cos_r(ab) - f.drag) / m - g * sg;
    d[3] = (f.thrust * sin_r(ab) + f.lift) / (m * vel) + (vel / r - g / vel) * cg;
    d[4] = -mass_flow(v, stage);
    d[5] = x[6] + vel * cg / r;
    let iyy = (m * R(IYY_A / M_T) + R(IYY_B)) * v.iyy;
    d[6] = (f.moment - f.thrust * v.arm * sin_r(beta)) / iyy;
    return Deriv(d, beta, f.qbar);
}

fn axpy(x: array<R, 7>, k: array<R, 7>, c: R) -> array<R, 7> {
    var o = x;
    for (var i = 0u; i < 7u; i++) { o[i] = x[i] + c * k[i]; }
    return o;
}

// RK4 increment h/6 (k1 + 2 k2 + 2 k3 + k4); k1, the derivative at x, comes from the caller
// (the bookkeeping at x computed it).
fn rk4_inc(v: Veh, stage: u32, x: array<R, 7>, k1: array<R, 7>, sw: bool, h: R) -> array<R, 7> {
    let k2 = rhs(v, stage, axpy(x, k1, R(0.5) * h), sw);
    let k3 = rhs(v, stage, axpy(x, k2, R(0.5) * h), sw);
    let k4 = rhs(v, stage, axpy(x, k3, h), sw);
    var d: array<R, 7>;
    for (var i = 0u; i < 7u; i++) { d[i] = h / R(6.0) * (k1[i] + R(2.0) * k2[i] + R(2.0) * k3[i] + k4[i]); }
    return d;
}

fn semi_major(r: R, v: R) -> R {
    return R(1.0) / (R(2.0) / r - v * v / R(MU));
}

fn finite7(x: array<R, 7>) -> bool {
    var ok = true;
    for (var i = 0u; i < 7u; i++) {
        let a = abs(x[i]);
        // NaN fails every comparison; infinity exceeds any bound.
        ok = ok && (a < R(1e30));
    }
    return ok;
}

// Per-run bookkeeping of CPU `record`: maxima; returns the derivative at x (the next step's
// k1) with the (clamped) gimbal.
fn record(v: Veh, base: u32, stage: u32, x: array<R, 7>, sw: bool) -> Deriv {
    let k = rhs_full(v, stage, x, sw);
    let alpha = x[5] - x[3];
    state[base + S_MAX_QBAR] = max(state[base + S_MAX_QBAR], k.qbar);
    state[base + S_MAX_ALPHA] = max(state[base + S_MAX_ALPHA], abs(alpha));
    state[base + S_MAX_BETA] = max(state[base + S_MAX_BETA], abs(k.beta));
    state[base + S_MAX_Q] = max(state[base + S_MAX_Q], abs(x[6]));
    return k;
}

// One step of the deviation form: (x0, dx) += d. Returns the new pair packed as [x0, dx].
struct Pair {
    x0: array<R, 7>,
    dx: array<R, 7>,
}

fn advance(x0: array<R, 7>, dx: array<R, 7>, d: array<R, 7>) -> Pair {
    var o: Pair;
    for (var i = 0u; i < 7u; i++) {
        if (ANCHORED) {
            let s = dx[i] + d[i];
            let k = floor(s / QX[i]) * QX[i];
            o.x0[i] = x0[i] + k;
            o.dx[i] = s - k;
        } else {
            o.x0[i] = x0[i] + (dx[i] + d[i]);
            o.dx[i] = R(0.0);
        }
    }
    return o;
}

fn value(p: Pair) -> array<R, 7> {
    var x: array<R, 7>;
    for (var i = 0u; i < 7u; i++) { x[i] = p.x0[i] + p.dx[i]; }
    return x;
}

// Time in the same form: (t0, dt) += h.
fn advance_t(t0: R, td: R, h: R) -> vec2<R> {
    if (ANCHORED) {
        let s = td + h;
        let k = floor(s / QT) * QT;
        return vec2<R>(t0 + k, s - k);
    }
    return vec2<R>(t0 + (td + h), R(0.0));
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let run = gid.x + disp.first;
    if (gid.x >= disp.count) { return; }
    let base = run * NS;
    if (state[base + S_STATUS] >= R(0.0)) { return; } // finished in an earlier dispatch
    let pb = run * NP;
    var v: Veh;
    v.cl = globals[G_CL] * params[pb + P_CL_SCALE];
    v.cd = globals[G_CD] * params[pb + P_CD_SCALE];
    v.cm = globals[G_CM] * params[pb + P_CM_SCALE];
    v.dens = globals[G_DENSITY] * params[pb + P_DENSITY_SCALE];
    v.arm = globals[G_MOMENT_ARM];
    v.tvac = globals[G_TVAC] * params[pb + P_THRUST_SCALE];
    v.ev = globals[G_EV] * params[pb + P_EV_SCALE];
    v.iyy = globals[G_IYY] * params[pb + P_IYY_SCALE];
    let ac = params[pb + P_ALPHA_CONSTRAINT] > R(0.5);
    let dt = globals[G_DT];
    let a_f = globals[G_A_F];
    let t_stage = state[base + S_T_STAGE];
    let t_switch = state[base + S_T_SWITCH];
    var p: Pair;
    for (var i = 0u; i < 7u; i++) {
        p.x0[i] = state[base + S_X + i];
        p.dx[i] = state[base + S_C + i];
    }
    var t0 = state[base + S_T];
    var td = state[base + S_TC];
    var stage = u32(state[base + S_STAGE]);
    var status = R(-1.0);
    var x = value(p);
    var k1: array<R, 7>;
    if (state[base + S_STARTED] < R(0.5)) {
        k1 = record(v, base, 1u, x, false).d;
        state[base + S_STARTED] = R(1.0);
    } else {
        // Resuming in a later dispatch: k1 at the stored state.
        k1 = rhs(v, stage, x, ac && stage == 1u && t0 + td >= t_switch - R(1e-9));
    }
    for (var step = 0u; step < disp.steps; step++) {
        let t = t0 + td;
        var h = dt;
        var ev = 0u;
        if (stage == 1u) {
            if (ac && t < t_switch - R(1e-12) && t + h >= t_switch - R(1e-12)) {
                h = t_switch - t;
                ev = 1u;
            }
            if (t + h >= t_stage - R(1e-12)) {
                h = t_stage - t;
                ev = 2u;
            }
        }
        let sw = ac && stage == 1u && t >= t_switch - R(1e-9);
        let pn = advance(p.x0, p.dx, rk4_inc(v, stage, x, k1, sw, h));
        let xn = value(pn);
        if (!finite7(xn)) {
            status = R(4.0);
            break;
        }
        let a_now = semi_major(x[0], x[2]);
        let a_next = semi_major(xn[0], xn[2]);
        if (stage == 2u && a_next > R(0.0) && a_next < R(1e30) && a_next >= a_f) {
            // Secant on the step length for a(h*) = a_f (mirrors sim::fly).
            var h0 = R(0.0);
            var f0 = a_now - a_f;
            var h1 = h;
            var f1 = a_next - a_f;
            var pe = pn;
            for (var it = 0u; it < 30u; it++) {
                var hm = R(0.5) * (h0 + h1);
                if (abs(f1 - f0) > R(0.0)) { hm = h1 - f1 * (h1 - h0) / (f1 - f0); }
                hm = clamp(hm, R(0.0), h);
                pe = advance(p.x0, p.dx, rk4_inc(v, stage, x, k1, false, hm));
                let xe = value(pe);
                let fm = semi_major(xe[0], xe[2]) - a_f;
                h0 = h1;
                f0 = f1;
                h1 = hm;
                f1 = fm;
                if (abs(h1 - h0) < R(1e-6) || abs(fm) < R(1e-6)) { break; }
            }
            let tt = advance_t(t0, td, h1);
            t0 = tt.x;
            td = tt.y;
            p = pe;
            x = value(p);
            record(v, base, stage, x, false);
            status = R(0.0);
            break;
        }
        let tt = advance_t(t0, td, h);
        t0 = tt.x;
        td = tt.y;
        p = pn;
        x = xn;
        if (x[0] < R(RE)) {
            status = R(2.0);
            break;
        }
        let tn = t0 + td;
        let sw2 = ac && stage == 1u && tn >= t_switch - R(1e-9);
        let rec = record(v, base, stage, x, sw2);
        k1 = rec.d;
        if (abs(rec.beta) >= globals[G_GIMBAL_LIMIT] - R(1e-12)) {
            state[base + S_SAT] = state[base + S_SAT] + h;
        }
        if (ev == 2u) {
            state[base + S_ALPHA_STAGE] = x[5] - x[3];
            state[base + S_Q_STAGE] = x[6];
            // The dropped mass is a multiple of QX[4]: the anchor stays exact.
            p.x0[4] = p.x0[4] - R(M_DROPPED_AT_STAGING);
            x = value(p);
            stage = 2u;
            k1 = record(v, base, stage, x, false).d;
        }
        if (tn >= globals[G_T_MAX]) {
            status = R(1.0);
            break;
        }
    }
    for (var i = 0u; i < 7u; i++) {
        state[base + S_X + i] = p.x0[i];
        state[base + S_C + i] = p.dx[i];
    }
    state[base + S_T] = t0;
    state[base + S_TC] = td;
    state[base + S_STAGE] = R(f32(stage));
    if (status >= R(0.0)) {
        if (status == R(0.0) && state[base + S_SAT] > globals[G_SAT_ALLOWANCE]) { status = R(3.0); }
        state[base + S_STATUS] = status;
    }
}
