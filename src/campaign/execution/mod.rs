//! Flying a campaign: the runner (chunks on a Backend, parts written atomically, resume,
//! shards), the manifest and the part records it verifies, the locks that keep two writers
//! apart, Slurm arrays, and what is recorded beside the parts for the report (histories, an
//! epsilon study's collapse check).

pub mod cache;
pub mod collapse;
pub mod error;
pub mod histories;
pub mod lock;
pub mod manifest;
pub mod parts;
pub mod progress;
pub mod rerun;
pub mod runner;
pub mod slurm;
