//! `ascentmc aero-table`: a vehicle's aerodynamics sampled over a Mach x alpha grid, printed
//! as the `[aerodynamics] model = "table"` block of a vehicle file (docs/vehicle.md). This is
//! how `vehicles/als_tabulated.toml` was made from Appendix A's model
//! (scripts/make_als_tabulated.sh; tests/aero_tables.rs checks it).

use crate::model::{Stage, Vehicle, VehicleDef};
use std::fmt::Write as _;
use std::path::Path;

/// A table's knots along one axis, as `--mach` and `--alpha-deg` take them.
#[derive(Clone, Debug)]
pub struct Knots(pub Vec<f64>);

/// Knots from a list of `start:step:stop` ranges and single values, sorted, each once.
pub fn parse_knots(s: &str) -> Result<Knots, String> {
    let mut v = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let nums: Vec<f64> = part
            .split(':')
            .map(|x| {
                x.trim()
                    .parse::<f64>()
                    .map_err(|_| format!("not a number: '{x}' in '{part}'"))
            })
            .collect::<Result<_, _>>()?;
        if nums.iter().any(|x| !x.is_finite()) {
            return Err(format!("knots must be finite: '{part}'"));
        }
        match nums[..] {
            [x] => v.push(x),
            [a, h, b] if h > 0.0 && b >= a => {
                let n = ((b - a) / h + 1e-9).floor() as usize;
                // Rounded to 1e-9, so that 0:0.05:3 gives 0.15, not 0.15000000000000002.
                v.extend((0..=n).map(|i| ((a + i as f64 * h) * 1e9).round() / 1e9));
            }
            _ => {
                return Err(format!(
                    "'{part}': a value or start:step:stop with step > 0 and stop >= start"
                ))
            }
        }
    }
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * a.abs().max(1.0));
    if v.len() < 2 {
        return Err(format!(
            "'{s}' gives {} knot(s); a table needs at least two",
            v.len()
        ));
    }
    Ok(Knots(v))
}

/// The `[aerodynamics]` block of `vehicle`'s stage `stage` (1-based) sampled at the knots.
pub fn aero_table(
    vehicle: Option<&Path>,
    stage: usize,
    mach: &[f64],
    alpha: &[f64],
    command: &str,
) -> anyhow::Result<String> {
    let def = VehicleDef::from_option(vehicle)?;
    let n = def.stages.len();
    if !(1..=n).contains(&stage) {
        anyhow::bail!(
            "--stage {stage}: the vehicle '{}' has stages 1 to {n}",
            def.name
        );
    }
    let st = Stage::at(stage - 1);
    if mach[0] < 0.0 {
        anyhow::bail!("--mach: Mach knots must be non-negative, got {}", mach[0]);
    }
    let v = Vehicle::of(def);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "[aerodynamics]\n# Sampled from the {} model of vehicle '{}' (stage {stage}) at these knots by\n#   {command}\n# (C_D before the stage's drag_factor); ascentmc interpolates bicubic Hermite (C1), docs/vehicle.md.\nmodel = \"table\"",
        def.aero_model_name(),
        def.name
    );
    let list = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:e}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = writeln!(out, "mach = [{}]", list(mach));
    let _ = writeln!(out, "alpha_deg = [{}]", list(alpha));
    for (k, name) in ["cl", "cd", "cm"].iter().enumerate() {
        let _ = writeln!(out, "{name} = [");
        for &m in mach {
            let row: Vec<f64> = alpha
                .iter()
                .map(|&a| v.coefficients(st, m, a).0[k])
                .collect();
            let _ = writeln!(out, "  [{}],", list(&row));
        }
        let _ = writeln!(out, "]");
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn knots_from_ranges_and_values() {
        let k = parse_knots("0:0.05:0.2, 1.3713, 0.1, 2:1:4").unwrap().0;
        assert_eq!(k, vec![0.0, 0.05, 0.1, 0.15, 0.2, 1.3713, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn bad_knots_are_refused_in_words() {
        for (s, words) in [
            ("0:x:1", "not a number: 'x'"),
            ("0:-1:3", "step > 0"),
            ("3:1:0", "stop >= start"),
            ("1:2", "start:step:stop"),
            ("inf", "finite"),
            ("2", "at least two"),
        ] {
            let e = parse_knots(s).unwrap_err();
            assert!(e.contains(words), "{s}: {e}");
        }
        let e = aero_table(None, 3, &[0.0, 1.0], &[0.0, 1.0], "t").unwrap_err();
        assert!(e.to_string().contains("stages 1 to 2"), "{e}");
        let e = aero_table(None, 1, &[-1.0, 1.0], &[0.0, 1.0], "t").unwrap_err();
        assert!(e.to_string().contains("non-negative"), "{e}");
    }
}
