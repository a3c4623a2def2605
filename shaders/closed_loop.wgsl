// The closed loop of src/sim/ (the Rust model is the source of truth; tests/gpu_parity.rs keeps
// the two honest): the 7-state vehicle (paper eq. 2.1) flown by the combined law of paper 7.1
// with RK4 under the step control of src/sim/step.rs (at most dt, at most STIFF / rho with rho the
// pitch-mode speed bound, the embedded estimate h/6 (k4 - k5) checked on every step, rejected
// steps retried shorter, a step budget), staging and the alpha switch on exact steps, the end
// where a = a_f located by secant iteration on the step length. One invocation flies one run; a
// run's integration is split over several dispatches (its state lives in `state`); the host
// dispatches until `flying` (runs still flying after a dispatch) reads 0.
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
    total: u32,
}

@group(0) @binding(0) var<uniform> disp: Dispatch;

// Index of field f of run r in the state buffer (structure of arrays).
fn si(r: u32, f: u32) -> u32 { return f * disp.total + r; }
@group(0) @binding(1) var<storage, read> globals: array<R>;
@group(0) @binding(2) var<storage, read> sched: array<R>;
@group(0) @binding(3) var<storage, read> params: array<R>;
@group(0) @binding(4) var<storage, read_write> state: array<R>;
@group(0) @binding(5) var<storage, read_write> flying: atomic<u32>;

// The vehicle's atmosphere at h_km: (density, speed of sound). Appendix A's fit where the
// globals hold no table (G_ATM_N = 0); else the table (generated: atm_table).
fn atm_at(h_km: R) -> vec2<R> {
    if (u32(globals[G_ATM_N]) == 0u) {
        return vec2<R>(density_r(h_km), sound_speed_r(h_km));
    }
    let t = atm_table(h_km);
    return vec2<R>(t[0], t[1]);
}

// Where the atmosphere's cell of h_km starts: the table at G_ATM_OFF holds G_ATM_N knots,
// then ATM_CELL numbers per cell.
fn atm_cell(h_km: R) -> u32 {
    let n = u32(globals[G_ATM_N]);
    let off = u32(globals[G_ATM_OFF]);
    return off + n + knot_interval(off, n, h_km) * ATM_CELL;
}

// The interval of x among the n knots at globals[off..]: the last knot <= x, within [0, n - 2]
// (the first or last interval outside the knots).
fn knot_interval(off: u32, n: u32, x: R) -> u32 {
    var lo = 0u;
    var hi = n - 1u;
    for (var k = 0u; k < KNOT_HALVINGS && hi - lo > 1u; k = k + 1u) {
        let mid = (lo + hi) / 2u;
        if (globals[off + mid] <= x) { lo = mid; } else { hi = mid; }
    }
    return lo;
}

// The stage's aerodynamics: Appendix A's model where its SD_AERO_OFF is negative, else its
// table there (generated: aero_table).
fn aero_at(stage: u32, mach: R, a_d: R) -> Aero {
    let off = stage_data(stage, SD_AERO_OFF);
    if (off < R(0.0)) {
        return aero_appendix_a(mach, a_d);
    }
    return aero_table(off, mach, a_d);
}

// Where the cell of (mach, a_d) starts in the aerodynamic table at off_f: Mach and alpha knot
// counts, the knots, then AERO_CELL numbers per cell, Mach-major.
fn aero_cell(off_f: R, mach: R, a_d: R) -> u32 {
    let off = u32(off_f);
    let nm = u32(globals[off]);
    let na = u32(globals[off + 1u]);
    let mk = off + 2u;
    let ak = mk + nm;
    let i = knot_interval(mk, nm, mach);
    let j = knot_interval(ak, na, a_d);
    return ak + na + (i * (na - 1u) + j) * AERO_CELL;
}

// The stage's pitch inertia at mass m (before the run's scale): the linear fit where its
// SD_IYY_OFF is negative, else its table there (generated: iyy_table).
fn iyy_at(stage: u32, m: R) -> R {
    let off = stage_data(stage, SD_IYY_OFF);
    if (off < R(0.0)) {
        return iyy_fit(stage, m);
    }
    return iyy_table(off, m);
}

// Where the cell of mass m starts in the pitch-inertia table at off_f: the knot count, the
// masses, then IYY_CELL numbers per cell.
fn iyy_cell(off_f: R, m: R) -> u32 {
    let off = u32(off_f);
    let n = u32(globals[off]);
    return off + 1u + n + knot_interval(off + 1u, n, m) * IYY_CELL;
}

// The vehicle's data of `stage` (1, 2 or 3), field `k` (SD_...), from the globals.
fn stage_data(stage: u32, k: u32) -> R {
    return globals[G_S1_ENGINES + (stage - 1u) * SD_N + k];
}

// Schedule values at mass m in `stage` (generated: schedule_values) from where its nodes lie
// in the schedule buffer.
fn sched_at(stage: u32, m: R) -> Sv {
    let off = u32(globals[G_SCHED_OFF1 + 2u * (stage - 1u)]);
    let n = u32(globals[G_SCHED_N1 + 2u * (stage - 1u)]);
    let m0 = sched[off];
    return schedule_values(R(f32(off)), R(f32(n)), m0, m0 - sched[off + n - 1u], m);
}

// Where the cell of interval i starts: the stage's n_f node masses at off_f, then SCHED_CELL
// numbers per interval.
fn sched_cell(off_f: R, n_f: R, i: R) -> u32 {
    return u32(off_f) + u32(n_f) + u32(i) * SCHED_CELL;
}

// Time to the next interior node of the stage's schedule below mass m at the mass rate dm
// (< 0), where the law's slope changes (guidance::schedule::StageIndex::next_node and
// sim::closed_loop::eval's to_node); NO_EVENT where none is ahead.
fn to_node(stage: u32, m: R, dm: R) -> R {
    let off = u32(globals[G_SCHED_OFF1 + 2u * (stage - 1u)]);
    let n = u32(globals[G_SCHED_N1 + 2u * (stage - 1u)]);
    let m0 = sched[off];
    let span = m0 - sched[off + n - 1u];
    let intervals = R(f32(n - 1u));
    let u = (m0 - m) / span * intervals;
    let k = max(floor(u + R(NODE_TOL)), R(0.0)) + R(1.0);
    if (k > R(f32(n - 2u)) || !(-dm > R(0.0))) { return R(NO_EVENT); }
    return (m - (m0 - span * (k / intervals))) / -dm;
}

// The combined law (guidance::law::command; generated: command_given) at the schedule's
// values at the run's mass.
fn law(stage: u32, x: array<R, 7>, sw: bool) -> Command {
    return command_given(sched_at(stage, x[4]), x, sw, globals[G_TAU_P], globals[G_ATTITUDE_LIMIT], globals[G_PITCH_RATE_REF] > R(0.5));
}

// The derivative at a state with what the bookkeeping and the step control need from the same
// evaluation (mirrors sim::Eval).
struct Deriv {
    d: array<R, 7>,
    beta: R,
    beta_cmd: R,
    qbar: R,
    rho: R,
    // The pitch loop's least decay rate (sim::step::pitch_mode).
    sigma: R,
    alpha: R,
    // 1 outside the stage's aerodynamic table (Forces::outside), else 0.
    outside: R,
}

// The along-track wind at h_km [m/s] (model::wind::WindProfile::at; generated: jet_wind and
// with_gust): the table (from the globals at G_WIND_OFF: G_WIND_N altitudes, then as many
// speeds) plus the jet, scaled by the run's factor, with the run's 1-cosine gust.
fn wind_at(v: Veh, h_km: R) -> R {
    var w = R(0.0);
    let n = u32(globals[G_WIND_N]);
    let off = u32(globals[G_WIND_OFF]);
    if (n > 0u) {
        if (h_km <= globals[off]) {
            w = globals[off + n];
        } else if (h_km >= globals[off + n - 1u]) {
            w = globals[off + 2u * n - 1u];
        } else {
            for (var i = 0u; i + 1u < n; i++) {
                let a0 = globals[off + i];
                let a1 = globals[off + i + 1u];
                if (h_km >= a0 && h_km < a1) {
                    let w0 = globals[off + n + i];
                    w = w0 + (h_km - a0) / (a1 - a0) * (globals[off + n + i + 1u] - w0);
                }
            }
        }
    }
    let peak = globals[G_JET_PEAK];
    if (peak != R(0.0)) {
        w = w + jet_wind(h_km, peak, v.jet_alt, globals[G_JET_FWHM]);
    }
    w = w * v.wscale;
    if (v.gust_amp != R(0.0)) {
        w = with_gust(w, h_km, v.gust_amp, v.gust_alt, globals[G_GUST_THICK]);
    }
    return w;
}

// The equations at a state and what the pitch-mode bound needs from the same evaluation.
struct Core {
    d: array<R, 7>,
    beta: R,
    beta_cmd: R,
    f: Forces,
    iyy: R,
    kt: R,
    kq: R,
}

// The derivative alone: the RK4 stages (no pitch-mode bound computed there).
fn rhs(v: Veh, stage: u32, x: array<R, 7>, sw: bool) -> array<R, 7> {
    return rhs_core(v, stage, x, sw).d;
}

// The derivative with the bookkeeping, the pitch-mode speed bound and the damping (generated:
// pitch_mode_at): at step ends only.
fn rhs_full(v: Veh, stage: u32, x: array<R, 7>, sw: bool) -> Deriv {
    let c = rhs_core(v, stage, x, sw);
    let pm = pitch_mode_at(v, stage, c.f, c.iyy, c.kt, c.kq);
    return Deriv(c.d, c.beta, c.beta_cmd, c.f.qbar, pm.rho, pm.sigma, c.f.alpha, c.f.outside);
}

// The 7-state equations under the law (sim::closed_loop::eval; generated: command_given,
// airflow, forces, gravity, full_rates_given): the gimbal command clamped at its limit, the
// airflow in the run's wind, the forces, the pitch inertia with the run's scale.
fn rhs_core(v: Veh, stage: u32, x: array<R, 7>, sw: bool) -> Core {
    let lw = law(stage, x, sw);
    let lim = globals[G_GIMBAL_LIMIT];
    let beta = clamp(lw.beta, -lim, lim);
    let sg = sin_r(x[3]);
    let cg = cos_r(x[3]);
    let h_km = (x[0] - globals[G_RE]) * R(1e-3);
    let air = airflow(x[2], sg, cg, wind_at(v, h_km));
    let f = forces_r(v, stage, h_km, air.speed, x[5] - x[3] - air.delta);
    let g = gravity(x[0]);
    let iyy = iyy_at(stage, x[4]) * v.iyy;
    let d = full_rates_given(v, stage, f, g, iyy, x, sg, cg, beta, air);
    return Core(d, beta, lw.beta, f, iyy, lw.k_theta, lw.k_q);
}

fn axpy(x: array<R, 7>, k: array<R, 7>, c: R) -> array<R, 7> {
    var o = x;
    for (var i = 0u; i < 7u; i++) { o[i] = x[i] + c * k[i]; }
    return o;
}

// RK4 increment h/6 (k1 + 2 (k2 + k3) + k4) (mirrors integrate::rk4_step_from); k1, the
// derivative at x, comes from the caller; k4 comes back for the error estimate.
struct Inc {
    d: array<R, 7>,
    k4: array<R, 7>,
}

fn rk4_inc(v: Veh, stage: u32, x: array<R, 7>, k1: array<R, 7>, sw: bool, h: R) -> Inc {
    let k2 = rhs(v, stage, axpy(x, k1, R(0.5) * h), sw);
    let k3 = rhs(v, stage, axpy(x, k2, R(0.5) * h), sw);
    let k4 = rhs(v, stage, axpy(x, k3, h), sw);
    var d: array<R, 7>;
    for (var i = 0u; i < 7u; i++) { d[i] = (k1[i] + (k2[i] + k3[i]) * R(2.0) + k4[i]) * (h / R(6.0)); }
    return Inc(d, k4);
}

// The semi-major axis about the vehicle's planet (generated: semi_major_axis).
fn semi_major(r: R, v: R) -> R {
    return semi_major_axis(globals[G_MU], r, v);
}

fn finite7(x: array<R, 7>) -> bool {
    var ok = true;
    for (var i = 0u; i < 7u; i++) {
        let a = abs(x[i]);
        // NaN fails every comparison; infinity exceeds the largest finite R.
        ok = ok && (a <= R_MAX);
    }
    return ok;
}

// The maxima at a step end (sim::maxima::record; generated: load_maxima, record_dense,
// record_sparse, store_maxima). dq_end: the rate q' at the step's end under the step's own law
// (k.d[6] but where the step ends on a switch of the law).
fn record(base: u32, x: array<R, 7>, k: Deriv, dq_end: R, t: R) {
    let m = load_maxima(base);
    if (globals[G_DENSE_PEAKS] > R(0.5)) {
        store_maxima(base, record_dense(m, t, x, k, dq_end));
    } else {
        store_maxima(base, record_sparse(m, t, x, k, dq_end));
    }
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

// The run's vehicle: the nominal's scales times the run's (the parameters of run `pb`).
fn vehicle_of(pb: u32) -> Veh {
    var v: Veh;
    v.cl = globals[G_CL] * params[P_CL_SCALE * disp.total + pb];
    v.cd = globals[G_CD] * params[P_CD_SCALE * disp.total + pb];
    v.cm = globals[G_CM] * params[P_CM_SCALE * disp.total + pb];
    v.dens = globals[G_DENSITY] * params[P_DENSITY_SCALE * disp.total + pb];
    v.arm = globals[G_MOMENT_ARM];
    v.ts = globals[G_TVAC] * params[P_THRUST_SCALE * disp.total + pb];
    v.es = globals[G_EV] * params[P_EXHAUST_VELOCITY_SCALE * disp.total + pb];
    v.iyy = globals[G_IYY] * params[P_IYY_SCALE * disp.total + pb];
    v.wscale = params[P_WIND_SCALE * disp.total + pb];
    v.jet_alt = globals[G_JET_ALT] + params[P_WIND_JET_ALT_SHIFT * disp.total + pb];
    v.gust_amp = globals[G_GUST_AMP] + params[P_GUST_AMP_SHIFT * disp.total + pb];
    v.gust_alt = globals[G_GUST_ALT] + params[P_GUST_ALT_SHIFT * disp.total + pb];
    return v;
}

// A run's events (sim::ordinary::Events): whether it flies the alpha constraint and its switch
// time (its separations' times are the run's own, Run::t_next).
struct Events {
    ac: bool,
    t_switch: R,
}

// The commanded pitch is gamma at time t in `stage` (the alpha constraint, paper 7.4).
fn switched(e: Events, stage: u32, t: R) -> bool {
    return e.ac && stage == 1u && t >= e.t_switch - R(SWITCH_TOL);
}

// One run between steps: what `main` loads from `state` and stores back (sim::flight's
// Ordinary part and its k1, the time and state in deviation form).
struct Run {
    p: Pair,
    x: array<R, 7>,
    t0: R,
    td: R,
    stage: u32,
    // The next separation's time (sim::ordinary::Events::t_stage; NO_EVENT after the last).
    t_next: R,
    h_ctrl: R,
    steps: R,
    rejected: R,
    // Right-hand-side evaluations as the CPU counts them (sim::ordinary::Ordinary::rhs; a
    // dispatch's resumed k1 is not the run's and is not counted).
    rhs: R,
    // Below 0 while flying, else the Status code.
    status: R,
    k1: Deriv,
}

fn load(base: u32, v: Veh, e: Events) -> Run {
    var r: Run;
    for (var i = 0u; i < 7u; i++) {
        r.p.x0[i] = state[si(base, S_X + i)];
        r.p.dx[i] = state[si(base, S_C + i)];
    }
    r.t0 = state[si(base, S_T)];
    r.td = state[si(base, S_TC)];
    r.stage = u32(state[si(base, S_STAGE)]);
    r.t_next = state[si(base, S_T_NEXT)];
    r.h_ctrl = state[si(base, S_HCTRL)];
    r.steps = state[si(base, S_STEPS)];
    r.rejected = state[si(base, S_REJECTED)];
    r.rhs = state[si(base, S_RHS)];
    r.status = R(-1.0);
    r.x = value(r.p);
    if (state[si(base, S_STARTED)] < R(0.5)) {
        r.k1 = rhs_full(v, 1u, r.x, false);
        record(base, r.x, r.k1, r.k1.d[6], r.t0 + r.td);
        state[si(base, S_STARTED)] = R(1.0);
        r.h_ctrl = globals[G_DT];
        r.rhs = R(1.0);
    } else {
        // Resuming in a later dispatch: k1 at the stored state.
        r.k1 = rhs_full(v, r.stage, r.x, switched(e, r.stage, r.t0 + r.td));
    }
    return r;
}

fn store(base: u32, r: Run) {
    for (var i = 0u; i < 7u; i++) {
        state[si(base, S_X + i)] = r.p.x0[i];
        state[si(base, S_C + i)] = r.p.dx[i];
    }
    state[si(base, S_T)] = r.t0;
    state[si(base, S_TC)] = r.td;
    state[si(base, S_STAGE)] = R(f32(r.stage));
    state[si(base, S_T_NEXT)] = r.t_next;
    state[si(base, S_HCTRL)] = r.h_ctrl;
    state[si(base, S_STEPS)] = r.steps;
    state[si(base, S_REJECTED)] = r.rejected;
    state[si(base, S_RHS)] = r.rhs;
    if (r.status < R(0.0)) {
        atomicAdd(&flying, 1u);
        return;
    }
    var status = r.status;
    let adaptive = globals[G_STEP_ADAPTIVE] > R(0.5);
    if (status == R(STATUS_OK) && r.x[4] < globals[G_M_EMPTY]) {
        status = R(STATUS_PROPELLANT_EXHAUSTED);
    }
    if (status == R(STATUS_OK) && state[si(base, S_SAT)] > globals[G_SAT_ALLOWANCE]) {
        status = R(STATUS_GIMBAL_SATURATED);
    }
    if (status == R(STATUS_OK) && !adaptive && state[si(base, S_MAX_ERR)] > R(1.0)) {
        status = R(STATUS_STEP_UNRESOLVED);
    }
    state[si(base, S_STATUS)] = status;
}

// The next step (sim::ordinary::plan): at most dt, under step control at most the proposal and
// STIFF / rho and at least the smallest step, landing on the alpha switch or staging when it
// reaches them. `ev`: 0 none, 1 the switch, 2 staging.
struct Planned {
    h: R,
    ev: u32,
    // Cut short to end on a schedule node.
    cut: bool,
}

fn plan(v: Veh, r: Run, e: Events) -> Planned {
    let t = r.t0 + r.td;
    var h = globals[G_DT];
    var cut = false;
    if (globals[G_STEP_ADAPTIVE] > R(0.5)) {
        // The step rules (sim::ordinary::controlled_step, generated).
        var gust_r = R(NO_EVENT);
        if (v.gust_amp != R(0.0)) {
            gust_r = globals[G_RE] + v.gust_alt * R(1e3);
        }
        var last = R(0.0);
        if (last_stage(r.stage)) {
            last = R(1.0);
        }
        let tn = to_node(r.stage, r.x[4], r.k1.d[4]);
        let c = controlled_step(h, r.x, t, r.h_ctrl, r.k1, tn, r.t_next, last, gust_r);
        h = c.h;
        cut = c.cut > R(0.5);
    }
    var ev = 0u;
    if (r.stage == 1u && e.ac && t < e.t_switch - R(EVENT_TOL) && t + h >= e.t_switch - R(EVENT_TOL)) {
        h = e.t_switch - t;
        ev = 1u;
    }
    if (!last_stage(r.stage) && t + h >= r.t_next - R(EVENT_TOL)) {
        h = r.t_next - t;
        ev = 2u;
    }
    return Planned(h, ev, cut && ev == 0u);
}

// The end (sim::flight::Flight::end_at_orbit): a crosses a_f within the step of length h from
// the run's state; secant on the step length for a(h*) = a_f, then the state there.
fn end_at_orbit(v: Veh, base: u32, r: ptr<function, Run>, h: R, a_now: R, a_next: R, pn: Pair) {
    let a_f = globals[G_A_F];
    var h0 = R(0.0);
    var f0 = a_now - a_f;
    var h1 = h;
    var f1 = a_next - a_f;
    var pe = pn;
    for (var j = 0u; j < SECANT_ITERATIONS; j++) {
        var hm = R(0.5) * (h0 + h1);
        if (abs(f1 - f0) > R(0.0)) { hm = h1 - f1 * (h1 - h0) / (f1 - f0); }
        hm = clamp(hm, R(0.0), h);
        pe = advance((*r).p.x0, (*r).p.dx, rk4_inc(v, (*r).stage, (*r).x, (*r).k1.d, false, hm).d);
        (*r).rhs = (*r).rhs + R(SECANT_RHS);
        let xe = value(pe);
        let fm = semi_major(xe[0], xe[2]) - a_f;
        h0 = h1;
        f0 = f1;
        h1 = hm;
        f1 = fm;
        if (abs(h1 - h0) < R(SECANT_STEP_TOL) || abs(fm) < R(SECANT_AXIS_TOL)) { break; }
    }
    let tt = advance_t((*r).t0, (*r).td, h1);
    (*r).t0 = tt.x;
    (*r).td = tt.y;
    (*r).p = pe;
    (*r).x = value(pe);
    let ke = rhs_full(v, (*r).stage, (*r).x, false);
    (*r).rhs = (*r).rhs + R(1.0);
    state[si(base, S_SAT)] = state[si(base, S_SAT)] + time_beyond((*r).k1.beta_cmd, ke.beta_cmd, h1);
    record(base, (*r).x, ke, ke.d[6], (*r).t0 + (*r).td);
    (*r).status = R(STATUS_OK);
}

// The stage that reaches orbit (the one after the last separation).
fn last_stage(stage: u32) -> bool {
    return stage > u32(globals[G_N_SEP]);
}

// Staging (sim::flight::Flight::stage_off): the separation's record taken (sim::separation),
// the dropped mass (from the schedule) off in whole quanta from the anchor and the rest from
// the deviation (the anchor stays exact), the next stage under the law without the switch,
// and its own separation, if any, at its burnout mass (a known time: its mass flow is
// constant).
fn stage_off(v: Veh, base: u32, r: ptr<function, Run>) {
    let k = (*r).stage - 1u;
    store_separation(base, k, at_separation((*r).t0 + (*r).td, (*r).x, (*r).k1, globals[G_RE]));
    let drop = globals[G_SEP1_DROPPED + 2u * k];
    if (ANCHORED) {
        let whole = floor(drop / QX[4]) * QX[4];
        (*r).p.x0[4] = (*r).p.x0[4] - whole;
        (*r).p.dx[4] = (*r).p.dx[4] - (drop - whole);
    } else {
        (*r).p.x0[4] = (*r).p.x0[4] - drop;
    }
    (*r).x = value((*r).p);
    (*r).stage = (*r).stage + 1u;
    if (last_stage((*r).stage)) {
        (*r).t_next = R(NO_EVENT);
    } else {
        let burnout = globals[G_SEP1_MASS + 2u * k + 2u];
        (*r).t_next = (*r).t0 + (*r).td + ((*r).x[4] - burnout) / mass_flow(v, (*r).stage);
    }
    (*r).k1 = rhs_full(v, (*r).stage, (*r).x, false);
    (*r).rhs = (*r).rhs + R(1.0);
    record(base, (*r).x, (*r).k1, (*r).k1.d[6], (*r).t0 + (*r).td);
}

// One step attempt of the run (sim::flight: plan, the RK4 step, complete): rejected and
// retried shorter, or taken with its events; the run's status set where it ends.
fn attempt(v: Veh, base: u32, e: Events, r: ptr<function, Run>) {
    let adaptive = globals[G_STEP_ADAPTIVE] > R(0.5);
    let min_step = globals[G_MIN_STEP];
    if ((*r).steps + (*r).rejected >= globals[G_MAX_STEPS]) {
        (*r).status = R(STATUS_STEP_UNRESOLVED);
        return;
    }
    let pl = plan(v, *r, e);
    let h = pl.h;
    let t = (*r).t0 + (*r).td;
    let sw = switched(e, (*r).stage, t);
    let x = (*r).x;
    let inc = rk4_inc(v, (*r).stage, x, (*r).k1.d, sw, h);
    (*r).rhs = (*r).rhs + R(ATTEMPT_RHS);
    let pn = advance((*r).p.x0, (*r).p.dx, inc.d);
    let xn = value(pn);
    let finite = finite7(xn);
    var k5: Deriv;
    if (finite) { k5 = rhs_full(v, (*r).stage, xn, sw); }
    var err = R_MAX;
    if (finite && finite7(k5.d)) { err = error_norm(x, xn, inc.k4, k5.d, h); }
    // A step across the gimbal limit's kink is retried ending at the crossing
    // (sim::maxima::kink_inside).
    var kink = false;
    var h_kink = h;
    if (adaptive && globals[G_GIMBAL_KINKS] > R(0.5) && finite) {
        let lim = globals[G_GIMBAL_LIMIT];
        let s0 = abs((*r).k1.beta_cmd) - lim;
        let s1 = abs(k5.beta_cmd) - lim;
        h_kink = h * s0 / (s0 - s1);
        kink = (s0 >= R(0.0)) != (s1 >= R(0.0)) && h_kink > R(KINK_TOL) && h - h_kink > R(KINK_TOL);
    }
    if (adaptive) {
        let at_min = h <= min_step * R(1.0 + MIN_STEP_REL);
        // At the smallest step a crossing is taken as it is; an error above the bound ends
        // the run.
        if (!(err <= R(1.0)) && at_min) {
            if (finite) { (*r).status = R(STATUS_STEP_UNRESOLVED); } else { (*r).status = R(STATUS_NON_FINITE); }
            return;
        }
        if ((!(err <= R(1.0)) || kink) && !at_min) {
            (*r).rejected = (*r).rejected + R(1.0);
            (*r).h_ctrl = h * step_factor(err);
            if (kink) { (*r).h_ctrl = min((*r).h_ctrl, h_kink); }
            return;
        }
        let proposal = h * step_factor(err);
        if (pl.ev == 0u && !pl.cut) { (*r).h_ctrl = proposal; } else { (*r).h_ctrl = max((*r).h_ctrl, proposal); }
    }
    if (err < R_MAX) { state[si(base, S_MAX_ERR)] = max(state[si(base, S_MAX_ERR)], err); }
    if (!finite) {
        (*r).status = R(STATUS_NON_FINITE);
        return;
    }
    (*r).steps = (*r).steps + R(1.0);
    let a_next = semi_major(xn[0], xn[2]);
    if (last_stage((*r).stage) && a_next > R(0.0) && a_next <= R_MAX && a_next >= globals[G_A_F]) {
        end_at_orbit(v, base, r, h, semi_major(x[0], x[2]), a_next, pn);
        return;
    }
    state[si(base, S_SAT)] = state[si(base, S_SAT)] + time_beyond((*r).k1.beta_cmd, k5.beta_cmd, h);
    let tt = advance_t((*r).t0, (*r).td, h);
    (*r).t0 = tt.x;
    (*r).td = tt.y;
    (*r).p = pn;
    (*r).x = xn;
    if (xn[0] < globals[G_RE]) {
        (*r).status = R(STATUS_CRASHED);
        return;
    }
    if (xn[4] < globals[G_M_EMPTY]) {
        (*r).status = R(STATUS_PROPELLANT_EXHAUSTED);
        return;
    }
    let tn = (*r).t0 + (*r).td;
    if (pl.ev == 0u) {
        (*r).k1 = k5;
    } else {
        (*r).k1 = rhs_full(v, (*r).stage, xn, switched(e, (*r).stage, tn));
        (*r).rhs = (*r).rhs + R(1.0);
    }
    record(base, xn, (*r).k1, k5.d[6], tn);
    if (pl.ev == 2u) {
        stage_off(v, base, r);
    }
    if ((*r).k1.outside > R(0.5)) {
        (*r).status = R(STATUS_OUT_OF_TABLE);
        return;
    }
    if (tn >= globals[G_T_MAX]) {
        (*r).status = R(STATUS_TIME_LIMIT);
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= disp.count) { return; }
    // State and parameters are laid out field by field (structure of arrays): field f of run
    // `run` at f * total + run, so that neighbouring invocations read neighbouring words.
    let run = gid.x + disp.first;
    if (state[si(run, S_STATUS)] >= R(0.0)) { return; } // finished in an earlier dispatch
    let v = vehicle_of(run);
    let e = Events(
        params[P_ALPHA_CONSTRAINT * disp.total + run] > R(0.5),
        state[si(run, S_T_SWITCH)],
    );
    var r = load(run, v, e);
    for (var it = 0u; it < disp.steps; it++) {
        attempt(v, run, e, &r);
        if (r.status >= R(0.0)) { break; }
    }
    store(run, r);
}
