//! What a campaign is: its spec (spec.rs, with the `[wind]` profile), the registry of the
//! inputs it can disperse (inputs.rs), and how run i's inputs are drawn from (seed, i) alone
//! (sampling.rs, through the normal distribution of normal.rs).

pub mod inputs;
pub mod normal;
mod parse;
pub mod sampling;
pub mod spec;
mod wind;
