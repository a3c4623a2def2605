//! The GPU side: a headless wgpu context, the WGSL prelude generated from the Rust model's
//! constants, and the kernels.

pub mod context;
pub mod model_points;
pub mod prelude;

pub use context::{GpuContext, GpuError};
