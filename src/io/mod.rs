//! Files: the leaf that writes and reads everything a run leaves on disk.
//!
//! Nothing here knows any physics. The simulation hands over plain slices, `[f64; 3]` or
//! `nalgebra::Vector3<f64>` points, and its own serde types; this module turns them into
//!
//! - [`checkpoint`]: a versioned, checksummed binary snapshot of any serde state, tied to the
//!   scene that wrote it;
//! - `vtk`: XML PolyData (`.vtp`) for the membrane, ImageData (`.vti`) for the lattice, and a
//!   `.pvd` collection that ParaView opens as a time series;
//! - [`timeseries`]: a CSV of scalar observables, one flushed row per sample, resumable;
//! - [`RunFolder`]: the names of a run folder's files, and reading them back;
//! - `SweepFolder`: the names of a sweep folder's files (members, report, cluster plan);
//! - `ensure_output_dir`: the run folder, refusing to touch a finished run.
//!
//! Every file that replaces an older one is written through [`atomic_write`] (temp file in the
//! same directory, fsync, rename, fsync of the directory), so an interrupted run leaves either
//! the old file or the new one, never half of one.

pub mod checkpoint;
mod hash;
mod outdir;
mod run_folder;
mod sweep_folder;
pub mod timeseries;
pub(crate) mod vtk;

pub(crate) use outdir::{ensure_output_dir, is_locked};
pub use outdir::{lock_output_dir, FolderLock, OutputDirError, LOCK_FILE};
pub use run_folder::RunFolder;
pub(crate) use run_folder::{HistoryRow, COLUMNS};
pub(crate) use sweep_folder::SweepFolder;

use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Buffer for streamed writes: large enough that a 250 MB payload costs a few hundred syscalls.
const WRITE_BUFFER: usize = 1 << 20;

/// Writes `bytes` to `path` atomically: readers see the old content or all of the new one.
/// The error message names `path`.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    atomic_write_with(path, |w| w.write_all(bytes))
}

/// Like [`atomic_write`], but the content is produced by `fill` writing into a buffered
/// stream, so a large payload is never held twice in memory. If `fill` fails, the temp file is
/// removed and `path` is untouched.
pub(crate) fn atomic_write_with<F>(path: &Path, fill: F) -> std::io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    replace_file(path, fill)
        .map_err(|e| std::io::Error::new(e.kind(), format!("writing {}: {e}", path.display())))
}

/// [`atomic_write_with`] without naming `path` in the error, for callers whose own error
/// type carries the path.
pub(crate) fn replace_file<F>(path: &Path, fill: F) -> std::io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    let tmp = temp_path(path)?;
    let result = write_and_sync(&tmp, fill).and_then(|()| fs::rename(&tmp, path));
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(e);
    }
    sync_dir(parent_dir(path));
    Ok(())
}

fn write_and_sync<F>(tmp: &Path, fill: F) -> std::io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    let file = File::create(tmp)?;
    let mut w = BufWriter::with_capacity(WRITE_BUFFER, file);
    fill(&mut w)?;
    let file = w.into_inner().map_err(|e| e.into_error())?;
    file.sync_all()
}

/// `.name.tmp-<pid>-<n>` beside `path`: the same filesystem, so the rename is atomic; the
/// counter keeps concurrent writers in one process (e.g. parallel tests) apart.
fn temp_path(path: &Path) -> std::io::Result<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{} does not name a file", path.display()),
        )
    })?;
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp_name = format!(".{}.tmp-{}-{n}", name.to_string_lossy(), std::process::id());
    Ok(parent_dir(path).join(tmp_name))
}

/// Removes the temp files [`atomic_write`] leaves beside `dir/<name>` for each of `names`
/// when its process is killed mid-write. Call it only while no other process writes into
/// `dir` (e.g. when resuming a run). Best effort: a file that cannot be removed stays.
pub(crate) fn remove_stale_temp_files(dir: &Path, names: &[&str]) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let file = e.file_name();
        let file = file.to_string_lossy();
        if names
            .iter()
            .any(|n| file.starts_with(&format!(".{n}.tmp-")))
        {
            let _ = fs::remove_file(e.path());
        }
    }
}

fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Makes the rename durable. Best effort: not every platform or filesystem can fsync a
/// directory, and the data itself is already synced.
fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Formats an `f64` as the shortest string that parses back to the same value: plain decimals
/// in the everyday range, an exponent outside it (Rust's `{}` never uses one, so it would spell
/// 1e-300 with 300 zeros).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Shortest(pub f64);

impl std::fmt::Display for Shortest {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || !a.is_finite() || (1e-5..1e16).contains(&a) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

#[cfg(test)]
pub(crate) mod testutil {
    use std::path::PathBuf;

    /// A fresh, empty scratch folder per test name (tests run in parallel in one process).
    pub(crate) fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("capsule-io-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create scratch dir");
        dir
    }

    /// Deterministic xorshift64* bytes for garbage-input tests.
    pub(crate) fn rng_bytes(seed: u64, n: usize) -> Vec<u8> {
        let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        (0..n)
            .map(|_| {
                s ^= s >> 12;
                s ^= s << 25;
                s ^= s >> 27;
                (s.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 56) as u8
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp_files() {
        let dir = testutil::scratch("atomic");
        let p = dir.join("a.txt");
        atomic_write(&p, b"first").unwrap();
        atomic_write(&p, b"second").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"second");
        let names: Vec<_> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
    }

    #[test]
    fn failed_fill_keeps_old_content_and_removes_temp() {
        let dir = testutil::scratch("atomic-fail");
        let p = dir.join("a.txt");
        atomic_write(&p, b"old").unwrap();
        let err = atomic_write_with(&p, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("boom"))
        })
        .unwrap_err();
        assert!(err.to_string().contains("a.txt"), "{err}");
        assert_eq!(fs::read(&p).unwrap(), b"old");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1);
    }

    #[test]
    fn atomic_write_into_missing_dir_names_the_file() {
        let dir = testutil::scratch("atomic-missing");
        let p = dir.join("no/such/dir/x.bin");
        let err = atomic_write(&p, b"x").unwrap_err();
        assert!(err.to_string().contains("x.bin"), "{err}");
    }

    #[test]
    fn real_round_trips_and_reads_well() {
        let cases = [
            (0.5, "0.5"),
            (-0.0, "-0"),
            (1e-300, "1e-300"),
            (1.5e20, "1.5e20"),
            (123.25, "123.25"),
        ];
        for (v, s) in cases {
            assert_eq!(Shortest(v).to_string(), s);
        }
        for v in [
            f64::NAN,
            f64::INFINITY,
            1.2345678901234567e-5,
            9_999_999_999_999_998.0,
            123456789e20,
            f64::from_bits(1),
            0.1 + 0.2,
        ] {
            let s = Shortest(v).to_string();
            let back: f64 = s.parse().unwrap();
            assert!(
                back.to_bits() == v.to_bits() || (v.is_nan() && back.is_nan()),
                "{s}"
            );
        }
    }

    #[test]
    fn stale_temp_files_are_removed_and_nothing_else() {
        let dir = testutil::scratch("stale-temps");
        for f in [
            ".a.bin.tmp-123-0",
            ".a.bin.tmp-9-4",
            "a.bin",
            ".b.csv.tmp-1-1",
            "x.tmp-1",
        ] {
            fs::write(dir.join(f), b"x").unwrap();
        }
        remove_stale_temp_files(&dir, &["a.bin"]);
        let mut names: Vec<_> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        assert_eq!(names, [".b.csv.tmp-1-1", "a.bin", "x.tmp-1"]);
    }

    #[test]
    fn chunked_real_digest_equals_the_whole_bytes() {
        let reals: Vec<f64> = (0..10_007).map(|i| (i as f64).sin()).collect();
        let bytes: Vec<u8> = reals.iter().flat_map(|v| v.to_le_bytes()).collect();
        assert_eq!(
            super::digest_then_reals(&[b"head", b"x"], &reals),
            super::digest(&[b"head", b"x", &bytes])
        );
    }

    #[test]
    fn relative_path_without_parent_works() {
        // parent_dir("x") is "." rather than "", which File::open would reject.
        assert_eq!(parent_dir(Path::new("x.bin")), Path::new("."));
        assert_eq!(parent_dir(Path::new("a/x.bin")), Path::new("a"));
    }
}

/// [`digest`] of `parts` followed by the little-endian bytes of `reals`, hashed in chunks so
/// the bytes of a large array are never held in memory: the same value as `digest` of the
/// parts and the whole byte string (XXH64 streams).
pub fn digest_then_reals(parts: &[&[u8]], reals: &[f64]) -> String {
    let mut h = hash::Xxh64::new(0);
    for p in parts {
        h.update(p);
    }
    let mut buf = Vec::with_capacity(8 * 4096);
    for chunk in reals.chunks(4096) {
        buf.clear();
        buf.extend(chunk.iter().flat_map(|v| v.to_le_bytes()));
        h.update(&buf);
    }
    format!("{:016x}", h.finish())
}

/// XXH64 of a sequence of byte slices, as 16 hex digits: a fingerprint of a final state that
/// two runs can compare for byte identity.
pub fn digest(parts: &[&[u8]]) -> String {
    let mut h = hash::Xxh64::new(0);
    for p in parts {
        h.update(p);
    }
    format!("{:016x}", h.finish())
}
