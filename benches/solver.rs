//! Solver benchmark (not a test): the reference from scratch, a warm re-solve, and the whole
//! schedule (reference + eight re-solves + gains), on one core (a one-thread rayon pool) and on
//! all cores. `cargo bench --bench solver`
use ascentmc::ocp::{Problem, Reference, SolveSettings};
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn run(label: &str) {
    let p = Problem::default();
    let s = SolveSettings::default();
    let mut cold = Vec::new();
    let mut r = None;
    for _ in 0..5 {
        let t = Instant::now();
        r = Some(Reference::solve(&p, &s).expect("solve"));
        cold.push(t.elapsed().as_secs_f64());
    }
    let r = r.unwrap();
    let mut q = p;
    q.start.v *= 1.01;
    q.start.gamma *= 0.99;
    let mut warm = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        let _ = r.resolve(&q).expect("resolve");
        warm.push(t.elapsed().as_secs_f64());
    }
    let mut sched = Vec::new();
    for _ in 0..3 {
        let t = Instant::now();
        let rr = Reference::solve(&p, &s).expect("solve");
        let _ = ascentmc::guidance::build(&rr, &ascentmc::guidance::ScheduleOptions::default())
            .expect("schedule");
        sched.push(t.elapsed().as_secs_f64());
    }
    println!(
        "{{\"bench\": \"solver\", \"threads\": \"{label}\", \"from_scratch_s\": {:.3}, \"warm_resolve_s\": {:.3}, \"reference_plus_schedule_s\": {:.3}, \"m_f_kg\": {:.3}}}",
        median(cold),
        median(warm),
        median(sched),
        r.summary().m_f_kg
    );
}

fn main() {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| run("1"));
    run(&rayon::current_num_threads().to_string());
}
