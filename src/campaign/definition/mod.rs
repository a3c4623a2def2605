//! What a campaign is: its spec (spec.rs, with the `[wind]` profile), the registry of the
//! inputs it can disperse (inputs.rs), and how run i's inputs are drawn from (seed, i) alone
//! (sampling.rs, through the normal distribution of normal.rs).

pub mod inputs;
pub mod normal;
mod parse;
pub mod sampling;
pub mod spec;
mod wind;

/// A campaign's vehicle with its hand-over flight-path angle chosen where its file asks the
/// optimum for it (`ocp::hand_over`); the refusal names the vehicle.
pub fn chosen_vehicle(
    def: &'static crate::model::VehicleDef,
) -> Result<&'static crate::model::VehicleDef, String> {
    crate::ocp::hand_over::choose(def).map_err(|e| {
        format!(
            "choosing the hand-over flight-path angle of {} ({}): {e}",
            def.name, def.file
        )
    })
}
