//! Reports: statistics, plots and the report files.

pub mod paper_tables;
pub mod plot;
pub mod reference;
pub mod stats;
