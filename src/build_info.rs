//! What build made the numbers: written into every output's provenance, and the key of every
//! cache and manifest.

/// The crate's git revision at build time.
pub const GIT_REV: &str = env!("ASCENTMC_GIT_REV");

/// A hash of every source that decides the numbers (src/, shaders/, Cargo.toml, Cargo.lock),
/// computed at build time (build.rs): caches and manifests are keyed by it.
pub const BUILD_FINGERPRINT: &str = env!("ASCENTMC_BUILD_FINGERPRINT");

/// The engine's version (its Cargo package's).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
