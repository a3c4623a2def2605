//! How one input is answered, as the commands answer it: the file written to disk and read by
//! the loader every command uses; an accepted vehicle solved (reference, gains) and flown
//! nominally; an accepted spec's first runs drawn and flown; an accepted wind table flown
//! through. And the check that an accepted input was not silently ignored: a file whose one
//! change is a number must read as different numbers.

use super::mutate::Op;
use crate::campaign::Spec;
use crate::model::VehicleDef;
use std::path::{Path, PathBuf};

/// The kind of file an input is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    Vehicle,
    Spec,
    Wind,
}

/// A file the mutator starts from: a shipped vehicle or spec, or a wind table.
pub struct Base {
    pub kind: Kind,
    /// Its name in the repository (vehicles/als.toml).
    pub name: &'static str,
    pub text: &'static str,
}

/// The shipped vehicles, written into the workspace so that the specs find them.
pub const VEHICLES: &[(&str, &str)] = &[
    ("als.toml", include_str!("../../vehicles/als.toml")),
    (
        "als_tabulated.toml",
        include_str!("../../vehicles/als_tabulated.toml"),
    ),
    (
        "small_two_stage.toml",
        include_str!("../../vehicles/small_two_stage.toml"),
    ),
    (
        "medium_two_stage.toml",
        include_str!("../../vehicles/medium_two_stage.toml"),
    ),
    (
        "three_stage.toml",
        include_str!("../../vehicles/three_stage.toml"),
    ),
    (
        "upper_stage.toml",
        include_str!("../../vehicles/upper_stage.toml"),
    ),
];

/// The shipped specs the mutator starts from.
const SPECS: &[(&str, &str)] = &[
    (
        "dispersions/baseline.toml",
        include_str!("../../dispersions/baseline.toml"),
    ),
    (
        "dispersions/winds.toml",
        include_str!("../../dispersions/winds.toml"),
    ),
    (
        "dispersions/eps_sweep.toml",
        include_str!("../../dispersions/eps_sweep.toml"),
    ),
    (
        "dispersions/small_two_stage.toml",
        include_str!("../../dispersions/small_two_stage.toml"),
    ),
    (
        "dispersions/upper_stage.toml",
        include_str!("../../dispersions/upper_stage.toml"),
    ),
];

/// A wind table of the format docs/campaigns.md states: a comment, a header, rows.
pub const WIND_CSV: &str = "# along-track wind, positive toward the flight\n\
altitude_km,wind_mps\n0,0\n4,8.5\n8,-21\n11.5,-38.25\n14,-30\n20,-9\n30,-2\n45,0\n";

/// The spec a wind table is flown in (`[wind] file`).
const WIND_SPEC: &str = "name = \"fuzz_wind\"\nruns = 2\nalpha_constraint = true\n\
[dispersions]\nwind_scale = { dist = \"uniform\", lo = -1.0, hi = 1.0 }\n\
[wind]\nfile = \"w.csv\"\n";

/// Every base file.
pub fn bases() -> Vec<Base> {
    let mut v: Vec<Base> = VEHICLES
        .iter()
        .map(|(n, t)| Base {
            kind: Kind::Vehicle,
            name: n,
            text: t,
        })
        .collect();
    v.extend(SPECS.iter().map(|(n, t)| Base {
        kind: Kind::Spec,
        name: n,
        text: t,
    }));
    v.push(Base {
        kind: Kind::Wind,
        name: "wind.csv",
        text: WIND_CSV,
    });
    v
}

/// What became of an input.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// Refused where it was read, with the message a user sees.
    Refused(String),
    /// Read; what the chain then did with it (solved and flown, or refused by a later stage).
    Accepted { fingerprint: String, chain: String },
}

/// A folder of one worker: `vehicles/` holding the shipped vehicles, `dispersions/` where a
/// spec input is written (so `vehicle = "../vehicles/..."` resolves), and a schedule cache.
pub struct Workspace {
    pub root: PathBuf,
    /// The wall-clock guard of the reference, and of the gains' re-solves together \[s\].
    pub solve_limit_s: f64,
}

impl Workspace {
    /// A workspace at `root` whose solves stop after `solve_limit_s` each.
    pub fn new(root: PathBuf, solve_limit_s: f64) -> std::io::Result<Workspace> {
        std::fs::create_dir_all(root.join("vehicles"))?;
        std::fs::create_dir_all(root.join("dispersions"))?;
        for (n, t) in VEHICLES {
            std::fs::write(root.join("vehicles").join(n), t)?;
        }
        Ok(Workspace {
            root,
            solve_limit_s,
        })
    }

    fn cache(&self) -> PathBuf {
        self.root.join("cache")
    }
}

/// Answer `bytes` as a file of `kind`.
pub fn answer(ws: &Workspace, kind: Kind, bytes: &[u8]) -> Verdict {
    match kind {
        Kind::Vehicle => answer_vehicle(ws, bytes),
        Kind::Spec => answer_spec(ws, bytes, "spec.toml"),
        Kind::Wind => answer_wind(ws, bytes),
    }
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), String> {
    std::fs::write(path, bytes).map_err(|e| format!("workspace: {}: {e}", path.display()))
}

/// A vehicle file: read, then (where its numbers are new) the reference, the gains and the
/// nominal closed loop.
fn answer_vehicle(ws: &Workspace, bytes: &[u8]) -> Verdict {
    let path = ws.root.join("vehicle.toml");
    if let Err(e) = write(&path, bytes) {
        return Verdict::Refused(e);
    }
    match VehicleDef::load(&path) {
        Err(e) => Verdict::Refused(e.to_string()),
        Ok(def) => Verdict::Accepted {
            fingerprint: def.hash(),
            chain: solved(def, ws.solve_limit_s),
        },
    }
}

/// What the chain says of a vehicle: refused (the first stage that refused it, and why) or
/// flown (the nominal closed loop's status). Each vehicle is solved once per process.
fn solved(def: &'static VehicleDef, limit_s: f64) -> String {
    use std::collections::HashMap;
    use std::sync::Mutex;
    static DONE: Mutex<Option<HashMap<String, String>>> = Mutex::new(None);
    let key = def.hash();
    if let Some(s) = DONE
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .get_or_insert_with(HashMap::new)
        .get(&key)
    {
        return s.clone();
    }
    let settings = crate::ocp::SolveSettings {
        time_limit_s: limit_s,
        ..Default::default()
    };
    let flown = |def: &'static VehicleDef| match crate::ocp::Reference::solve(
        &crate::ocp::Problem::of(def),
        &settings,
    ) {
        Err(e) => format!("reference refused: {e}"),
        Ok(r) => match crate::guidance::build(&r, &crate::guidance::ScheduleOptions::default()) {
            Err(e) => format!("gains refused: {e}"),
            Ok(b) => {
                let p = crate::sim::RunParams::nominal(def);
                let res = crate::sim::fly(
                    &b.schedule,
                    &crate::model::Vehicle::of(def),
                    &p,
                    &crate::sim::SimSettings::default(),
                    None,
                );
                format!("flown: {}", res.status.name())
            }
        },
    };
    let out = match crate::ocp::hand_over::choose_with(def, &settings) {
        Ok(def) => flown(def),
        Err(e) => format!("hand-over flight-path angle refused: {e}"),
    };
    DONE.lock()
        .unwrap_or_else(|e| e.into_inner())
        .get_or_insert_with(HashMap::new)
        .insert(key, out.clone());
    out
}

/// A spec file (written as `dispersions/NAME`): read, then its first runs drawn and flown.
fn answer_spec(ws: &Workspace, bytes: &[u8], name: &str) -> Verdict {
    answer_spec_read(ws, bytes, name).0
}

/// `answer_spec`, with the spec read where it was accepted.
fn answer_spec_read(ws: &Workspace, bytes: &[u8], name: &str) -> (Verdict, Option<Spec>) {
    let path = ws.root.join("dispersions").join(name);
    if let Err(e) = write(&path, bytes) {
        return (Verdict::Refused(e), None);
    }
    match Spec::load(&path) {
        Err(e) => (Verdict::Refused(e.to_string()), None),
        Ok(spec) => (
            Verdict::Accepted {
                fingerprint: spec_fingerprint(&spec),
                chain: flown(ws, &spec),
            },
            Some(spec),
        ),
    }
}

/// The spec's effective values: what it reads as, less its text.
fn spec_fingerprint(spec: &Spec) -> String {
    format!(
        "{} {}",
        serde_json::to_string(spec).unwrap_or_default(),
        spec.vehicle.hash()
    )
}

/// The first two runs of `spec` drawn and flown on the scalar path.
fn flown(ws: &Workspace, spec: &Spec) -> String {
    let (schedule, _, _) = match crate::campaign::execution::cache::reference_and_schedule(
        &ws.cache(),
        spec.vehicle,
        spec.variant,
        1.0,
    ) {
        Ok(s) => s,
        Err(e) => return format!("schedule refused: {e}"),
    };
    let nominal = crate::model::Vehicle::of(spec.vehicle);
    let settings = spec.sim_settings();
    let statuses: Vec<&str> = (0..spec.runs.min(2))
        .map(|i| {
            let (_, p) = crate::campaign::definition::sampling::run(spec, i);
            crate::sim::fly(&schedule, &nominal, &p, &settings, None)
                .status
                .name()
        })
        .collect();
    format!("flown: {}", statuses.join(", "))
}

/// A wind table: written as the CSV a spec's `[wind] file` names, the spec read, a run flown.
fn answer_wind(ws: &Workspace, bytes: &[u8]) -> Verdict {
    if let Err(e) = write(&ws.root.join("dispersions").join("w.csv"), bytes) {
        return Verdict::Refused(e);
    }
    match answer_spec_read(ws, WIND_SPEC.as_bytes(), "wind_spec.toml") {
        (Verdict::Accepted { chain, .. }, Some(spec)) => {
            let w = &spec.wind;
            let rows = data_rows(bytes);
            let table = serde_json::to_string(&(
                &w.table_alt_km[..w.table_len],
                &w.table_mps[..w.table_len],
            ))
            .unwrap_or_default();
            // Every data row the file holds is in the table: a row skipped is an input ignored.
            let chain = if rows != Some(w.table_len) {
                format!(
                    "{chain}; IGNORED ROWS: the file has {rows:?} data rows, the table {}",
                    w.table_len
                )
            } else {
                chain
            };
            Verdict::Accepted {
                fingerprint: table,
                chain,
            }
        }
        (refused, _) => refused,
    }
}

/// The data rows of a wind CSV by a reading of its own: lines that are not blank once a `#`
/// comment is cut, less a first such line whose cells are all words (a header). None where the
/// text is not UTF-8.
fn data_rows(bytes: &[u8]) -> Option<usize> {
    let text = std::str::from_utf8(bytes).ok()?;
    let lines: Vec<&str> = text
        .lines()
        .map(|l| l.split('#').next().unwrap_or(""))
        .filter(|l| !l.trim().is_empty())
        .collect();
    let header = lines
        .first()
        .is_some_and(|l| l.split(',').all(|c| c.trim().parse::<f64>().is_err()));
    Some(lines.len() - header as usize)
}

/// The value a number token reads as (TOML and CSV spellings: `_` separators, `nan`, `inf`).
fn value(token: &str) -> Option<f64> {
    token.replace('_', "").trim_start_matches('+').parse().ok()
}

/// Whether an accepted input whose one change is a number reads as the original does: the
/// number was ignored. `original` is the base file's fingerprint.
pub fn ignored(ops: &[Op], verdict: &Verdict, original: Option<&str>) -> bool {
    let Verdict::Accepted { fingerprint, chain } = verdict else {
        return false;
    };
    if chain.contains("IGNORED") {
        return true;
    }
    match (ops, original) {
        ([Op::Number { from, to, .. }], Some(orig)) => {
            let (a, b) = (value(from), value(to));
            let changed = match (a, b) {
                (Some(a), Some(b)) => !(a == b),
                _ => true,
            };
            changed && fingerprint == orig
        }
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rows_of_a_wind_table_are_counted_by_their_own_reading() {
        assert_eq!(data_rows(WIND_CSV.as_bytes()), Some(8));
        assert_eq!(data_rows(b"0,0\n\n# c\n1,2\n"), Some(2));
        assert_eq!(data_rows(b"\xff"), None);
    }

    #[test]
    fn a_number_changed_but_read_the_same_is_ignored() {
        let op = [Op::Number {
            at: 0,
            from: "1.0".into(),
            to: "2.0".into(),
        }];
        let same = Verdict::Accepted {
            fingerprint: "f".into(),
            chain: String::new(),
        };
        assert!(ignored(&op, &same, Some("f")));
        assert!(!ignored(&op, &same, Some("g")));
        let equal = [Op::Number {
            at: 0,
            from: "1".into(),
            to: "1.0".into(),
        }];
        assert!(!ignored(&equal, &same, Some("f")));
        assert!(!ignored(&op, &Verdict::Refused("no".into()), Some("f")));
    }
}
