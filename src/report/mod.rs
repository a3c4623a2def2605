//! Reports: statistics, plots and the report files.

pub mod plot;
pub mod reference;
