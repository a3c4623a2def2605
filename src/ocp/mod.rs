//! The reduced (eps = 0) minimum-fuel ascent, solved by the indirect method: multiple
//! shooting on the necessary conditions of paper ch. 3.

pub mod feasibility;
pub mod guess;
pub mod hamiltonian;
pub mod hand_over;
pub mod newton;
pub mod problem;
pub mod reference;
pub mod reintegration;
pub mod samples;
pub mod shooting;
pub mod start;
pub mod summary;

pub use problem::{Problem, Start};
pub use reference::Reference;
pub use start::SolveSettings;
pub use summary::ReferenceSummary;
