//! The run's output folder.

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum OutputDirError {
    #[error("output folder {} cannot be created: {source}", path.display())]
    Create {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("output path {} exists and is not a folder", path.display())]
    NotADirectory { path: PathBuf },
    #[error("output folder {} is not writable: {source}", path.display())]
    NotWritable {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("output folder {} holds a finished run ({marker} exists); nothing was overwritten. Choose another folder or remove it", path.display())]
    Finished { path: PathBuf, marker: String },
}

/// Creates `path` (and its parents) and checks that files can be written in it. Refuses a
/// folder that already contains `refuse_if_finished` (e.g. `summary.json` of a finished run),
/// so a finished run is never overwritten; an unfinished one may be resumed into.
pub fn ensure_output_dir(path: &Path, refuse_if_finished: &str) -> Result<(), OutputDirError> {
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
