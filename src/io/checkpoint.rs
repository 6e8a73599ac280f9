//! Versioned binary checkpoints of any serde state, tied to the scene that wrote them.
//!
//! Layout (all integers little-endian):
//!
//! | bytes        | field                                                        |
//! |--------------|--------------------------------------------------------------|
//! | 12           | magic `b"CAPSULECKPT\0"`                                     |
//! | 4            | format version `u32` (`FORMAT_VERSION`)                    |
//! | 4            | scene key length `u32` (at most `MAX_KEY_LEN`)             |
//! | key length   | scene key, UTF-8                                             |
//! | 8            | step `u64`                                                   |
//! | 8            | payload length `u64`                                         |
//! | payload len  | payload: the state, postcard-encoded                         |
//! | 8            | checksum `u64` = XXH64(payload, seed = XXH64(header, seed 0)) |
//!
//! "Header" is every byte before the payload, so the checksum also covers the key and the
//! step. postcard stores `f64` as its 8 raw bytes, so NaN payloads, `-0.0` and subnormals
//! come back bit for bit. A file is checked in the order magic, version, length, checksum,
//! scene key, decode; whatever the bytes, [`read()`] returns an error and never panics.

use serde::{de::DeserializeOwned, Serialize};
use std::fs::File;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use super::hash::{xxh64, HashingWriter, Xxh64};

/// First bytes of every checkpoint.
pub(crate) const MAGIC: [u8; 12] = *b"CAPSULECKPT\0";
/// Bumped whenever the layout above or the meaning of the payload changes.
pub(crate) const FORMAT_VERSION: u32 = 2;
/// Longest accepted scene key; a longer length field means a damaged header.
pub(crate) const MAX_KEY_LEN: usize = 1 << 20;

/// Magic, version and key length: the fixed part before the key.
const PREFIX_LEN: usize = 12 + 4 + 4;
/// Step and payload length after the key; the checksum after the payload.
const SUFFIX_LEN: usize = 8 + 8;
const CHECKSUM_LEN: usize = 8;

/// What [`peek`] reports without reading the payload.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Header {
    pub(crate) magic: [u8; 12],
    pub(crate) version: u32,
    pub(crate) scene_key: String,
    /// The lattice step the checkpoint was taken at.
    pub step: u64,
    pub(crate) payload_len: u64,
}

/// Why a checkpoint cannot be written or read back, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// Reading or writing the file failed.
    #[error("checkpoint {}: {source}", path.display())]
    Io {
        /// The checkpoint file.
        path: PathBuf,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// The file does not start with the checkpoint magic.
    #[error("{} is not a capsule-lbm checkpoint (its first bytes are not the checkpoint magic)", path.display())]
    NotACheckpoint {
        /// The file.
        path: PathBuf,
    },
    /// The file was written in another format version.
    #[error("checkpoint {} has format version {found}; this build reads version {expected}", path.display())]
    Version {
        /// The checkpoint file.
        path: PathBuf,
        /// The version in the file.
        found: u32,
        /// The version this build reads.
        expected: u32,
    },
    /// The file is shorter than its header says.
    #[error("checkpoint {} is truncated: {found_bytes} bytes on disk, {expected_bytes} expected (an interrupted copy?)", path.display())]
    Truncated {
        /// The checkpoint file.
        path: PathBuf,
        /// The length the header implies.
        expected_bytes: u64,
        /// The length on disk.
        found_bytes: u64,
    },
    /// The checksum or a length field does not match.
    #[error("checkpoint {} is corrupt: {detail}", path.display())]
    Corrupt {
        /// The checkpoint file.
        path: PathBuf,
        /// What does not match.
        detail: &'static str,
    },
    /// The checkpoint's scene key is not the resuming scene's.
    #[error("checkpoint {} was written by a different scene (its key is {:?}, this scene's is {:?})", path.display(), short(.found), short(.expected))]
    ForeignScene {
        /// The checkpoint file.
        path: PathBuf,
        /// The key in the file.
        found: String,
        /// The resuming scene's key.
        expected: String,
    },
    /// The checksum matches but the payload is not this build's simulation state.
    #[error("checkpoint {} is intact but does not decode as this build's state: {msg}", path.display())]
    Decode {
        /// The checkpoint file.
        path: PathBuf,
        /// The decoder's message.
        msg: String,
    },
}

/// A key as shown in messages: canonical scene strings can be long.
fn short(key: &str) -> String {
    const SHOWN: usize = 120;
    match key.char_indices().nth(SHOWN) {
        Some((i, _)) => format!("{}... ({} bytes)", &key[..i], key.len()),
        None => key.to_owned(),
    }
}

/// Writes `state` at `step` to `path` atomically. `scene_key` identifies the resolved scene
/// (a hash or canonical string); [`read()`] refuses a checkpoint with another key.
pub fn write<T: Serialize>(
    path: &Path,
    scene_key: &str,
    step: u64,
    state: &T,
) -> Result<(), CheckpointError> {
    let io_err = |source| CheckpointError::Io {
        path: path.to_owned(),
        source,
    };
    if scene_key.len() > MAX_KEY_LEN {
        return Err(io_err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!(
                "scene key is {} bytes, at most {MAX_KEY_LEN} allowed",
                scene_key.len()
            ),
        )));
    }
    // Two passes, so the payload is never held in memory: count its length for the header,
    // then stream it, hashing on the way.
    let encode_err = |e: postcard::Error| {
        io_err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("state does not serialize: {e}"),
        ))
    };
    let payload_len = postcard::to_io(state, Counter(0)).map_err(encode_err)?.0;
    let mut header = Vec::with_capacity(PREFIX_LEN + scene_key.len() + SUFFIX_LEN);
    header.extend_from_slice(&MAGIC);
    header.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    header.extend_from_slice(&(scene_key.len() as u32).to_le_bytes());
    header.extend_from_slice(scene_key.as_bytes());
    header.extend_from_slice(&step.to_le_bytes());
    header.extend_from_slice(&payload_len.to_le_bytes());
    let seed = xxh64(&header, 0);
    super::replace_file(path, |w: &mut dyn Write| {
        w.write_all(&header)?;
        let mut hashing = HashingWriter {
            inner: &mut *w,
            hash: Xxh64::new(seed),
        };
        // postcard reports any failed write as "the serialize buffer is full"; the I/O error
        // itself (a full disk, a read-only file system) is what the user must see.
        let mut logged = IoErrorLog {
            inner: &mut hashing,
            error: None,
        };
        if let Err(e) = postcard::to_io(state, &mut logged) {
            return Err(logged.error.take().unwrap_or_else(|| {
                std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    format!("state does not serialize: {e}"),
                )
            }));
        }
        if hashing.hash.total() != payload_len {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                "state serialized to different lengths in two passes",
            ));
        }
        let checksum = hashing.hash.finish();
        w.write_all(&checksum.to_le_bytes())
    })
    .map_err(io_err)
}

/// Passes writes through and keeps the first I/O error, which postcard would replace by its
/// own.
struct IoErrorLog<W> {
    inner: W,
    error: Option<std::io::Error>,
}

impl<W: Write> Write for IoErrorLog<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.inner.write(buf).map_err(|e| self.keep(e))
    }
    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        self.inner.write_all(buf).map_err(|e| self.keep(e))
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush().map_err(|e| self.keep(e))
    }
}

impl<W> IoErrorLog<W> {
    /// Records `e` (if it is the first) and hands back a copy for the caller.
    fn keep(&mut self, e: std::io::Error) -> std::io::Error {
        let copy = std::io::Error::new(e.kind(), e.to_string());
        self.error.get_or_insert(e);
        copy
    }
}

/// Counts bytes, stores none.
struct Counter(u64);

impl Write for Counter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0 += buf.len() as u64;
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// A compact scene key: the XXH64 of `canonical_scene` (e.g. the resolved scene serialized
/// canonically) as `xxh64:` and 16 hex digits. Passing the canonical string itself to
/// [`write()`] works too and makes a [`CheckpointError::ForeignScene`] message show what
/// differs.
pub(crate) fn scene_key(canonical_scene: &str) -> String {
    format!("xxh64:{:016x}", xxh64(canonical_scene.as_bytes(), 0))
}

/// Reads a checkpoint written by [`write()`] for the scene `expected_scene_key`: returns the
/// step and the state.
pub fn read<T: DeserializeOwned>(
    path: &Path,
    expected_scene_key: &str,
) -> Result<(u64, T), CheckpointError> {
    let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io {
        path: path.to_owned(),
        source,
    })?;
    let (header, header_len) = parse_header(path, &bytes, bytes.len() as u64)?;
    let payload_end = header_len + header.payload_len as usize; // fits: checked in parse_header
    let payload = &bytes[header_len..payload_end];
    let mut stored = [0u8; 8];
    stored.copy_from_slice(&bytes[payload_end..payload_end + CHECKSUM_LEN]);
    if xxh64(payload, xxh64(&bytes[..header_len], 0)) != u64::from_le_bytes(stored) {
        return Err(CheckpointError::Corrupt {
            path: path.to_owned(),
            detail: "checksum mismatch",
        });
    }
    if header.scene_key != expected_scene_key {
        return Err(CheckpointError::ForeignScene {
            path: path.to_owned(),
            found: header.scene_key,
            expected: expected_scene_key.to_owned(),
        });
    }
    let decode_err = |msg: String| CheckpointError::Decode {
        path: path.to_owned(),
        msg,
    };
    let (state, rest) =
        postcard::take_from_bytes(payload).map_err(|e| decode_err(e.to_string()))?;
    if !rest.is_empty() {
        return Err(decode_err(format!(
            "{} payload bytes left over after the state",
            rest.len()
        )));
    }
    Ok((header.step, state))
}

/// Reads and checks the header only (at most the fixed fields plus `MAX_KEY_LEN` bytes),
/// including that the file is long enough for the payload it announces. The checksum is not
/// verified: that needs the payload, i.e. [`read()`].
pub fn peek(path: &Path) -> Result<Header, CheckpointError> {
    let io_err = |source| CheckpointError::Io {
        path: path.to_owned(),
        source,
    };
    let file = File::open(path).map_err(io_err)?;
    let file_len = file.metadata().map_err(io_err)?.len();
    let mut prefix = Vec::new();
    file.take((PREFIX_LEN + MAX_KEY_LEN + SUFFIX_LEN) as u64)
        .read_to_end(&mut prefix)
        .map_err(io_err)?;
    parse_header(path, &prefix, file_len).map(|(h, _)| h)
}

/// Parses the header from `bytes` (the file, or its first bytes when `file_len` is larger)
/// and checks that `file_len` is exactly header + payload + checksum. Returns the header
/// length.
fn parse_header(
    path: &Path,
    bytes: &[u8],
    file_len: u64,
) -> Result<(Header, usize), CheckpointError> {
    let truncated = |expected: usize| CheckpointError::Truncated {
        path: path.to_owned(),
        expected_bytes: expected as u64,
        found_bytes: file_len,
    };
    let corrupt = |detail| CheckpointError::Corrupt {
        path: path.to_owned(),
        detail,
    };
    let n = bytes.len().min(MAGIC.len());
    if bytes[..n] != MAGIC[..n] {
        return Err(CheckpointError::NotACheckpoint {
            path: path.to_owned(),
        });
    }
    let min_len = PREFIX_LEN + SUFFIX_LEN + CHECKSUM_LEN;
    if bytes.len() < PREFIX_LEN {
        return Err(truncated(min_len));
    }
    let u32_at =
        |i: usize| u32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    let version = u32_at(12);
    if version != FORMAT_VERSION {
        return Err(CheckpointError::Version {
            path: path.to_owned(),
            found: version,
            expected: FORMAT_VERSION,
        });
    }
    let key_len = u32_at(16) as usize;
    if key_len > MAX_KEY_LEN {
        return Err(corrupt("scene key length is implausibly large"));
    }
    let header_len = PREFIX_LEN + key_len + SUFFIX_LEN;
    if bytes.len() < header_len {
        return Err(truncated(header_len + CHECKSUM_LEN));
    }
    let scene_key = std::str::from_utf8(&bytes[PREFIX_LEN..PREFIX_LEN + key_len])
        .map_err(|_| corrupt("scene key is not UTF-8"))?
        .to_owned();
    let u64_at = |i: usize| {
        let mut w = [0u8; 8];
        w.copy_from_slice(&bytes[i..i + 8]);
        u64::from_le_bytes(w)
    };
    let step = u64_at(PREFIX_LEN + key_len);
    let payload_len = u64_at(PREFIX_LEN + key_len + 8);
    let total = (header_len as u64)
        .checked_add(payload_len)
        .and_then(|t| t.checked_add(CHECKSUM_LEN as u64))
        .filter(|&t| usize::try_from(t).is_ok())
        .ok_or_else(|| corrupt("payload length is implausibly large"))?;
    if file_len < total {
        return Err(CheckpointError::Truncated {
            path: path.to_owned(),
            expected_bytes: total,
            found_bytes: file_len,
        });
    }
    if file_len > total {
        return Err(corrupt("file is longer than its header says"));
    }
    let header = Header {
        magic: MAGIC,
        version,
        scene_key,
        step,
        payload_len,
    };
    Ok((header, header_len))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::testutil::{rng_bytes, scratch};
    use nalgebra::Vector3;
    use serde::Deserialize;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct State {
        f: Vec<f64>,
        x: Vec<Vector3<f64>>,
        phase: String,
        counter: u64,
    }

    fn sample() -> State {
        State {
            f: (0..50).map(|i| (i as f64).sin()).collect(),
            x: vec![
                Vector3::new(1.0, -2.0, 3.5),
                Vector3::new(0.0, -0.0, 1e-300),
            ],
            phase: "shear".into(),
            counter: 42,
        }
    }

    #[test]
    fn a_failing_writer_reports_its_own_error() {
        // postcard alone would say "The serialize buffer is full" for a full disk.
        struct Full;
        impl Write for Full {
            fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
                Err(std::io::Error::from_raw_os_error(28))
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        let mut logged = IoErrorLog {
            inner: Full,
            error: None,
        };
        assert!(postcard::to_io(&sample(), &mut logged).is_err());
        let e = logged.error.expect("the I/O error is kept");
        assert_eq!(e.raw_os_error(), Some(28), "{e}");
    }

    #[test]
    fn round_trip_with_peek() {
        let dir = scratch("ckpt-rt");
        let p = dir.join("c.ckpt");
        write(&p, "scene-abc", 1234, &sample()).unwrap();
        let (step, s): (u64, State) = read(&p, "scene-abc").unwrap();
        assert_eq!((step, s), (1234, sample()));
        let h = peek(&p).unwrap();
        assert_eq!(
            (h.version, h.scene_key.as_str(), h.step),
            (FORMAT_VERSION, "scene-abc", 1234)
        );
        let file_len = std::fs::metadata(&p).unwrap().len();
        assert_eq!(
            file_len,
            (PREFIX_LEN + 9 + SUFFIX_LEN + CHECKSUM_LEN) as u64 + h.payload_len
        );
    }

    #[test]
    fn same_state_gives_same_bytes() {
        // Checkpoint -> restore -> checkpoint again must be byte-identical (restart contract).
        let dir = scratch("ckpt-det");
        let (a, b) = (dir.join("a.ckpt"), dir.join("b.ckpt"));
        write(&a, "k", 9, &sample()).unwrap();
        let (step, s): (u64, State) = read(&a, "k").unwrap();
        write(&b, "k", step, &s).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        assert_eq!(scene_key("a = 1"), scene_key("a = 1"));
        assert_ne!(scene_key("a = 1"), scene_key("a = 2"));
        assert_eq!(scene_key("").len(), 6 + 16);
    }

    #[test]
    fn special_floats_are_bit_exact() {
        let dir = scratch("ckpt-bits");
        let p = dir.join("c.ckpt");
        let v: Vec<f64> = vec![
            f64::from_bits(0x7FF8_DEAD_BEEF_0001), // quiet NaN with payload
            f64::from_bits(0xFFF0_0000_0000_0001), // signalling NaN, sign set
            -0.0,
            0.0,
            f64::from_bits(1),                     // smallest subnormal
            f64::from_bits(0x000F_FFFF_FFFF_FFFF), // largest subnormal
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN_POSITIVE,
            std::f64::consts::PI,
        ];
        write(&p, "k", 0, &v).unwrap();
        let (_, back): (u64, Vec<f64>) = read(&p, "k").unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back), bits(&v));
    }

    #[test]
    fn foreign_scene_is_refused_with_both_keys() {
        let dir = scratch("ckpt-foreign");
        let p = dir.join("c.ckpt");
        write(&p, "scene-A", 1, &sample()).unwrap();
        let err = read::<State>(&p, "scene-B").unwrap_err();
        assert!(matches!(err, CheckpointError::ForeignScene { .. }), "{err}");
        let long = "x".repeat(5000);
        let long_err = read::<State>(&p, &long).unwrap_err().to_string();
        assert!(
            long_err.len() < 400 && long_err.contains("5000 bytes"),
            "{long_err}"
        );
        let msg = err.to_string();
        assert!(
            msg.contains("different scene") && msg.contains("scene-A") && msg.contains("c.ckpt"),
            "{msg}"
        );
    }

    #[test]
    fn every_truncation_is_an_error() {
        let dir = scratch("ckpt-trunc");
        let p = dir.join("c.ckpt");
        write(&p, "key", 7, &sample()).unwrap();
        let full = std::fs::read(&p).unwrap();
        let q = dir.join("t.ckpt");
        for len in 0..full.len() {
            std::fs::write(&q, &full[..len]).unwrap();
            let err = read::<State>(&q, "key").unwrap_err();
            assert!(
                matches!(err, CheckpointError::Truncated { .. }),
                "len {len}: {err}"
            );
            assert!(peek(&q).is_err(), "peek at len {len}");
        }
        let err = read::<State>(&q, "key").unwrap_err();
        assert!(err.to_string().contains("t.ckpt"), "{err}");
        // Appended bytes are damage too.
        let mut longer = full.clone();
        longer.push(0);
        std::fs::write(&q, &longer).unwrap();
        assert!(matches!(
            read::<State>(&q, "key"),
            Err(CheckpointError::Corrupt { .. })
        ));
    }

    #[test]
    fn every_single_bit_flip_is_an_error() {
        let dir = scratch("ckpt-flip");
        let p = dir.join("c.ckpt");
        write(&p, "key", 7, &sample()).unwrap();
        let full = std::fs::read(&p).unwrap();
        let q = dir.join("f.ckpt");
        for i in 0..full.len() {
            for bit in [0, 3, 7] {
                let mut d = full.clone();
                d[i] ^= 1 << bit;
                std::fs::write(&q, &d).unwrap();
                let err = read::<State>(&q, "key").unwrap_err();
                if i < 12 {
                    assert!(
                        matches!(err, CheckpointError::NotACheckpoint { .. }),
                        "{err}"
                    );
                } else if i < 16 {
                    assert!(matches!(err, CheckpointError::Version { .. }), "{err}");
                }
            }
        }
    }

    #[test]
    fn empty_missing_and_garbage_files() {
        let dir = scratch("ckpt-garbage");
        let q = dir.join("g.ckpt");
        std::fs::write(&q, b"").unwrap();
        assert!(matches!(
            read::<State>(&q, "k"),
            Err(CheckpointError::Truncated { found_bytes: 0, .. })
        ));
        std::fs::write(&q, b"step,kt\n1,2\n").unwrap();
        assert!(matches!(
            read::<State>(&q, "k"),
            Err(CheckpointError::NotACheckpoint { .. })
        ));
        let missing = dir.join("missing.ckpt");
        let err = read::<State>(&missing, "k").unwrap_err();
        assert!(
            matches!(err, CheckpointError::Io { .. }) && err.to_string().contains("missing.ckpt")
        );
        for seed in 0..300u64 {
            let len = (seed as usize * 37) % 400;
            let mut g = rng_bytes(seed, len);
            if seed % 2 == 0 && len >= 16 {
                // Get past the magic and version so the deeper checks see garbage.
                g[..12].copy_from_slice(&MAGIC);
                g[12..16].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
            }
            std::fs::write(&q, &g).unwrap();
            assert!(read::<State>(&q, "k").is_err());
            assert!(peek(&q).is_err());
        }
    }

    #[test]
    fn valid_checksum_but_wrong_type_is_a_decode_error() {
        let dir = scratch("ckpt-type");
        let p = dir.join("c.ckpt");
        write(&p, "k", 3, &vec![1u8, 2, 3]).unwrap();
        let err = read::<State>(&p, "k").unwrap_err();
        assert!(matches!(err, CheckpointError::Decode { .. }), "{err}");
    }

    #[test]
    fn other_version_is_named() {
        let dir = scratch("ckpt-version");
        let p = dir.join("c.ckpt");
        write(&p, "k", 3, &sample()).unwrap();
        let mut d = std::fs::read(&p).unwrap();
        d[12..16].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
        std::fs::write(&p, &d).unwrap();
        let err = peek(&p).unwrap_err();
        assert!(
            matches!(
                err,
                CheckpointError::Version {
                    found,
                    expected: FORMAT_VERSION,
                    ..
                } if found == FORMAT_VERSION + 1
            ),
            "{err}"
        );
    }

    /// Timing of a 250 MB state (run with `--ignored --nocapture`).
    #[test]
    #[ignore]
    fn speed_250_mb() {
        let dir = scratch("ckpt-speed");
        let p = dir.join("big.ckpt");
        let state: Vec<f64> = (0..31_250_000).map(|i| i as f64 * 1e-3).collect();
        let t = std::time::Instant::now();
        write(&p, "k", 1, &state).unwrap();
        let tw = t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let (_, back): (u64, Vec<f64>) = read(&p, "k").unwrap();
        let tr = t.elapsed().as_secs_f64();
        assert_eq!(back.len(), state.len());
        let mb = std::fs::metadata(&p).unwrap().len() as f64 / 1e6;
        println!(
            "{mb:.0} MB: write {tw:.2} s ({:.0} MB/s), read {tr:.2} s ({:.0} MB/s)",
            mb / tw,
            mb / tr
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
