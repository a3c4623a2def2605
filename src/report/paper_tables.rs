//! `ascentmc paper`: Tables 4.1 and 7.1-7.4 flown again, next to the paper's printed values,
//! and the comparison figures (feedback vs point mass, the epsilon family).

use super::plot::{line_figure, Series};
use crate::model::orbit::OrbitElements;
use crate::model::VehicleDef;
use crate::ocp::Reference;
use crate::paper::{PaperRow, Terminal, TABLES_7, TABLE_4_1};
use crate::sim::{HistoryRow, RunParams, RunResult, SimSettings};
use serde::Serialize;
use std::path::Path;

/// The paper's planet radius (the paper's tables are of the paper's vehicle).
trait TerminalExt {
    /// The run's terminal orbit, a in planet radii `re`.
    fn of_run(r: &RunResult, re: f64) -> Terminal;
    fn minus(&self, o: &Terminal) -> Terminal;
}

impl TerminalExt for Terminal {
    fn of_run(r: &RunResult, re: f64) -> Terminal {
        Terminal {
            a_re: r.a / re,
            e: r.e,
            perigee_km: r.perigee_alt / 1e3,
            apogee_km: r.apogee_alt / 1e3,
            m_f_kg: r.m_f,
            t_f_s: r.t_f,
        }
    }
    fn minus(&self, o: &Terminal) -> Terminal {
        Terminal {
            a_re: self.a_re - o.a_re,
            e: self.e - o.e,
            perigee_km: self.perigee_km - o.perigee_km,
            apogee_km: self.apogee_km - o.apogee_km,
            m_f_kg: self.m_f_kg - o.m_f_kg,
            t_f_s: self.t_f_s - o.t_f_s,
        }
    }
}

/// One compared row.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub table: String,
    pub case: String,
    pub paper: Terminal,
    pub ours: Terminal,
    pub diff: Terminal,
    /// Sign of (m_f - point-mass optimum), ours vs the paper's (both against their own optimum).
    pub mass_change_vs_optimum_kg: f64,
    pub paper_mass_change_vs_optimum_kg: f64,
    pub direction_matches: bool,
    pub status: String,
    pub alpha_at_staging_deg: Option<f64>,
    pub note: String,
}

/// The whole comparison plus what the figures need.
pub struct PaperReport {
    pub rows: Vec<Row>,
    pub reference: Reference,
    pub histories: Vec<(String, Vec<HistoryRow>)>,
    pub settings: SimSettings,
}

/// A named closed-loop case of Tables 7.1-7.4.
pub struct Case {
    pub paper: PaperRow,
    pub params: RunParams,
    /// Iyy scale the inner gains are rebuilt for (Table 7.4), 1 otherwise.
    pub gains_iyy_scale: f64,
    pub note: &'static str,
}

/// The cases, in the paper's order. "+5% altitude" is 5% of the initial altitude above Re;
/// "+5% gamma0" keeps alpha0 = 0 (theta0 = gamma0, as at the nominal t0); q0 follows R8.
pub fn cases() -> Vec<Case> {
    cases_for(VehicleDef::als())
}

/// The same cases (the same relative perturbations of the hand-over state and Iyy) for the
/// vehicle `def` (`ascentmc paper --vehicle`).
pub fn cases_for(def: &'static VehicleDef) -> Vec<Case> {
    let base = RunParams::nominal(def);
    let re = def.planet.radius;
    let h0 = base.r0 - re;
    let with = |f: &dyn Fn(&mut RunParams)| {
        let mut p = base;
        f(&mut p);
        p.q0 = -p.v0 * p.gamma0.cos() / p.r0;
        p
    };
    let t = TABLES_7;
    vec![
        Case {
            paper: t[0],
            params: base,
            gains_iyy_scale: 1.0,
            note: "",
        },
        Case {
            paper: t[1],
            params: with(&|p| p.r0 = re + 1.05 * h0),
            gains_iyy_scale: 1.0,
            note: "5% of the initial altitude above Re",
        },
        Case {
            paper: t[2],
            params: with(&|p| p.v0 *= 1.05),
            gains_iyy_scale: 1.0,
            note: "",
        },
        Case {
            paper: t[3],
            params: with(&|p| {
                p.gamma0 *= 1.05;
                p.theta0 = p.gamma0;
            }),
            gains_iyy_scale: 1.0,
            note: "theta0 = gamma0 (alpha0 = 0)",
        },
        Case {
            paper: t[4],
            params: with(&|p| p.m0 *= 1.02),
            gains_iyy_scale: 1.0,
            note: "",
        },
        Case {
            paper: t[5],
            params: RunParams {
                alpha_constraint: true,
                ..base
            },
            gains_iyy_scale: 1.0,
            note: "",
        },
        Case {
            paper: t[6],
            params: RunParams {
                alpha_constraint: true,
                iyy_scale: 0.1,
                ..base
            },
            gains_iyy_scale: 0.1,
            note: "inner gains rebuilt for Iyy / 10",
        },
        Case {
            paper: t[7],
            params: RunParams {
                alpha_constraint: true,
                ..base
            },
            gains_iyy_scale: 1.0,
            note: "",
        },
        Case {
            paper: t[8],
            params: RunParams {
                alpha_constraint: true,
                iyy_scale: 10.0,
                ..base
            },
            gains_iyy_scale: 10.0,
            note: "inner gains rebuilt for Iyy x 10",
        },
    ]
}

/// A case flown: its run and time history.
pub struct Flown {
    pub case: Case,
    pub result: RunResult,
    pub history: Vec<HistoryRow>,
}

/// Tabulate the reference (Table 4.1) and the flown cases (Tables 7.1-7.4) against the paper's
/// printed values. Handed results (crate::studies makes them), it computes only the comparison.
pub(crate) fn tabulate(
    reference: Reference,
    flown: Vec<Flown>,
    settings: &SimSettings,
) -> PaperReport {
    let opt_m = reference.last().m;
    let re = reference.problem.vehicle.def.planet.radius;
    let mut rows = Vec::new();
    // Table 4.1: the reference itself.
    let s = reference.summary();
    let el = OrbitElements::from_state(
        &reference.problem.vehicle.def.planet,
        reference.last().r,
        reference.last().v,
        reference.last().gamma,
    );
    let ours41 = Terminal {
        a_re: el.a / re,
        e: el.e,
        perigee_km: el.perigee_alt / 1e3,
        apogee_km: el.apogee_alt / 1e3,
        m_f_kg: s.m_f_kg,
        t_f_s: s.t_f_s,
    };
    let p41 = TABLE_4_1.values;
    rows.push(Row {
        table: "4.1".into(),
        case: TABLE_4_1.case.into(),
        paper: p41,
        diff: ours41.minus(&p41),
        ours: ours41,
        mass_change_vs_optimum_kg: 0.0,
        paper_mass_change_vs_optimum_kg: 0.0,
        direction_matches: true,
        status: "ok".into(),
        alpha_at_staging_deg: None,
        note: "the reduced optimum (indirect multiple shooting)".into(),
    });
    let mut histories = Vec::new();
    for Flown {
        case: c,
        result: r,
        history: hist,
    } in flown
    {
        histories.push((format!("{} {}", c.paper.table, c.paper.case), hist));
        let ours = Terminal::of_run(&r, re);
        let paper = c.paper.values;
        let dm = ours.m_f_kg - opt_m;
        let dp = paper.m_f_kg - TABLE_4_1.values.m_f_kg;
        rows.push(Row {
            table: c.paper.table.into(),
            case: c.paper.case.into(),
            paper,
            diff: ours.minus(&paper),
            ours,
            mass_change_vs_optimum_kg: dm,
            paper_mass_change_vs_optimum_kg: dp,
            direction_matches: dm.signum() == dp.signum(),
            status: r.status.name().into(),
            alpha_at_staging_deg: Some(r.alpha_at_staging().to_degrees()),
            note: c.note.into(),
        });
    }
    PaperReport {
        rows,
        reference,
        histories,
        settings: *settings,
    }
}

/// The comparison figures: feedback vs point mass for Table 7.1 (Figs. 7.1-7.13) and 7.3
/// (7.14-7.26), and the epsilon family near staging (7.27-7.32).
pub(crate) fn write_figures(dir: &Path, rep: &PaperReport) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let refs = &rep.reference.samples;
    let re = rep.reference.problem.vehicle.def.planet.radius;
    let t_stage = rep.reference.summary().t_stage_s;
    let mark = |f: crate::report::figure::Figure| match t_stage {
        Some(t) => f.vline(t, "staging", true),
        None => f,
    };
    let pm = |f: &dyn Fn(&crate::ocp::reference::Sample) -> f64| {
        refs.iter().map(|s| (s.t, f(s))).collect::<Vec<_>>()
    };
    let fb = |h: &[HistoryRow], f: &dyn Fn(&HistoryRow) -> f64| {
        h.iter().map(|r| (r.t, f(r))).collect::<Vec<_>>()
    };
    type Q<'a> = (
        &'a str,
        &'a str,
        Box<dyn Fn(&crate::ocp::reference::Sample) -> f64>,
        Box<dyn Fn(&HistoryRow) -> f64>,
    );
    let quantities: Vec<Q> = vec![
        (
            "altitude",
            "h [km]",
            Box::new(move |s| (s.r - re) / 1e3),
            Box::new(move |r| (r.x[0] - re) / 1e3),
        ),
        (
            "gamma",
            "gamma [deg]",
            Box::new(|s| s.gamma.to_degrees()),
            Box::new(|r| r.x[3].to_degrees()),
        ),
        (
            "theta",
            "theta [deg]",
            Box::new(|s| s.theta.to_degrees()),
            Box::new(|r| r.x[5].to_degrees()),
        ),
        (
            "q",
            "q [deg/s]",
            Box::new(|_| 0.0),
            Box::new(|r| r.x[6].to_degrees()),
        ),
        (
            "beta",
            "beta [deg]",
            Box::new(|s| s.beta.to_degrees()),
            Box::new(|r| r.beta.to_degrees()),
        ),
        (
            "alpha",
            "alpha [deg]",
            Box::new(|s| s.alpha.to_degrees()),
            Box::new(|r| r.alpha.to_degrees()),
        ),
        (
            "qbar",
            "qbar [kPa]",
            Box::new(|s| s.qbar / 1e3),
            Box::new(|r| r.qbar / 1e3),
        ),
        (
            "a",
            "a [Re]",
            Box::new(move |s| s.a / re),
            Box::new(move |r| r.a / re),
        ),
        ("e", "e [-]", Box::new(|s| s.e), Box::new(|r| r.e)),
    ];
    for (tag, idx) in [("7_1", 0usize), ("7_3", 5usize)] {
        let (name, h) = &rep.histories[idx];
        for (q, label, fp, ff) in &quantities {
            let file = format!("fig_{tag}_{q}.svg");
            let series = vec![
                Series::new("feedback (7-state)", fb(h, ff.as_ref())),
                Series::new("point mass (reference)", pm(fp.as_ref())).dashed(),
            ];
            mark(line_figure(
                &format!("{name}: {q}, feedback vs point mass"),
                "t [s]",
                label,
                &series,
                None,
            ))
            .write(&dir.join(&file))?;
            out.push(file);
        }
    }
    // Epsilon family near staging (Table 7.4 cases: indices 6, 7, 8).
    for (q, label, _, ff) in quantities
        .iter()
        .filter(|q| ["theta", "q", "beta", "alpha"].contains(&q.0))
    {
        let series: Vec<Series> = [6usize, 7, 8]
            .iter()
            .map(|&i| {
                let (name, h) = &rep.histories[i];
                Series::new(
                    name.trim_start_matches("7.4 "),
                    h.iter()
                        .filter(|r| r.t > 60.0 && r.t < 160.0)
                        .map(|r| (r.t, ff(r)))
                        .collect(),
                )
            })
            .collect();
        let file = format!("fig_7_4_epsilon_{q}.svg");
        mark(line_figure(
            &format!("Epsilon family near staging (alpha constraint on): {q}"),
            "t [s]",
            label,
            &series,
            None,
        ))
        .write(&dir.join(&file))?;
        out.push(file);
    }
    Ok(out)
}
