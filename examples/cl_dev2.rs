use ascentmc::guidance::{build, ScheduleOptions};
use ascentmc::model::constants::RE;
use ascentmc::ocp::{Problem, Reference, SolveSettings};
use ascentmc::sim::*;
fn main() {
    let r = Reference::solve(&Problem::default(), &SolveSettings::default()).unwrap();
    let nominal = r.problem.vehicle;
    let s = SimSettings { dt: 0.2, ..SimSettings::default() };
    let show = |name: &str, res: &RunResult| println!("{name:<28} {:?} m_f={:.1} t_f={:.3} hp={:.3} ha={:.3} e={:.4e} alpha_s={:.3}deg",
                res.status, res.m_f, res.t_f, res.perigee_alt/1e3, res.apogee_alt/1e3, res.e, res.alpha_at_staging.to_degrees());
    let g = build(&r, &ScheduleOptions::default()).unwrap();
    // Variants of the outer loop: zeroed; only beta gains; only theta gains; stage-2 gains zeroed.
    let variants: Vec<(&str, Box<dyn Fn(usize, usize) -> bool>)> = vec![
        ("full", Box::new(|_, _| true)),
        ("no outer loop", Box::new(|_, c| !(8..14).contains(&c))),
        ("beta outer only", Box::new(|_, c| !(11..14).contains(&c))),
        ("theta outer only", Box::new(|_, c| !(8..11).contains(&c))),
        ("outer in stage 1 only", Box::new(|st, c| st == 0 || !(8..14).contains(&c))),
    ];
    let base = RunParams::default();
    let h0 = base.r0 - RE;
    for (name, keep) in variants {
        let mut sc = g.schedule.clone();
        for (k, st) in sc.stages.iter_mut().enumerate() { for c in 8..14 { if !keep(k, c) { st.columns[c].iter_mut().for_each(|x| *x = 0.0); } } }
        println!("--- {name}");
        show("7.1 nominal", &fly(&sc, &nominal, &base, &s, None));
        let mut p = base; p.r0 = RE + 1.05 * h0; show("7.2 +5% alt", &fly(&sc, &nominal, &p, &s, None));
        let mut p = base; p.v0 *= 1.05; show("7.2 +5% V0", &fly(&sc, &nominal, &p, &s, None));
        let mut p = base; p.gamma0 *= 1.05; p.theta0 = p.gamma0; show("7.2 +5% gamma0", &fly(&sc, &nominal, &p, &s, None));
        let mut p = base; p.m0 *= 1.02; show("7.2 +2% m0", &fly(&sc, &nominal, &p, &s, None));
        show("7.3 alpha", &fly(&sc, &nominal, &RunParams { alpha_constraint: true, ..base }, &s, None));
    }
}
