//! The `[wind]` table of a spec as the profile the runs fly through (model::wind): a table
//! inline or from a CSV file beside the spec, a jet, a gust, each value checked.

use super::spec::{NamedFile, WindSpec};
use std::path::Path;

impl WindSpec {
    /// The profile this `[wind]` describes, its CSV file relative to the folder of `spec_file`;
    /// or the key at fault and why.
    pub fn profile(
        &self,
        spec_file: &str,
    ) -> Result<crate::model::wind::WindProfile, (&'static str, String)> {
        wind_profile(self, CsvSource::BesideSpec(spec_file)).map(|(p, _)| p)
    }
}

/// Where a `[wind]` table's CSV file is read from.
pub(super) enum CsvSource<'a> {
    /// The file beside the spec file named here (its folder is where `file` is looked for).
    BesideSpec(&'a str),
    /// A campaign's own copy (None: the campaign recorded none).
    Recorded(Option<&'a NamedFile>),
}

/// The profile of a `[wind]` table and the CSV file it read, if any; or the key at fault and
/// why.
pub(super) fn wind_profile(
    w: &WindSpec,
    from: CsvSource,
) -> Result<(crate::model::wind::WindProfile, Option<NamedFile>), (&'static str, String)> {
    use crate::model::wind::{WindProfile, MAX_TABLE};
    let d = WindProfile::default();
    let mut read = None;
    let (alt, spd) = match &w.file {
        Some(f) => {
            if !w.altitude_km.is_empty() || !w.speed_mps.is_empty() {
                return Err((
                    "file",
                    "give the table inline or as a file, not both".into(),
                ));
            }
            let (label, text) = match from {
                CsvSource::BesideSpec(spec_file) => {
                    let path = Path::new(spec_file)
                        .parent()
                        .unwrap_or(Path::new("."))
                        .join(f);
                    let label = path.display().to_string();
                    let text = crate::located::read_user_file(&path)
                        .map_err(|e| ("file", format!("{label}: {e}")))?;
                    (label, text)
                }
                CsvSource::Recorded(Some(copy)) => (
                    format!("the campaign's copy of {}", copy.name),
                    copy.text.clone(),
                ),
                CsvSource::Recorded(None) => {
                    return Err(("file", format!("{f}: the campaign recorded no copy of it")))
                }
            };
            let table = parse_wind_csv(&text, &label).map_err(|why| ("file", why))?;
            read = Some(NamedFile {
                name: f.clone(),
                text,
            });
            table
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
    Ok((p, read))
}

/// The wind table of a CSV file's text (`file` names it in errors): lines of
/// `altitude_km,wind_mps` (km above the planet's radius, m/s along track), `#` starting a
/// comment, blank lines skipped, and the first line a header where both its cells are names.
/// Anything else is refused at its file:line:column: another separator, another number of
/// columns, a cell that is not a number, a file with no data, a value that is not finite,
/// altitudes that do not increase, a wind beyond 300 m/s, more than `MAX_TABLE` rows.
pub(crate) fn parse_wind_csv(text: &str, file: &str) -> Result<(Vec<f64>, Vec<f64>), String> {
    use crate::model::wind::MAX_TABLE;
    let (mut alt, mut spd) = (Vec::new(), Vec::new());
    let mut seen_line = false;
    for (n, line) in text.lines().enumerate() {
        let at = |col: usize, why: String| format!("{file}:{}:{col}: {why}", n + 1);
        let body = line.split('#').next().unwrap_or("");
        if body.trim().is_empty() {
            continue;
        }
        let first = !seen_line;
        seen_line = true;
        let cells: Vec<&str> = body.split(',').collect();
        if cells.len() != 2 {
            let hint = if body.contains(';') || body.contains('\t') {
                " (the separator is a comma)"
            } else {
                ""
            };
            return Err(at(
                1,
                format!(
                    "want two comma-separated columns altitude_km,wind_mps, got {} in '{}'{hint}",
                    cells.len(),
                    body.trim()
                ),
            ));
        }
        let nums: Vec<Option<f64>> = cells.iter().map(|c| c.trim().parse().ok()).collect();
        if first && nums.iter().all(Option::is_none) {
            continue; // the header
        }
        let mut row = [0.0; 2];
        let mut col = 1;
        for (k, (c, v)) in cells.iter().zip(&nums).enumerate() {
            let name = ["altitude_km", "wind_mps"][k];
            match v {
                Some(x) if x.is_finite() => row[k] = *x,
                _ => {
                    return Err(at(
                        col,
                        format!("{name}: '{}' is not a finite number", c.trim()),
                    ))
                }
            }
            col += c.len() + 1;
        }
        if let Some(prev) = alt.last() {
            if !(row[0] > *prev) {
                return Err(at(
                    1,
                    format!(
                        "altitude_km: {} km after {prev} km: altitudes must increase",
                        row[0]
                    ),
                ));
            }
        }
        if row[1].abs() > 300.0 {
            return Err(at(
                cells[0].len() + 2,
                format!("wind_mps: {} m/s is beyond 300 m/s", row[1]),
            ));
        }
        alt.push(row[0]);
        spd.push(row[1]);
        if alt.len() > MAX_TABLE {
            return Err(at(1, format!("a wind table has at most {MAX_TABLE} rows")));
        }
    }
    match alt.len() {
        0 => Err(format!(
            "{file}: no data rows (want altitude_km,wind_mps lines, a header allowed)"
        )),
        1 => Err(format!("{file}: one data row; a table has 2..{MAX_TABLE}")),
        _ => Ok((alt, spd)),
    }
}
