use ascentmc::guidance::{build, ScheduleOptions};
use ascentmc::model::constants::RE;
use ascentmc::ocp::{Problem, Reference, SolveSettings};
use ascentmc::sim::*;
fn main() {
    let r = Reference::solve(&Problem::default(), &SolveSettings::default()).unwrap();
    let nominal = r.problem.vehicle;
    let s = SimSettings { dt: 0.2, ..SimSettings::default() };
    let show = |name: &str, res: &RunResult| println!("{name:<28} {:?} m_f={:.1} t_f={:.3} hp={:.3} ha={:.3} e={:.4e} alpha_s={:.3}deg max|beta|={:.2}",
                res.status, res.m_f, res.t_f, res.perigee_alt/1e3, res.apogee_alt/1e3, res.e, res.alpha_at_staging.to_degrees(), res.max_abs_beta.to_degrees());
    let g = build(&r, &ScheduleOptions::default()).unwrap();
    let base = RunParams::default();
    show("7.1 nominal", &fly(&g.schedule, &nominal, &base, &s, None));
    let h0 = base.r0 - RE;
    let mut p = base; p.r0 = RE + 1.05 * h0; show("7.2 +5% alt", &fly(&g.schedule, &nominal, &p, &s, None));
    let mut p = base; p.v0 *= 1.05; p.q0 = -p.v0 * p.gamma0.cos() / p.r0; show("7.2 +5% V0", &fly(&g.schedule, &nominal, &p, &s, None));
    let mut p = base; p.gamma0 *= 1.05; p.theta0 = p.gamma0; p.q0 = -p.v0 * p.gamma0.cos() / p.r0; show("7.2 +5% gamma0 (theta too)", &fly(&g.schedule, &nominal, &p, &s, None));
    let mut p = base; p.gamma0 *= 1.05; p.q0 = -p.v0 * p.gamma0.cos() / p.r0; show("7.2 +5% gamma0 (theta kept)", &fly(&g.schedule, &nominal, &p, &s, None));
    let mut p = base; p.m0 *= 1.02; show("7.2 +2% m0", &fly(&g.schedule, &nominal, &p, &s, None));
    let ac = RunParams { alpha_constraint: true, ..base };
    show("7.3 alpha constraint", &fly(&g.schedule, &nominal, &ac, &s, None));
    let s_nolim = SimSettings { gimbal_limit: 1.0, ..s };
    show("7.3 alpha constr, no limit", &fly(&g.schedule, &nominal, &ac, &s_nolim, None));
    for k in [0.1, 10.0] {
        let gk = build(&r, &ScheduleOptions { iyy_scale: k, ..ScheduleOptions::default() }).unwrap();
        let p = RunParams { iyy_scale: k, ..ac };
        show(&format!("7.4 Iyy x {k}"), &fly(&gk.schedule, &nominal, &p, &s, None));
        show(&format!("7.4 Iyy x {k} (nolim)"), &fly(&gk.schedule, &nominal, &p, &s_nolim, None));
    }
    let sp = SimSettings { law: ascentmc::guidance::law::LawOptions { pitch_rate_reference: true, alpha_constraint: false }, ..s };
    show("7.1 + pitch-rate reference", &fly(&g.schedule, &nominal, &base, &sp, None));
    show("7.3 + pitch-rate reference", &fly(&g.schedule, &nominal, &ac, &sp, None));
    let gc = build(&r, &ScheduleOptions { variant: ascentmc::guidance::inner::Variant::Consistent, ..ScheduleOptions::default() }).unwrap();
    show("7.1 consistent gains", &fly(&gc.schedule, &nominal, &base, &s, None));
    show("7.3 consistent gains", &fly(&gc.schedule, &nominal, &ac, &s, None));
}
