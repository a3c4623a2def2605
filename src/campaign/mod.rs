//! Dispersion campaigns: specs (dispersions/*.toml), sampling, chunked runs on a Backend,
//! Parquet parts written atomically, resume and shards, and the report at the end.

pub mod runner;
pub mod sampling;
pub mod spec;

pub use runner::{run, CampaignError, CampaignOptions, CampaignOutcome};
pub use spec::{Spec, SpecError};

/// The crate's git revision at build time.
pub const GIT_REV: &str = env!("ASCENTMC_GIT_REV");
