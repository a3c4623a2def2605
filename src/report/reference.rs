//! The figures of `ascentmc reference`: the reference trajectory, the inner gains against
//! time (paper Fig. 5.1) and the eight gains against mass (Figs. 6.3-6.10).

use super::plot::{line_figure, Series};
use crate::guidance::GainBuild;
use crate::model::constants::RE;
use crate::ocp::Reference;
use std::path::Path;

/// Write every figure into `dir`; returns the file names written.
pub(crate) fn write_figures(
    dir: &Path,
    r: &Reference,
    g: &GainBuild,
) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let t: Vec<f64> = r.samples.iter().map(|s| s.t).collect();
    let t_stage = r.summary().t_stage_s;
    let mut fig = |name: &str,
                   title: &str,
                   xl: &str,
                   yl: &str,
                   series: Vec<Series>,
                   gap: Option<f64>|
     -> Result<(), String> {
        let mut f = line_figure(title, xl, yl, &series, gap);
        if xl == "t [s]" {
            f = f.vline(t_stage, "staging", true);
        }
        f.write(&dir.join(name))?;
        out.push(name.to_string());
        Ok(())
    };
    let ts = |f: &dyn Fn(&crate::ocp::reference::Sample) -> f64| {
        t.iter()
            .zip(&r.samples)
            .map(|(t, s)| (*t, f(s)))
            .collect::<Vec<_>>()
    };
    fig(
        "reference_altitude.svg",
        "Reference: altitude",
        "t [s]",
        "h [km]",
        vec![Series::new("h", ts(&|s| (s.r - RE) / 1e3))],
        None,
    )?;
    fig(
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
    fig(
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
    fig(
        "reference_qbar.svg",
        "Reference: dynamic pressure",
        "t [s]",
        "qbar [kPa]",
        vec![Series::new("qbar", ts(&|s| s.qbar / 1e3))],
        None,
    )?;
    let h = &g.inner;
    let tg = |v: &[crate::guidance::inner::InnerGains], k: usize| {
        h.t.iter()
            .zip(v)
            .map(|(t, g)| (*t, if k == 0 { g.k_btheta } else { g.k_bq }))
            .collect::<Vec<_>>()
    };
    fig(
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
    fig(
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
    let names = [
        ("k_br", "K_br [rad/m]"),
        ("k_bv", "K_bV [rad/(m/s)]"),
        ("k_bgamma", "K_bgamma [-]"),
        ("k_thetar", "K_thetar [rad/m]"),
        ("k_thetav", "K_thetaV [rad/(m/s)]"),
        ("k_thetagamma", "K_thetagamma [-]"),
    ];
    let figs = ["6.3", "6.4", "6.5", "6.8", "6.7", "6.6"];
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
        fig(
            &format!("noc_gain_{key}.svg"),
            &format!("Neighboring-optimal gain {key} vs mass (Fig. {})", figs[j]),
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
        fig(
            &format!("schedule_{key}.svg"),
            &format!("Inner gain {key} vs mass (Fig. {fign})"),
            "mass [t]",
            label,
            vec![Series::new(key, pts)],
            Some(20.0),
        )?;
    }
    Ok(out)
}
