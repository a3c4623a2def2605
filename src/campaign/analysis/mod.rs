//! Reading a campaign back: the numbers of its report (statistics.rs: verdicts by order
//! statistics, quantiles and margins, drivers), the report page (page.rs), writing the report
//! of a folder or a sweep (report.rs), an epsilon study's (study.rs), and two campaigns side
//! by side (compare.rs).

pub mod compare;
pub mod page;
pub mod report;
pub mod statistics;
pub mod study;
