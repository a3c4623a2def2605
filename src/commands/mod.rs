//! The command-line commands:
//! each module does one command's work and its printing; the binary (src/main.rs) only parses
//! the arguments and dispatches here.

pub mod aero_table;
pub mod bench;
pub mod campaign;
pub mod paper;
pub mod reference;
pub mod simulate;
pub mod status;
pub mod submit;
