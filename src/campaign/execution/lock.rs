//! Exclusive locks on a campaign folder, one per (folder, shard): two processes never write
//! the same chunks, while the shards of one campaign still run side by side. A lock is a file
//! `<out>/.lock-<which>` created exclusively, holding who took it; it is removed when the
//! guard drops. A lock whose holder is gone (its process no longer runs on this host) is
//! taken over, with a message.

use std::io::Write;
use std::path::{Path, PathBuf};

/// A held lock; dropping it releases the lock.
#[derive(Debug)]
pub struct FolderLock {
    path: PathBuf,
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// The lock file name for a shard (or for the whole campaign).
pub(crate) fn lock_name(shard: Option<(usize, usize)>) -> String {
    match shard {
        Some((i, n)) => format!(".lock-shard-{i}-of-{n}"),
        None => ".lock-all".to_string(),
    }
}

fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .or_else(|_| std::env::var("HOSTNAME"))
        .unwrap_or_else(|_| "unknown-host".into())
}

/// Who holds a lock file: "pid P on HOST since T (COMMAND)", and whether it is still alive
/// (same host and the process exists; another host's holder is taken as alive).
fn holder(path: &Path) -> Option<(String, bool)> {
    let text = std::fs::read_to_string(path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
    let pid = v["pid"].as_u64().unwrap_or(0);
    let h = v["host"].as_str().unwrap_or("?").to_string();
    let alive = if h == host() {
        u32::try_from(pid)
            .map(crate::output::process_alive)
            .unwrap_or(false)
    } else {
        true
    };
    let who = format!(
        "pid {pid} on {h} since {} ({})",
        v["since"].as_str().unwrap_or("?"),
        v["command"].as_str().unwrap_or("?")
    );
    Some((who, alive))
}

/// Locks that conflict with `shard`: the whole campaign conflicts with every shard, a shard
/// with the whole campaign and with shards of another count.
fn conflicting(dir: &Path, shard: Option<(usize, usize)>) -> Vec<PathBuf> {
    let mine = lock_name(shard);
    let Ok(rd) = std::fs::read_dir(dir) else {
        return vec![];
    };
    rd.flatten()
        .map(|e| e.path())
        .filter(|p| {
            let n = p
                .file_name()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_default();
            if !n.starts_with(".lock-") || n == mine {
                return false;
            }
            match shard {
                None => true,
                Some((_, count)) => n == ".lock-all" || !n.ends_with(&format!("-of-{count}")),
            }
        })
        .collect()
}

/// Take the lock of `shard` on `dir` (created if needed). `log` hears about stale locks taken
/// over.
pub(crate) fn acquire(
    dir: &Path,
    shard: Option<(usize, usize)>,
    log: &mut dyn FnMut(&str),
) -> Result<FolderLock, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for other in conflicting(dir, shard) {
        if let Some((who, true)) = holder(&other) {
            return Err(format!(
                "{} is in use by another campaign process ({who}; lock {}): wait for it, or choose \
                    another --out",
                dir.display(),
                other.display()
            ));
        }
    }
    let path = dir.join(lock_name(shard));
    let body = serde_json::json!({
        "pid": std::process::id(),
        "host": host(),
        "since": crate::output::rfc3339_utc(std::time::SystemTime::now()),
        "command": std::env::args().collect::<Vec<_>>().join(" "),
    })
    .to_string();
    for _ in 0..2 {
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Ok(mut f) => {
                f.write_all(body.as_bytes())
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                let _ = f.sync_all();
                return Ok(FolderLock { path });
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => match holder(&path) {
                Some((who, true)) => {
                    return Err(format!(
                        "{} ({}) is already being run by {who}: wait for it to finish, or choose \
                            another --out",
                        dir.display(),
                        match shard {
                            Some((i, n)) => format!("shard {i}/{n}"),
                            None => "the whole campaign".into(),
                        }
                    ))
                }
                Some((who, false)) => {
                    log(&format!(
                        "taking over a stale lock {} (held by {who}, no longer running)",
                        path.display()
                    ));
                    let _ = std::fs::remove_file(&path);
                }
                None => {
                    let _ = std::fs::remove_file(&path);
                }
            },
            Err(e) => return Err(format!("{}: {e}", path.display())),
        }
    }
    Err(format!("{}: could not take the lock", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_live_lock_refuses_and_a_stale_one_is_taken_over() {
        let dir = std::env::temp_dir().join(format!("ascentmc-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let a = acquire(&dir, None, &mut |_| {}).expect("first lock");
        let e = acquire(&dir, None, &mut |_| {}).expect_err("second lock");
        assert!(e.contains("already being run by pid"), "{e}");
        // A shard conflicts with the whole campaign.
        let e = acquire(&dir, Some((0, 2)), &mut |_| {}).expect_err("shard while whole");
        assert!(e.contains("in use by another campaign process"), "{e}");
        drop(a);
        // Shards of one count coexist; another count conflicts.
        let s0 = acquire(&dir, Some((0, 2)), &mut |_| {}).expect("shard 0/2");
        let s1 = acquire(&dir, Some((1, 2)), &mut |_| {}).expect("shard 1/2");
        assert!(acquire(&dir, Some((0, 3)), &mut |_| {}).is_err());
        drop((s0, s1));
        // A lock left by a process that is gone is taken over.
        std::fs::write(
            dir.join(".lock-all"),
            serde_json::json!({"pid": u32::MAX, "host": host()}).to_string(),
        )
        .unwrap();
        let mut said = String::new();
        let _c = acquire(&dir, None, &mut |m| said = m.to_string()).expect("stale lock taken over");
        assert!(said.contains("stale"), "{said}");
    }
}
