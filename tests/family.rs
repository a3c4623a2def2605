//! The generated vehicle family (src/family.rs) through the whole chain, as CI flies it: 20
//! vehicles of the family's seed, each sized, solved with its gains, flown nominally and in a
//! 200-run campaign of the baseline's relative dispersions. Every vehicle is either flown or
//! refused with a physical reason, never a bare solver message; the table is printed (the
//! 200-vehicle, 1 000-run figures are docs/validation.md's, from `ascentmc family`).

use ascentmc::commands::family::{fly_one, table};
use ascentmc::family::size;

/// The family's seed (`ascentmc family`'s default).
const SEED: u64 = 20261224;

#[test]
fn twenty_generated_vehicles_fly_or_are_refused_for_a_physical_reason() {
    let root = std::env::temp_dir().join(format!("ascentmc-family-{}", std::process::id()));
    std::fs::remove_dir_all(&root).ok();
    let mut rows = Vec::new();
    for i in 0..20 {
        let g = size(SEED, i);
        let dir = root.join(&g.name);
        let row = fly_one(&g, &dir, 200).unwrap_or_else(|e| panic!("{}: {e:#}", g.name));
        if let Some(why) = &row.refused {
            assert_eq!(
                row.refusal_physical,
                Some(true),
                "{}: refused without a physical reason: {why}",
                g.name
            );
        } else {
            assert!(row.runs == Some(200), "{}: {:?} runs", g.name, row.runs);
        }
        rows.push(row);
    }
    println!("{}", table(&rows));
    std::fs::remove_dir_all(&root).ok();
}
