//! The `[wind]` table of a spec as the profile the runs fly through (model::wind): a table
//! inline or from a CSV file beside the spec, a jet, a gust, each value checked.

use super::spec::WindSpec;
use std::path::Path;

/// The profile of a `[wind]` table: the field at fault and why on error.
impl WindSpec {
    /// The profile this `[wind]` describes, its CSV file relative to the folder of `spec_file`;
    /// or the key at fault and why.
    pub fn profile(
        &self,
        spec_file: &str,
    ) -> Result<crate::model::wind::WindProfile, (&'static str, String)> {
        wind_profile(self, spec_file)
    }
}

pub(super) fn wind_profile(
    w: &WindSpec,
    spec_file: &str,
) -> Result<crate::model::wind::WindProfile, (&'static str, String)> {
    use crate::model::wind::{WindProfile, MAX_TABLE};
    let d = WindProfile::default();
    let (alt, spd) = match &w.file {
        Some(f) => {
            if !w.altitude_km.is_empty() || !w.speed_mps.is_empty() {
                return Err((
                    "file",
                    "give the table inline or as a file, not both".into(),
                ));
            }
            let path = Path::new(spec_file)
                .parent()
                .unwrap_or(Path::new("."))
                .join(f);
            let text = std::fs::read_to_string(&path)
                .map_err(|e| ("file", format!("{}: {e}", path.display())))?;
            let (mut a, mut s) = (Vec::new(), Vec::new());
            for (n, line) in text.lines().enumerate() {
                let l = line.split('#').next().unwrap_or("").trim();
                if l.is_empty() {
                    continue;
                }
                let cells: Vec<&str> = l.split(',').map(str::trim).collect();
                let nums: Option<Vec<f64>> = cells.iter().map(|c| c.parse().ok()).collect();
                match nums {
                    Some(v) if v.len() == 2 => {
                        a.push(v[0]);
                        s.push(v[1]);
                    }
                    _ if a.is_empty() => {} // a header
                    _ => {
                        return Err((
                            "file",
                            format!(
                                "{}:{}: want altitude_km,wind_mps, got '{l}'",
                                path.display(),
                                n + 1
                            ),
                        ))
                    }
                }
            }
            (a, s)
        }
        None => (w.altitude_km.clone(), w.speed_mps.clone()),
    };
    if alt.len() != spd.len() {
        return Err((
            "speed_mps",
            format!("{} altitudes but {} speeds", alt.len(), spd.len()),
        ));
    }
    if alt.len() > MAX_TABLE || alt.len() == 1 {
        return Err((
            "altitude_km",
            format!("a table has 2..{MAX_TABLE} points, got {}", alt.len()),
        ));
    }
    if alt.windows(2).any(|p| !(p[0] < p[1])) || alt.iter().chain(&spd).any(|x| !x.is_finite()) {
        return Err((
            "altitude_km",
            "altitudes must increase and every value be finite".into(),
        ));
    }
    if spd.iter().any(|x| x.abs() > 300.0) {
        return Err(("speed_mps", "winds beyond 300 m/s".into()));
    }
    let mut p = WindProfile {
        table_len: alt.len(),
        jet_peak_mps: w.jet_peak_mps,
        jet_alt_km: w.jet_alt_km.unwrap_or(d.jet_alt_km),
        jet_fwhm_km: w.jet_fwhm_km.unwrap_or(d.jet_fwhm_km),
        gust_amplitude_mps: w.gust_amplitude_mps,
        gust_alt_km: w.gust_alt_km.unwrap_or(d.gust_alt_km),
        gust_thickness_km: w.gust_thickness_km.unwrap_or(d.gust_thickness_km),
        ..d
    };
    p.table_alt_km[..alt.len()].copy_from_slice(&alt);
    p.table_mps[..spd.len()].copy_from_slice(&spd);
    for (key, x, lo, hi) in [
        ("jet_peak_mps", p.jet_peak_mps, -300.0, 300.0),
        ("jet_alt_km", p.jet_alt_km, 0.0, 100.0),
        ("jet_fwhm_km", p.jet_fwhm_km, 0.1, 100.0),
        ("gust_amplitude_mps", p.gust_amplitude_mps, -200.0, 200.0),
        ("gust_alt_km", p.gust_alt_km, 0.0, 150.0),
        ("gust_thickness_km", p.gust_thickness_km, 0.01, 50.0),
    ] {
        if !(lo..=hi).contains(&x) {
            return Err((key, format!("{x} is outside [{lo}, {hi}]")));
        }
    }
    Ok(p)
}
