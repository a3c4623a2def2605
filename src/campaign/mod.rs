//! Dispersion campaigns: specs (dispersions/*.toml), sampling, chunked runs on a Backend,
//! Parquet parts written atomically, resume and shards, and the report at the end.

pub mod analysis;
pub mod compare;
pub mod histories;
pub mod lock;
pub mod manifest;
pub mod normal;
pub mod report;
pub mod report_page;
pub mod runner;
pub mod sampling;
pub mod slurm;
pub mod spec;

pub use runner::{run, CampaignError, CampaignOptions, CampaignOutcome};
pub use spec::{Spec, SpecError};

/// The crate's git revision at build time.
pub(crate) const GIT_REV: &str = env!("ASCENTMC_GIT_REV");

/// A hash of every source that decides the numbers (src/, shaders/, Cargo.toml, Cargo.lock),
/// computed at build time (build.rs): caches and manifests are keyed by it.
pub const BUILD_FINGERPRINT: &str = env!("ASCENTMC_BUILD_FINGERPRINT");
