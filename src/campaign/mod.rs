//! Dispersion campaigns, in three parts that the folders name:
//!
//! - `definition`: what a campaign is: its spec (dispersions/*.toml) and its inputs (one
//!   registry of every dispersed parameter), and how each run's inputs are drawn from (seed,
//!   run) alone;
//! - `execution`: flying it: the reference and schedule cache, chunked runs on a Backend,
//!   Parquet parts written atomically, the manifest and part records, locks, resume, shards
//!   and Slurm arrays, and what is recorded beside the parts for the report;
//! - `analysis`: reading it back: the statistics and verdicts of a folder, its report page,
//!   and the comparison of two campaigns.
//!
//! Each part reads only those before it (definition, then execution, then analysis);
//! `flow` runs a campaign and then reports it.

pub mod analysis;
pub mod definition;
pub mod execution;
pub mod flow;

pub use definition::spec::{Spec, SpecError};
pub use execution::error::CampaignError;
pub use execution::progress::Watch;
pub use execution::runner::{CampaignOptions, CampaignOutcome};
pub use flow::{run, run_spec, run_text};
