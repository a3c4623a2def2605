//! A campaign end to end: flown (`execution`), then, once every run is done, reported
//! (`analysis`). The two parts meet only here, so that execution never reads analysis.

use super::execution::runner::{self, CampaignOptions, CampaignOutcome};
use super::{CampaignError, Spec};
use std::path::Path;

/// Run the campaign of the spec file `spec_path`, and report it when complete.
pub fn run(spec_path: &Path, opts: &CampaignOptions) -> Result<CampaignOutcome, CampaignError> {
    reported(runner::run(spec_path, opts)?, opts)
}

/// Run the campaign of spec text that was not read from a file (the Python package's TOML
/// strings and dicts), and report it when complete (`runner::run_text`).
pub fn run_text(
    text: &str,
    origin: &Path,
    opts: &CampaignOptions,
) -> Result<CampaignOutcome, CampaignError> {
    reported(runner::run_text(text, origin, opts)?, opts)
}

/// Run the campaign of a parsed spec, and report it when complete (`runner::run_spec`).
pub fn run_spec(
    spec: Spec,
    spec_path: &Path,
    opts: &CampaignOptions,
) -> Result<CampaignOutcome, CampaignError> {
    reported(runner::run_spec(spec, spec_path, opts)?, opts)
}

/// The report of a complete campaign (unless `skip_report`); a report that fails leaves the
/// runs where they are, and says how to make it again.
fn reported(o: CampaignOutcome, opts: &CampaignOptions) -> Result<CampaignOutcome, CampaignError> {
    if o.complete && !opts.skip_report {
        super::analysis::report::write_report(&o.out, false).map_err(|e| {
            CampaignError::Report(format!(
                "{e}\nevery run is done and safe in its part under {}: make the report again \
                with `ascentmc report {}` once the cause is fixed",
                o.out.display(),
                super::execution::slurm::shell_quote(&o.out.display().to_string())
            ))
        })?;
    }
    Ok(o)
}
