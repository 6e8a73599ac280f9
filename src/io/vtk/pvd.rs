//! The `.pvd` collection ParaView opens as a time series, and the little XML reading it
//! needs to be extended after a resume.

use super::{xml_escape, VtkError};
use crate::io::Shortest;
use std::path::PathBuf;

/// One entry of a `.pvd` collection.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PvdEntry {
    pub time: f64,
    /// Path of the dataset relative to the `.pvd`'s folder.
    pub file: String,
}

/// A `.pvd` time-series collection, rewritten atomically on every change so an interrupted
/// run always leaves a valid file listing every dataset written so far.
#[derive(Debug, Clone)]
pub(crate) struct Pvd {
    path: PathBuf,
    entries: Vec<PvdEntry>,
}

impl Pvd {
    /// An empty collection at `path` (nothing is written until [`Pvd::write`] or [`Pvd::add`]).
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Pvd {
            path: path.into(),
            entries: Vec::new(),
        }
    }

    /// Reopens a collection written by [`Pvd::write`], e.g. on resume.
    pub fn load(path: impl Into<PathBuf>) -> Result<Self, VtkError> {
        let path = path.into();
        let text = std::fs::read_to_string(&path).map_err(|source| VtkError::Io {
            path: path.clone(),
            source,
        })?;
        let bad = |detail: String| VtkError::BadPvd {
            path: path.clone(),
            detail,
        };
        if !text.contains("type=\"Collection\"") {
            return Err(bad("not a VTK Collection file".into()));
        }
        let mut entries = Vec::new();
        for (k, chunk) in text.split("<DataSet").skip(1).enumerate() {
            let tag = chunk.split('>').next().unwrap_or("");
            let tag = format!(" {tag}");
            let time = attribute(&tag, "timestep")
                .ok_or_else(|| bad(format!("DataSet {k} has no timestep")))?;
            let time: f64 = time
                .trim()
                .parse()
                .map_err(|_| bad(format!("DataSet {k} has timestep {time:?}, not a number")))?;
            let file =
                attribute(&tag, "file").ok_or_else(|| bad(format!("DataSet {k} has no file")))?;
            entries.push(PvdEntry { time, file });
        }
        Ok(Pvd { path, entries })
    }

    #[cfg(test)]
    pub fn entries(&self) -> &[PvdEntry] {
        &self.entries
    }

    /// Appends a dataset at `time` and rewrites the collection. Adding a file that is already
    /// listed updates its time instead, so a resumed run that rewrites the snapshot at the
    /// restored step does not list it twice.
    pub fn add(&mut self, time: f64, relative_file: &str) -> Result<(), VtkError> {
        match self.entries.iter_mut().find(|e| e.file == relative_file) {
            Some(e) => e.time = time,
            None => self.entries.push(PvdEntry {
                time,
                file: relative_file.to_owned(),
            }),
        }
        self.write()
    }

    /// Drops every entry later than `time` (a restored checkpoint's time) and rewrites.
    pub(crate) fn truncate_after(&mut self, time: f64) -> Result<(), VtkError> {
        self.entries.retain(|e| e.time <= time);
        self.write()
    }

    /// Writes the collection atomically.
    pub fn write(&self) -> Result<(), VtkError> {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for e in &self.entries {
            // `Shortest` parses back to the same f64, so `truncate_after` compares exactly.
            s.push_str(&format!(
                "    <DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{}\"/>\n",
                Shortest(e.time),
                xml_escape(&e.file)
            ));
        }
        s.push_str("  </Collection>\n</VTKFile>\n");
        crate::io::replace_file(&self.path, |w| w.write_all(s.as_bytes())).map_err(|source| {
            VtkError::Io {
                path: self.path.clone(),
                source,
            }
        })
    }
}

fn xml_unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

/// The value of attribute `name` inside one tag's text, unescaped.
pub(super) fn attribute(tag: &str, name: &str) -> Option<String> {
    let mut rest = tag;
    let key = format!("{name}=\"");
    while let Some(i) = rest.find(&key) {
        let before = rest[..i].chars().next_back();
        let after = &rest[i + key.len()..];
        if before.is_some_and(char::is_whitespace) {
            return after.find('"').map(|end| xml_unescape(&after[..end]));
        }
        rest = after;
    }
    None
}
