//! The command-line commands:
//! each module does one command's work and its printing; the binary (src/main.rs) only parses
//! the arguments and dispatches here.

pub mod aero_table;
pub mod bench;
pub mod campaign;
pub mod family;
pub mod fuzz;
pub mod paper;
pub mod reference;
pub mod rerun;
pub mod simulate;
pub mod status;
pub mod submit;
pub mod values;

/// `--vehicle FILE` as the commands take it (the paper's vehicle without one), with its
/// hand-over flight-path angle chosen where the file asks the optimum for it.
pub fn vehicle(
    path: Option<&std::path::Path>,
) -> anyhow::Result<&'static crate::model::VehicleDef> {
    let def = crate::model::VehicleDef::from_option(path)?;
    crate::ocp::hand_over::choose_named(def).map_err(anyhow::Error::msg)
}

/// The error and its causes, each said once ("a: b: c"; a cause whose text its parent already
/// holds is not repeated).
pub fn error_chain(e: &anyhow::Error) -> String {
    let mut parts: Vec<String> = Vec::new();
    for c in e.chain() {
        let s = c.to_string();
        if parts.last().map(|p| p.contains(&s)).unwrap_or(false) {
            continue;
        }
        parts.push(s);
    }
    parts.join(": ")
}
