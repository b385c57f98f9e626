//! Results written under a temporary name beside their place and renamed there when complete
//! (model folders, the protocol's records, the bench's cached models), so that a reader never
//! sees half of one.
//!
//! A writer that is killed cannot remove its temporary; so each one holds an advisory lock
//! (`flock`) on it for as long as it lives, and every new writer first removes the temporaries
//! beside its target whose lock is free: their writers are gone. Process ids cannot tell that,
//! since commands in other containers may share a cache and reuse ids. On a file system
//! without locks the temporaries are written unlocked, and no writer removes them.

use std::fs::{File, TryLockError};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{IntentError, Result};

/// What marks a temporary: `<target name>.partial-<writer>`.
const MARK: &str = ".partial-";
/// What marks a temporary being made, before it is locked and renamed to [`MARK`]'s name.
const CLAIMING: &str = ".claiming-";

/// Whether `path` is a temporary (finished or not, live or abandoned) rather than a result:
/// what a listing of results skips.
#[must_use]
pub fn is_temporary(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.contains(MARK) || n.contains(CLAIMING))
}

/// A temporary folder or file beside a target, locked by this process until dropped. Dropping
/// it removes whatever is still at its path (nothing, once it has been renamed into place).
#[derive(Debug)]
pub struct Partial {
    path: PathBuf,
    // Held for the lock; released after `drop` has removed the path.
    _lock: File,
}

/// What a temporary is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Folder,
    File,
}

impl Partial {
    /// A new empty temporary folder beside `target`, after removing the abandoned ones there.
    pub fn folder(target: &Path) -> Result<Self> {
        Self::claim(target, Kind::Folder)
    }

    /// A new empty temporary file beside `target`, after removing the abandoned ones there.
    /// Write it by path (the lock is on the file, not on one handle).
    pub fn file(target: &Path) -> Result<Self> {
        Self::claim(target, Kind::File)
    }

    /// Where to write.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn claim(target: &Path, kind: Kind) -> Result<Self> {
        let io = |path: &Path| {
            let path = path.to_owned();
            move |source| IntentError::Io { path, source }
        };
        let (parent, name) = split(target)?;
        std::fs::create_dir_all(parent).map_err(io(parent))?;
        remove_abandoned(target)?;
        let writer = writer_id();
        // Made and locked under another name first, so that no writer ever sees an unlocked
        // temporary of a live one.
        let claiming = parent.join(format!("{name}{CLAIMING}{writer}"));
        match kind {
            Kind::Folder => std::fs::create_dir(&claiming).map_err(io(&claiming))?,
            Kind::File => drop(File::create_new(&claiming).map_err(io(&claiming))?),
        }
        let lock = File::open(&claiming).map_err(io(&claiming))?;
        match lock.try_lock() {
            // A file system without locks: write unlocked. Other writers cannot lock it
            // either, so they leave it alone, as before locks were taken.
            Ok(()) | Err(TryLockError::Error(_)) => {}
            Err(TryLockError::WouldBlock) => {
                return Err(IntentError::Io {
                    path: claiming,
                    source: std::io::Error::other("a new temporary is locked by another process"),
                });
            }
        }
        let path = parent.join(format!("{name}{MARK}{writer}"));
        std::fs::rename(&claiming, &path).map_err(io(&path))?;
        Ok(Self { path, _lock: lock })
    }
}

impl Drop for Partial {
    fn drop(&mut self) {
        // Nothing is left to remove once the temporary has been renamed into place.
        let _ = remove(&self.path);
    }
}

/// Removes the temporaries beside `target` whose writers are gone (their lock is free) and
/// returns how many. Temporaries of live writers, and every other entry, are left alone.
pub fn remove_abandoned(target: &Path) -> Result<usize> {
    let (parent, name) = split(target)?;
    let entries = match std::fs::read_dir(parent) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
        Err(source) => {
            return Err(IntentError::Io {
                path: parent.to_owned(),
                source,
            });
        }
    };
    let prefix = format!("{name}{MARK}");
    let mut removed = 0;
    for entry in entries.filter_map(std::result::Result::ok) {
        let is_temporary = entry
            .file_name()
            .to_str()
            .and_then(|n| n.strip_prefix(&prefix))
            .is_some_and(|writer| !writer.is_empty() && !writer.contains(['/', '.']));
        if !is_temporary {
            continue;
        }
        let path = entry.path();
        // A lock taken here is released when `handle` drops, after the removal.
        let Ok(handle) = File::open(&path) else {
            continue;
        };
        if handle.try_lock().is_ok() && remove(&path).is_ok() {
            removed += 1;
        }
    }
    Ok(removed)
}

/// The folder a target is in and its name.
fn split(target: &Path) -> Result<(&Path, &str)> {
    let invalid = || IntentError::InvalidArgument {
        what: "temporary beside",
        reason: format!("{} has no folder or no UTF-8 name", target.display()),
    };
    let name = target
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(invalid)?;
    let parent = target
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    Ok((parent, name))
}

/// This writer's part of a temporary's name: the process id, the clock and a counter, so that
/// two writers never share one, within a process or across containers.
fn writer_id() -> String {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    format!(
        "{}-{nanos}-{}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    )
}

fn remove(path: &Path) -> std::io::Result<()> {
    if path.is_dir() {
        std::fs::remove_dir_all(path)
    } else {
        std::fs::remove_file(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("hri-intent-partial-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn abandoned_temporaries_go_and_live_ones_stay() {
        let dir = scratch("abandoned");
        let target = dir.join("model");
        // A killed writer's folder and file (no lock held), named as older builds named them
        // and as this one does.
        let kill_a_writer = |name: &str| {
            let path = dir.join(name);
            std::fs::create_dir_all(path.join("rows")).unwrap();
            std::fs::write(path.join("rows/a.jsonl"), "{}").unwrap();
            path
        };
        let dead_folder = kill_a_writer("model.partial-4242");
        let dead_file = dir.join("model.partial-99-1-0");
        std::fs::write(&dead_file, "x").unwrap();
        // Entries that are not this target's temporaries.
        let other = dir.join("other.partial-7");
        std::fs::create_dir(&other).unwrap();
        let lookalike = dir.join("model.partial-1.lock");
        std::fs::write(&lookalike, "").unwrap();

        let live = Partial::folder(&target).unwrap();
        assert!(!dead_folder.exists(), "a dead writer's folder stays");
        assert!(!dead_file.exists(), "a dead writer's file stays");
        assert!(other.is_dir() && lookalike.is_file());
        std::fs::write(live.path().join("w"), "1").unwrap();

        // A second writer removes what died since, and leaves the live writer's folder.
        let died_since = kill_a_writer("model.partial-17-5-3");
        let second = Partial::folder(&target).unwrap();
        assert!(!died_since.exists(), "a dead writer's folder stays");
        assert!(
            live.path().join("w").is_file(),
            "a live writer's folder went"
        );
        assert_ne!(live.path(), second.path());
        assert_eq!(remove_abandoned(&target).unwrap(), 0);

        // Renamed into place, nothing is left; dropped unrenamed, the temporary goes.
        std::fs::rename(live.path(), &target).unwrap();
        let second_path = second.path().to_owned();
        drop(live);
        drop(second);
        assert!(target.join("w").is_file());
        assert!(!second_path.exists());
        let mut names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["model", "model.partial-1.lock", "other.partial-7"]);
        assert!(!is_temporary(&target) && is_temporary(&dir.join("other.partial-7")));
        assert!(is_temporary(&dir.join("model.claiming-1-2-3")));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_temporary_file_is_written_by_path_and_renamed() {
        let dir = scratch("file");
        let target = dir.join("runs").join("cell.json");
        let partial = Partial::file(&target).unwrap();
        assert!(partial.path().is_file());
        std::fs::write(partial.path(), b"{\"a\": 1}").unwrap();
        // Another writer meanwhile leaves it alone.
        assert_eq!(remove_abandoned(&target).unwrap(), 0);
        std::fs::rename(partial.path(), &target).unwrap();
        drop(partial);
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "{\"a\": 1}");
        assert_eq!(std::fs::read_dir(dir.join("runs")).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
