//! CSV time series of scalar observables (`step,kt,phase,D_xy,theta,volume,area,...`).
//!
//! The header is fixed at creation. Each `TimeSeries::append` writes one whole line in one
//! `write` call to an unbuffered file, so an interrupted run leaves every completed row on
//! disk (at worst a torn last line, which `TimeSeries::open_for_resume` drops). Reals are
//! written as the shortest strings that parse back to the same `f64`.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use super::Shortest;

/// One cell of a row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Field<'a> {
    Int(u64),
    Real(f64),
    /// Free text without `,`, `"` or line breaks (e.g. the phase `shear` / `recovery`).
    Text(&'a str),
}

impl From<u64> for Field<'_> {
    fn from(v: u64) -> Self {
        Field::Int(v)
    }
}
impl From<f64> for Field<'_> {
    fn from(v: f64) -> Self {
        Field::Real(v)
    }
}
impl<'a> From<&'a str> for Field<'a> {
    fn from(v: &'a str) -> Self {
        Field::Text(v)
    }
}

/// What [`TimeSeries::create`] does with an existing non-empty file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Existing {
    Refuse,
    Replace,
}

#[derive(Debug, thiserror::Error)]
pub(crate) enum TimeSeriesError {
    #[error("time series {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("time series {} already exists and is not empty; refusing to overwrite it", path.display())]
    Exists { path: PathBuf },
    #[error("time series {}: {detail}", path.display())]
    Header { path: PathBuf, detail: String },
    #[error("time series {}: row has {found} fields, the header has {expected}", path.display())]
    RowLength {
        path: PathBuf,
        expected: usize,
        found: usize,
    },
    #[error("time series {}: text field {text:?} contains a comma, quote or line break", path.display())]
    BadText { path: PathBuf, text: String },
    #[error("time series {}: line {line}: {detail}", path.display())]
    BadRow {
        path: PathBuf,
        line: usize,
        detail: String,
    },
}

/// An open CSV time series; every appended row is on disk when `append` returns.
#[derive(Debug)]
pub(crate) struct TimeSeries {
    path: PathBuf,
    file: File,
    columns: usize,
    line: String,
}

impl TimeSeries {
    /// Creates `path` with `header`. An existing non-empty file is kept and an error returned
    /// unless `existing` is [`Existing::Replace`].
    pub fn create(
        path: &Path,
        header: &[&str],
        existing: Existing,
    ) -> Result<Self, TimeSeriesError> {
        check_header(path, header)?;
        let non_empty = std::fs::metadata(path).is_ok_and(|m| m.len() > 0);
        if non_empty && existing == Existing::Refuse {
            return Err(TimeSeriesError::Exists {
                path: path.to_owned(),
            });
        }
        let content = format!("{}\n", header.join(","));
        super::replace_file(path, |w| w.write_all(content.as_bytes()))
            .map_err(|source| io_err(path, source))?;
        Self::open_append(path, header.len())
    }

    /// Reopens a series after restoring the checkpoint of `last_step`: keeps the header and
    /// the rows with `step <= last_step` (rewritten atomically), drops later rows and a torn
    /// last line, and appends after them. The file's header must equal `header`, and `header`
    /// must have a `step` column.
    pub(crate) fn open_for_resume(
        path: &Path,
        header: &[&str],
        last_step: u64,
    ) -> Result<Self, TimeSeriesError> {
        check_header(path, header)?;
        let step_col =
            header
                .iter()
                .position(|&h| h == "step")
                .ok_or_else(|| TimeSeriesError::Header {
                    path: path.to_owned(),
                    detail: "no `step` column to resume by".into(),
                })?;
        let text = std::fs::read_to_string(path).map_err(|source| io_err(path, source))?;
        let mut lines = text.split_inclusive('\n');
        let expected_header = header.join(",");
        let found_header = lines.next().unwrap_or("").trim_end_matches(['\n', '\r']);
        if found_header != expected_header {
            return Err(TimeSeriesError::Header {
                path: path.to_owned(),
                detail: format!(
                    "file header {found_header:?} differs from this run's {expected_header:?}"
                ),
            });
        }
        let mut kept = format!("{expected_header}\n");
        for (k, line) in lines.enumerate() {
            if !line.ends_with('\n') {
                break; // torn last write of an interrupted run
            }
            let bad = |detail: String| TimeSeriesError::BadRow {
                path: path.to_owned(),
                line: k + 2,
                detail,
            };
            let cell = line
                .trim_end()
                .split(',')
                .nth(step_col)
                .ok_or_else(|| bad("too few fields".into()))?;
            let step: u64 = cell
                .parse()
                .map_err(|_| bad(format!("step {cell:?} is not an integer")))?;
            if step <= last_step {
                kept.push_str(line);
            }
        }
        super::replace_file(path, |w| w.write_all(kept.as_bytes()))
            .map_err(|source| io_err(path, source))?;
        Self::open_append(path, header.len())
    }

    fn open_append(path: &Path, columns: usize) -> Result<Self, TimeSeriesError> {
        let file = OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|source| io_err(path, source))?;
        Ok(TimeSeries {
            path: path.to_owned(),
            file,
            columns,
            line: String::with_capacity(256),
        })
    }

    /// Writes one row; it is handed to the OS before this returns (no fsync per row).
    pub(crate) fn append(&mut self, row: &[Field]) -> Result<(), TimeSeriesError> {
        use std::fmt::Write as _;
        if row.len() != self.columns {
            return Err(TimeSeriesError::RowLength {
                path: self.path.clone(),
                expected: self.columns,
                found: row.len(),
            });
        }
        self.line.clear();
        for (i, f) in row.iter().enumerate() {
            if i > 0 {
                self.line.push(',');
            }
            let _ = match *f {
                Field::Int(v) => write!(self.line, "{v}"),
                Field::Real(v) => write!(self.line, "{}", Shortest(v)),
                Field::Text(t) => {
                    if t.contains([',', '"', '\n', '\r']) {
                        return Err(TimeSeriesError::BadText {
                            path: self.path.clone(),
                            text: t.to_owned(),
                        });
                    }
                    write!(self.line, "{t}")
                }
            };
        }
        self.line.push('\n');
        self.file
            .write_all(self.line.as_bytes())
            .map_err(|source| io_err(&self.path, source))
    }
}

/// The named columns of a series written by [`TimeSeries`], row by row, as text: the reader
/// beside the writer. Empty if the file cannot be read or lacks a column; a row that cannot
/// be read, or is too short, is skipped.
pub fn read_columns(path: &Path, columns: &[&str]) -> Vec<Vec<String>> {
    let Ok(mut rd) = csv::Reader::from_path(path) else {
        return Vec::new();
    };
    let h = rd.headers().cloned().unwrap_or_default();
    let Some(idx) = columns
        .iter()
        .map(|c| h.iter().position(|x| x == *c))
        .collect::<Option<Vec<usize>>>()
    else {
        return Vec::new();
    };
    rd.records()
        .filter_map(|r| r.ok())
        .filter_map(|r| idx.iter().map(|&i| r.get(i).map(str::to_owned)).collect())
        .collect()
}

fn check_header(path: &Path, header: &[&str]) -> Result<(), TimeSeriesError> {
    let bad = header
        .iter()
        .find(|h| h.is_empty() || h.contains([',', '"', '\n', '\r']));
    if header.is_empty() || bad.is_some() {
        return Err(TimeSeriesError::Header {
            path: path.to_owned(),
            detail: format!(
                "header {header:?} must be non-empty names without commas, quotes or line breaks"
            ),
        });
    }
    Ok(())
}

fn io_err(path: &Path, source: std::io::Error) -> TimeSeriesError {
    TimeSeriesError::Io {
        path: path.to_owned(),
        source,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::testutil::scratch;
    use Field::{Int, Real, Text};

    const HEADER: [&str; 7] = ["step", "kt", "phase", "D_xy", "theta", "volume", "area"];

    fn row(step: u64, phase: &str) -> Vec<Field<'_>> {
        let s = step as f64;
        vec![
            Int(step),
            Real(s * 0.1),
            Text(phase),
            Real(s.sin()),
            Real(-0.0),
            Real(1e-300),
            Real(4.0 * std::f64::consts::PI),
        ]
    }

    #[test]
    fn rows_round_trip_exactly() {
        let dir = scratch("ts");
        let p = dir.join("series.csv");
        let mut ts = TimeSeries::create(&p, &HEADER, Existing::Refuse).unwrap();
        for s in 0..5 {
            ts.append(&row(s, "shear")).unwrap();
        }
        // No drop or flush: each row must already be on disk.
        let text = std::fs::read_to_string(&p).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "step,kt,phase,D_xy,theta,volume,area");
        assert_eq!(lines.len(), 6);
        let cells: Vec<&str> = lines[4].split(',').collect();
        assert_eq!(cells[0], "3");
        assert_eq!(cells[2], "shear");
        assert_eq!(
            cells[3].parse::<f64>().unwrap().to_bits(),
            3f64.sin().to_bits()
        );
        assert_eq!(cells[4], "-0");
        assert_eq!(cells[5], "1e-300");
        assert_eq!(cells[1].parse::<f64>().unwrap(), 3.0 * 0.1);
    }

    #[test]
    fn create_refuses_to_overwrite_unless_told() {
        let dir = scratch("ts-exists");
        let p = dir.join("series.csv");
        std::fs::write(&p, "old data\n").unwrap();
        let err = TimeSeries::create(&p, &HEADER, Existing::Refuse).unwrap_err();
        assert!(err.to_string().contains("series.csv"), "{err}");
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old data\n");
        TimeSeries::create(&p, &HEADER, Existing::Replace).unwrap();
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "step,kt,phase,D_xy,theta,volume,area\n"
        );
        std::fs::write(&p, "").unwrap();
        TimeSeries::create(&p, &HEADER, Existing::Refuse).unwrap();
    }

    #[test]
    fn resume_keeps_rows_up_to_the_checkpoint_and_drops_a_torn_line() {
        let dir = scratch("ts-resume");
        let p = dir.join("series.csv");
        let mut ts = TimeSeries::create(&p, &HEADER, Existing::Refuse).unwrap();
        for s in (0..100).step_by(10) {
            ts.append(&row(s, if s < 50 { "shear" } else { "recovery" }))
                .unwrap();
        }
        drop(ts);
        let mut f = OpenOptions::new().append(true).open(&p).unwrap();
        f.write_all(b"100,10,recov").unwrap(); // interrupted mid-row
        drop(f);
        let reference = std::fs::read_to_string(&p).unwrap();
        let mut ts = TimeSeries::open_for_resume(&p, &HEADER, 55).unwrap();
        ts.append(&row(60, "recovery")).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        let steps: Vec<&str> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap())
            .collect();
        assert_eq!(steps, ["0", "10", "20", "30", "40", "50", "60"]);
        // The kept rows are byte-identical to the originals.
        let upto_50: String = reference.split_inclusive('\n').take(7).collect();
        assert!(text.starts_with(&upto_50));
    }

    #[test]
    fn resume_refuses_a_changed_header_or_bad_step() {
        let dir = scratch("ts-resume-bad");
        let p = dir.join("series.csv");
        TimeSeries::create(&p, &HEADER, Existing::Refuse).unwrap();
        let err = TimeSeries::open_for_resume(&p, &["step", "kt"], 0).unwrap_err();
        assert!(matches!(err, TimeSeriesError::Header { .. }), "{err}");
        std::fs::write(&p, "kt,step\n0.1,x\n").unwrap();
        let err = TimeSeries::open_for_resume(&p, &["kt", "step"], 0).unwrap_err();
        assert!(
            matches!(err, TimeSeriesError::BadRow { line: 2, .. }),
            "{err}"
        );
        let err = TimeSeries::open_for_resume(&dir.join("none.csv"), &HEADER, 0).unwrap_err();
        assert!(err.to_string().contains("none.csv"), "{err}");
        let err = TimeSeries::open_for_resume(&p, &["kt", "a"], 0).unwrap_err();
        assert!(err.to_string().contains("step"), "{err}");
    }

    #[test]
    fn bad_rows_are_refused() {
        let dir = scratch("ts-bad-rows");
        let p = dir.join("series.csv");
        let mut ts = TimeSeries::create(&p, &["step", "phase"], Existing::Refuse).unwrap();
        assert!(matches!(
            ts.append(&[Int(1)]),
            Err(TimeSeriesError::RowLength { .. })
        ));
        assert!(matches!(
            ts.append(&[Int(1), Text("a,b")]),
            Err(TimeSeriesError::BadText { .. })
        ));
        ts.append(&[1u64.into(), "shear".into()]).unwrap();
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "step,phase\n1,shear\n"
        );
        assert!(TimeSeries::create(&dir.join("h.csv"), &["a,b"], Existing::Refuse).is_err());
    }
}
