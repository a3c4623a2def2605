//! The figures of `ascentmc reference`: the reference trajectory, the inner gains against
//! time (paper Fig. 5.1) and the eight gains against mass (Figs. 6.3-6.10).

use super::plot::{line_figure, Series};
use crate::guidance::GainBuild;
use crate::ocp::Reference;
use std::path::Path;

/// Write every figure into `dir`; returns the file names written.
pub(crate) fn write_figures(
    dir: &Path,
    r: &Reference,
    g: &GainBuild,
) -> Result<Vec<String>, String> {
    let mut figs = Figures {
        dir,
        t_stage: r.summary().t_stage_s,
        out: Vec::new(),
    };
    trajectory(&mut figs, r)?;
    inner_gains(&mut figs, g)?;
    outer_gains(&mut figs, g)?;
    Ok(figs.out)
}

/// Where the figures go, and the names written.
struct Figures<'a> {
    dir: &'a Path,
    /// Staging time \[s\], marked on every figure against time.
    t_stage: Option<f64>,
    out: Vec<String>,
}

impl Figures<'_> {
    /// A line figure of `series` written as `name`; `gap` breaks lines across a jump in x.
    fn add(
        &mut self,
        name: &str,
        title: &str,
        xl: &str,
        yl: &str,
        series: Vec<Series>,
        gap: Option<f64>,
    ) -> Result<(), String> {
        let mut f = line_figure(title, xl, yl, &series, gap);
        if let (Some(t), "t [s]") = (self.t_stage, xl) {
            f = f.vline(t, "staging", true);
        }
        f.write(&self.dir.join(name))?;
        self.out.push(name.to_string());
        Ok(())
    }
}

/// The reference trajectory against time: altitude, angles, alpha and beta, qbar.
fn trajectory(figs: &mut Figures, r: &Reference) -> Result<(), String> {
    let re = r.problem.vehicle.def.planet.radius;
    let ts = |f: &dyn Fn(&crate::ocp::reference::Sample) -> f64| {
        r.samples.iter().map(|s| (s.t, f(s))).collect::<Vec<_>>()
    };
    figs.add(
        "reference_altitude.svg",
        "Reference: altitude",
        "t [s]",
        "h [km]",
        vec![Series::new("h", ts(&|s| (s.r - re) / 1e3))],
        None,
    )?;
    figs.add(
        "reference_gamma_theta.svg",
        "Reference: flight-path and pitch angle",
        "t [s]",
        "angle [deg]",
        vec![
            Series::new("gamma", ts(&|s| s.gamma.to_degrees())),
            Series::new("theta", ts(&|s| s.theta.to_degrees())),
        ],
        None,
    )?;
    figs.add(
        "reference_alpha_beta.svg",
        "Reference: angle of attack and gimbal",
        "t [s]",
        "angle [deg]",
        vec![
            Series::new("alpha", ts(&|s| s.alpha.to_degrees())),
            Series::new("beta", ts(&|s| s.beta.to_degrees())),
        ],
        None,
    )?;
    figs.add(
        "reference_qbar.svg",
        "Reference: dynamic pressure",
        "t [s]",
        "qbar [kPa]",
        vec![Series::new("qbar", ts(&|s| s.qbar / 1e3))],
        None,
    )?;
    Ok(())
}

/// The inner gains against time, both variants (Fig. 5.1).
fn inner_gains(figs: &mut Figures, g: &GainBuild) -> Result<(), String> {
    let h = &g.inner;
    let tg = |v: &[crate::guidance::inner::InnerGains], k: usize| {
        h.t.iter()
            .zip(v)
            .map(|(t, g)| (*t, if k == 0 { g.k_btheta } else { g.k_bq }))
            .collect::<Vec<_>>()
    };
    figs.add(
        "inner_gain_k_btheta.svg",
        "Inner gain K_btheta vs time (Fig. 5.1a)",
        "t [s]",
        "K_btheta [-]",
        vec![
            Series::new("paper", tg(&h.paper_fwd, 0)),
            Series::new("consistent", tg(&h.consistent_fwd, 0)).dashed(),
        ],
        None,
    )?;
    figs.add(
        "inner_gain_k_bq.svg",
        "Inner gain K_bq vs time (Fig. 5.1b), q scaled by tau_p",
        "t [s]",
        "K_bq [-]",
        vec![
            Series::new("paper", tg(&h.paper_fwd, 1)),
            Series::new("consistent", tg(&h.consistent_fwd, 1)).dashed(),
        ],
        None,
    )?;
    Ok(())
}

/// The neighboring-optimal and inner gains against mass (Figs. 6.3-6.10).
fn outer_gains(figs: &mut Figures, g: &GainBuild) -> Result<(), String> {
    let names = [
        ("k_br", "K_br [rad/m]"),
        ("k_bv", "K_bV [rad/(m/s)]"),
        ("k_bgamma", "K_bgamma [-]"),
        ("k_thetar", "K_thetar [rad/m]"),
        ("k_thetav", "K_thetaV [rad/(m/s)]"),
        ("k_thetagamma", "K_thetagamma [-]"),
    ];
    let numbers = ["6.3", "6.4", "6.5", "6.8", "6.7", "6.6"];
    for (j, (key, label)) in names.iter().enumerate() {
        let pts: Vec<(f64, f64)> = g
            .outer
            .iter()
            .flat_map(|o| {
                o.mass
                    .iter()
                    .zip(&o.gains)
                    .map(move |(m, k)| (*m / 1e3, k[j]))
            })
            .collect();
        figs.add(
            &format!("noc_gain_{key}.svg"),
            &format!(
                "Neighboring-optimal gain {key} vs mass (Fig. {})",
                numbers[j]
            ),
            "mass [t]",
            label,
            vec![Series::new(key, pts)],
            Some(20.0),
        )?;
    }
    for (key, col, fign, label) in [
        ("k_btheta", 6usize, "6.9", "K_btheta [rad/rad]"),
        ("k_bq", 7, "6.10", "K_bq [-] (q scaled by tau_p)"),
    ] {
        let pts: Vec<(f64, f64)> = g
            .schedule
            .stages
            .iter()
            .flat_map(|s| {
                s.columns[0]
                    .iter()
                    .zip(&s.columns[col])
                    .map(|(m, k)| (*m / 1e3, *k))
            })
            .collect();
        figs.add(
            &format!("schedule_{key}.svg"),
            &format!("Inner gain {key} vs mass (Fig. {fign})"),
            "mass [t]",
            label,
            vec![Series::new(key, pts)],
            Some(20.0),
        )?;
    }
    Ok(())
}
