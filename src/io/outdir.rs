//! The run's output folder.

use std::path::{Path, PathBuf};

/// Why a run's output folder cannot be used, naming the folder.
#[derive(Debug, thiserror::Error)]
pub enum OutputDirError {
    /// The folder does not exist and cannot be created.
    #[error("output folder {} cannot be created: {source}", path.display())]
    Create {
        /// The folder.
        path: PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// The path exists and is a file.
    #[error("output path {} exists and is not a folder", path.display())]
    NotADirectory {
        /// The path.
        path: PathBuf,
    },
    /// A probe file cannot be written in the folder.
    #[error("output folder {} is not writable: {source}", path.display())]
    NotWritable {
        /// The folder.
        path: PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// The folder holds a finished run, which is never overwritten.
    #[error("output folder {} holds a finished run ({marker} exists); nothing was overwritten. Choose another folder or remove it", path.display())]
    Finished {
        /// The folder.
        path: PathBuf,
        /// The file that marks the run finished.
        marker: String,
    },
    /// Another process holds the folder's lock.
    #[error("output folder {} is in use by another capsule process (it holds {}); nothing was changed. Wait for it to end or stop it first", path.display(), LOCK_FILE)]
    Busy {
        /// The folder.
        path: PathBuf,
    },
    /// The lock file cannot be opened or locked.
    #[error("output folder {} cannot be locked ({}): {source}", path.display(), LOCK_FILE)]
    Lock {
        /// The folder.
        path: PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
}

/// The lock file of a run folder: empty, created once, never removed (its presence means
/// nothing; the lock on it does).
pub const LOCK_FILE: &str = ".capsule.lock";

/// An exclusive advisory lock (`flock`) on a run folder, held while this value lives. The
/// kernel releases it when the process ends in any way, SIGKILL included, so an interrupted
/// run never leaves a stale lock behind; a second process writing into the same folder (two
/// `resume`s, or a sweep started twice) is refused instead of interleaving rows and
/// checkpoints, or deleting the other's temp files as stale.
#[derive(Debug)]
pub struct FolderLock {
    _file: std::fs::File,
}

/// Takes the folder's lock without waiting; [`OutputDirError::Busy`] if another process holds
/// it. The folder must exist.
pub fn lock_output_dir(path: &Path) -> Result<FolderLock, OutputDirError> {
    let lock_err = |source| OutputDirError::Lock {
        path: path.to_owned(),
        source,
    };
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(path.join(LOCK_FILE))
        .map_err(lock_err)?;
    // A process that forks while it holds the lock (any process that spawns a child, e.g.
    // a test harness running a run in-process) shares it with the child until the child's
    // exec closes the descriptor (it is close-on-exec): a few microseconds, milliseconds on
    // a loaded machine. So a busy lock is retried for up to `LOCK_WAIT`; a real run holds it
    // for its whole duration and is still refused.
    let t0 = std::time::Instant::now();
    loop {
        match file.try_lock() {
            Ok(()) => return Ok(FolderLock { _file: file }),
            Err(std::fs::TryLockError::WouldBlock) if t0.elapsed() < LOCK_WAIT => {
                std::thread::sleep(std::time::Duration::from_millis(50))
            }
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(OutputDirError::Busy {
                    path: path.to_owned(),
                })
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(lock_err(e)),
        }
    }
}

/// Whether another process holds the folder's lock now (a run in progress), without waiting
/// and without creating the lock file; `false` for a folder that was never locked.
pub(crate) fn is_locked(path: &Path) -> bool {
    let Ok(file) = std::fs::OpenOptions::new()
        .write(true)
        .open(path.join(LOCK_FILE))
    else {
        return false;
    };
    matches!(file.try_lock(), Err(std::fs::TryLockError::WouldBlock))
}

/// How long a busy folder lock is retried before the folder is refused (see
/// [`lock_output_dir`]).
pub(crate) const LOCK_WAIT: std::time::Duration = std::time::Duration::from_secs(2);

/// Creates `path` (and its parents) and checks that files can be written in it. Refuses a
/// folder that already contains `refuse_if_finished` (e.g. `summary.json` of a finished run),
/// so a finished run is never overwritten; an unfinished one may be resumed into.
pub(crate) fn ensure_output_dir(
    path: &Path,
    refuse_if_finished: &str,
) -> Result<(), OutputDirError> {
    if path.exists() && !path.is_dir() {
        return Err(OutputDirError::NotADirectory {
            path: path.to_owned(),
        });
    }
    std::fs::create_dir_all(path).map_err(|source| OutputDirError::Create {
        path: path.to_owned(),
        source,
    })?;
    if path.join(refuse_if_finished).exists() {
        return Err(OutputDirError::Finished {
            path: path.to_owned(),
            marker: refuse_if_finished.to_owned(),
        });
    }
    // Permission bits alone do not tell (root, ACLs, read-only mounts): try it.
    let probe = path.join(format!(".write-probe-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|source| OutputDirError::NotWritable {
        path: path.to_owned(),
        source,
    })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::testutil::scratch;

    #[test]
    fn creates_nested_and_accepts_an_unfinished_run() {
        let dir = scratch("outdir");
        let out = dir.join("runs/a");
        ensure_output_dir(&out, "summary.json").unwrap();
        std::fs::write(out.join("series.csv"), "step\n").unwrap();
        ensure_output_dir(&out, "summary.json").unwrap();
        assert_eq!(std::fs::read_dir(&out).unwrap().count(), 1, "probe removed");
    }

    #[test]
    fn a_second_lock_on_a_folder_is_refused_until_the_first_is_dropped() {
        let dir = scratch("outdir-lock");
        let first = lock_output_dir(&dir).unwrap();
        let err = lock_output_dir(&dir).unwrap_err();
        assert!(matches!(err, OutputDirError::Busy { .. }), "{err}");
        assert!(err.to_string().contains("another capsule process"), "{err}");
        assert!(is_locked(&dir));
        drop(first);
        assert!(!is_locked(&dir));
        lock_output_dir(&dir).unwrap();
        assert_eq!(
            std::fs::read(dir.join(LOCK_FILE)).unwrap(),
            b"",
            "lock file stays empty"
        );
    }

    #[test]
    fn refuses_a_finished_run_and_a_file() {
        let dir = scratch("outdir-finished");
        std::fs::write(dir.join("summary.json"), "{}").unwrap();
        let err = ensure_output_dir(&dir, "summary.json").unwrap_err();
        let msg = err.to_string();
        assert!(
            matches!(err, OutputDirError::Finished { .. }) && msg.contains("summary.json"),
            "{msg}"
        );
        assert_eq!(
            std::fs::read_to_string(dir.join("summary.json")).unwrap(),
            "{}"
        );
        let file = dir.join("plain");
        std::fs::write(&file, "x").unwrap();
        assert!(matches!(
            ensure_output_dir(&file, "s"),
            Err(OutputDirError::NotADirectory { .. })
        ));
        let err = ensure_output_dir(&file.join("sub"), "s").unwrap_err();
        assert!(err.to_string().contains("plain"), "{err}");
    }

    #[cfg(unix)]
    #[test]
    fn read_only_folder() {
        use std::os::unix::fs::PermissionsExt;
        let dir = scratch("outdir-ro");
        let ro = dir.join("ro");
        std::fs::create_dir(&ro).unwrap();
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
        // Root (as in CI containers) ignores permission bits; then there is nothing to assert.
        let bits_enforced = std::fs::write(ro.join("t"), b"").is_err();
        let in_place = ensure_output_dir(&ro, "summary.json");
        let child = ensure_output_dir(&ro.join("child"), "summary.json");
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
        if bits_enforced {
            let err = in_place.unwrap_err();
            assert!(
                matches!(err, OutputDirError::NotWritable { .. }) && err.to_string().contains("ro"),
                "{err}"
            );
            let err = child.unwrap_err();
            assert!(
                matches!(err, OutputDirError::Create { .. }) && err.to_string().contains("child"),
                "{err}"
            );
        } else {
            eprintln!("permission bits not enforced (root?); read-only assertions skipped");
            in_place.unwrap();
        }
    }
}
