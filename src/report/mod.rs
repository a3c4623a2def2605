//! Reports: statistics, plots and the report files.

pub mod document;
pub mod drivers;
pub mod figure;
pub mod order_fit;
pub mod order_stats;
pub mod paper_tables;
pub mod plot;
pub mod reference;
pub mod stats;
