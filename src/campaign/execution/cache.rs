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

/// Reference and schedule for (variant, gains Iyy scale), from the cache or solved and stored.
/// A cache entry is a folder written under a temporary name and renamed into place, so
/// concurrent shards never see half an entry; the first rename wins and the others use it.
pub fn reference_and_schedule(
    cache: &Path,
    vehicle: &'static VehicleDef,
    variant: Variant,
    iyy_scale: f64,
) -> Result<(Schedule, f64, String), CampaignError> {
    let problem = Problem::of(vehicle);
    let settings = SolveSettings::default();
    let opts = ScheduleOptions {
        variant,
        iyy_scale,
        ..ScheduleOptions::default()
    };
    let (key, key_src) = schedule_cache_key(vehicle, variant, iyy_scale);
    let dir = cache.join(&key);
    let read = |dir: &Path| -> Option<(Schedule, f64)> {
        let s = Schedule::read_parquet(&dir.join("schedule.parquet")).ok()?;
        let m = std::fs::read_to_string(dir.join("reference.json")).ok()?;
        let v: serde_json::Value = serde_json::from_str(&m).ok()?;
        (v["key_source"].as_str() == Some(key_src.as_str())).then_some(())?;
        Some((s, v["m_f_kg"].as_f64()?))
    };
    if let Some((s, mf)) = read(&dir) {
        return Ok((s, mf, key));
    }
    let named = |source| CampaignError::Guidance {
        vehicle: vehicle.name.clone(),
        file: vehicle.file.clone(),
        source: Box::new(source),
    };
    let r = Reference::solve(&problem, &settings)
        .map_err(|e| named(crate::guidance::GuidanceError::from(e)))?;
    let g = build(&r, &opts).map_err(named)?;
    std::fs::create_dir_all(cache).map_err(io(cache))?;
    let tmp = crate::output::temp_path(&dir);
    std::fs::create_dir_all(&tmp).map_err(io(&tmp))?;
    let meta =
        serde_json::json!({"m_f_kg": r.last().m, "summary": r.summary(), "key_source": key_src});
    let written = g
        .schedule
        .write_parquet(&tmp.join("schedule.parquet"))
        .map_err(CampaignError::from)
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
        if read(&dir).is_none() {
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
    Ok((g.schedule, r.last().m, key))
}
