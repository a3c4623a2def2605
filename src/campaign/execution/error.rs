//! What can stop a campaign: a bad spec or option, the backend, the reference and gains, an
//! output or a file, the report.

use crate::backend;
use crate::campaign::definition::spec::SpecError;
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    #[error("{0}")]
    Spec(#[from] SpecError),
    #[error("{0}")]
    Usage(String),
    #[error("{0}")]
    Backend(#[from] backend::BackendError),
    /// The reference or the gains of the campaign's vehicle could not be built.
    #[error("solving the reference trajectory and gains of {vehicle} ({file}): {source}")]
    Guidance {
        vehicle: String,
        file: String,
        source: Box<crate::guidance::GuidanceError>,
    },
    #[error("output: {0}")]
    Output(#[from] crate::output::OutputError),
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("report: {0}")]
    Report(String),
}

pub(super) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CampaignError + '_ {
    move |source| CampaignError::Io {
        path: path.display().to_string(),
        source,
    }
}
