//! The reference and schedule cache: a campaign's gain schedules solved once and kept under a
//! key of everything they depend on (the build, the problem, the solver, the schedule's
//! options), shared by every shard and later campaign on the machine.

use super::error::{io, CampaignError};
use crate::guidance::inner::Variant;
use crate::guidance::schedule::Schedule;
use crate::guidance::{build, ScheduleOptions};
use crate::model::VehicleDef;
use crate::ocp::{Problem, Reference, SolveSettings};
use std::path::{Path, PathBuf};

/// FNV-1a 64-bit, for cache keys (stable across builds and platforms).
pub(crate) fn fnv64(data: &[u8]) -> u64 {
    crate::output::fnv64(data)
}

/// The default reference/schedule cache: $ASCENTMC_CACHE_DIR, else $XDG_CACHE_HOME/ascentmc,
/// else ~/.cache/ascentmc, else `<out>/.cache` (never a folder beside `--out`).
pub fn default_cache_dir(out: &Path) -> PathBuf {
    if let Some(d) = std::env::var_os("ASCENTMC_CACHE_DIR").filter(|d| !d.is_empty()) {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_CACHE_HOME").filter(|d| !d.is_empty()) {
        return PathBuf::from(d).join("ascentmc");
    }
    if let Some(h) = std::env::var_os("HOME").filter(|d| !d.is_empty()) {
        return PathBuf::from(h).join(".cache").join("ascentmc");
    }
    out.join(".cache")
}

/// The cache key of a schedule: the build fingerprint (every source that decides the numbers),
/// the vehicle's content hash, the problem, the solver settings and the schedule options.
pub fn schedule_cache_key(
    vehicle: &'static VehicleDef,
    variant: Variant,
    iyy_scale: f64,
) -> (String, String) {
    let opts = ScheduleOptions {
        variant,
        iyy_scale,
        ..ScheduleOptions::default()
    };
    let key_src = serde_json::json!({
        "build_fingerprint": crate::build_info::BUILD_FINGERPRINT,
        "vehicle": vehicle.name, "vehicle_hash": vehicle.hash(),
        "problem": Problem::of(vehicle), "settings": SolveSettings::default(), "schedule": opts,
    })
    .to_string();
    (format!("{:016x}", fnv64(key_src.as_bytes())), key_src)
}

/// The reduced optimum's time histories as a table (t_s, h_km, gamma_deg, theta_deg, q_degps,
/// alpha_deg, beta_deg, m_kg): the eps -> 0 limit an epsilon study's closed loops tend to.
pub(crate) const REDUCED_OPTIMUM: &str = "reduced_optimum.parquet";

fn reduced_optimum_table(r: &Reference) -> crate::output::Table {
    let re = r.problem.vehicle.def.planet.radius;
    let col = |f: &dyn Fn(&crate::ocp::reference::Sample) -> f64| -> Vec<f64> {
        r.samples.iter().map(f).collect()
    };
    let mut t = crate::output::Table::default();
    t.push_f64("t_s", col(&|s| s.t));
    t.push_f64("h_km", col(&|s| (s.r - re) / 1e3));
    t.push_f64("gamma_deg", col(&|s| s.gamma.to_degrees()));
    t.push_f64("theta_deg", col(&|s| s.theta.to_degrees()));
    // The pitch rate of the reduced optimum: theta' (the body's rate in the local frame plus
    // the frame's, V cos(gamma) / r, as the closed loop's q).
    t.push_f64(
        "q_degps",
        col(&|s| (s.rates[3] - s.v * s.gamma.cos() / s.r).to_degrees()),
    );
    t.push_f64("alpha_deg", col(&|s| s.alpha.to_degrees()));
    t.push_f64("beta_deg", col(&|s| s.beta.to_degrees()));
    t.push_f64("m_kg", col(&|s| s.m));
    t
}

/// The reduced optimum cached beside the schedule `key` (None where the cache has no entry).
pub(crate) fn cached_reduced_optimum(cache: &Path, key: &str) -> Option<crate::output::Table> {
    crate::output::Table::read_parquet(&cache.join(key).join(REDUCED_OPTIMUM)).ok()
}

/// A cache entry read back: the schedule and the optimum's m_f, where the entry is whole and
/// of this key.
fn read_entry(dir: &Path, key_src: &str) -> Option<(Schedule, f64)> {
    let s = Schedule::read_parquet(&dir.join("schedule.parquet")).ok()?;
    let m = std::fs::read_to_string(dir.join("reference.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&m).ok()?;
    (v["key_source"].as_str() == Some(key_src)).then_some(())?;
    dir.join(REDUCED_OPTIMUM).is_file().then_some(())?;
    Some((s, v["m_f_kg"].as_f64()?))
}

/// Store a schedule and its reference under `key` (a folder written under a temporary name and
/// renamed into place, so concurrent shards never see half an entry; the first rename wins and
/// the others use it).
fn store(
    cache: &Path,
    (key, key_src): (&str, &str),
    r: &Reference,
    schedule: &Schedule,
) -> Result<(), CampaignError> {
    let dir = cache.join(key);
    std::fs::create_dir_all(cache).map_err(io(cache))?;
    let tmp = crate::output::temp_path(&dir);
    std::fs::create_dir_all(&tmp).map_err(io(&tmp))?;
    let meta =
        serde_json::json!({"m_f_kg": r.last().m, "summary": r.summary(), "key_source": key_src});
    let written = schedule
        .write_parquet(&tmp.join("schedule.parquet"))
        .map_err(CampaignError::from)
        .and_then(|_| {
            reduced_optimum_table(r)
                .write_parquet(&tmp.join(REDUCED_OPTIMUM))
                .map_err(CampaignError::from)
        })
        .and_then(|_| {
            crate::output::write_atomic(
                &tmp.join("reference.json"),
                serde_json::to_string_pretty(&meta)
                    .unwrap_or_default()
                    .as_bytes(),
            )
            .map_err(CampaignError::from)
        });
    if let Err(e) = written {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    if std::fs::rename(&tmp, &dir).is_err() {
        // Another process stored the same entry first (or a damaged one is in the way).
        let _ = std::fs::remove_dir_all(&tmp);
        if read_entry(&dir, key_src).is_none() {
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
    Ok(())
}

/// A guidance failure of `vehicle` as a campaign error naming it `label` and its file.
pub(crate) fn guidance_error(
    label: String,
    vehicle: &VehicleDef,
) -> impl Fn(crate::guidance::GuidanceError) -> CampaignError + Sync {
    let file = vehicle.file.clone();
    move |source| CampaignError::Guidance {
        vehicle: label.clone(),
        file: file.clone(),
        source: Box::new(source),
    }
}

/// The reference of `vehicle` and its gains under `opts`, solved from scratch; a failure
/// through `named`.
pub(crate) fn solve_and_build(
    vehicle: &'static VehicleDef,
    opts: &ScheduleOptions,
    named: &dyn Fn(crate::guidance::GuidanceError) -> CampaignError,
) -> Result<(Reference, crate::guidance::GainBuild), CampaignError> {
    let r = Reference::solve(&Problem::of(vehicle), &SolveSettings::default())
        .map_err(|e| named(crate::guidance::GuidanceError::from(e)))?;
    let g = build(&r, opts).map_err(named)?;
    Ok((r, g))
}

/// Reference and schedule for (variant, gains Iyy scale), from the cache or solved and stored.
pub fn reference_and_schedule(
    cache: &Path,
    vehicle: &'static VehicleDef,
    variant: Variant,
    iyy_scale: f64,
) -> Result<(Schedule, f64, String), CampaignError> {
    Ok(reference_and_schedules(cache, vehicle, variant, &[iyy_scale])?.remove(0))
}

/// Reference and schedules for (variant, each gains Iyy scale): those cached read back, the
/// others from one solve of the reference and its perturbed optima (only the inner gains
/// depend on Iyy, eq. 5.6: guidance::rebuild_for_iyy), rebuilt in parallel and stored.
pub fn reference_and_schedules(
    cache: &Path,
    vehicle: &'static VehicleDef,
    variant: Variant,
    iyy_scales: &[f64],
) -> Result<Vec<(Schedule, f64, String)>, CampaignError> {
    use rayon::prelude::*;
    let keys: Vec<(String, String)> = iyy_scales
        .iter()
        .map(|k| schedule_cache_key(vehicle, variant, *k))
        .collect();
    let cached: Vec<Option<(Schedule, f64)>> = keys
        .iter()
        .map(|(key, src)| read_entry(&cache.join(key), src))
        .collect();
    let Some(first) = cached.iter().position(Option::is_none) else {
        return Ok(cached
            .into_iter()
            .zip(keys)
            .map(|(c, (key, _))| {
                let (s, m) = c.expect("every entry read");
                (s, m, key)
            })
            .collect());
    };
    let named = guidance_error(vehicle.name.clone(), vehicle);
    let opts = ScheduleOptions {
        variant,
        iyy_scale: iyy_scales[first],
        ..ScheduleOptions::default()
    };
    let (r, base) = solve_and_build(vehicle, &opts, &named)?;
    cached
        .into_par_iter()
        .zip(keys)
        .zip(iyy_scales)
        .enumerate()
        .map(|(i, ((c, (key, key_src)), k))| {
            if let Some((s, m)) = c {
                return Ok((s, m, key));
            }
            let g = if i == first {
                base.clone()
            } else {
                crate::guidance::rebuild_for_iyy(&r, &base, *k).map_err(&named)?
            };
            store(cache, (&key, &key_src), &r, &g.schedule)?;
            Ok((g.schedule, r.last().m, key))
        })
        .collect()
}
