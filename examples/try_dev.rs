use ascentmc::ocp::start::*;
use ascentmc::ocp::newton::*;
use ascentmc::ocp::Problem;
use ascentmc::model::scales;
fn main() {
    let k: f64 = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(1.0);
    let n2: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(3);
    let p = Problem::default().with_aero_scale(k);
    let t = std::time::Instant::now();
    let (sys, x, fl) = from_flight(&p, 2, n2, 0.5).expect("guess");
    let zf = fl.z.last().unwrap();
    println!("guess in {:?}: law {:?} tf={:.2}s m_f={:.0}", t.elapsed(), fl.law, fl.t_f*scales::time(), zf[3]*scales::MASS);
    let f = sys.residual(&x);
    println!("initial |F| = {:e}; F = {:.3?}", f.norm(), f.as_slice());
    let out = solve(&sys, x, &NewtonSettings { tol: 1e-10, max_iter: 60 });
    println!("newton: {} {:?} in {:?}", out.why, out.history, t.elapsed());
    if out.converged {
        let ends = sys.arc_ends(&out.x);
        println!("m_f = {:.2} tf = {:.3}", ends.last().unwrap()[3]*scales::MASS, out.x[sys.cols.t_f()]*scales::time());
    }
}
