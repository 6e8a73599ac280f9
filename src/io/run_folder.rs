//! The run folder: the one place that knows the names of the files a run leaves.
//!
//! `scene.toml` (the resolved scene), `timeseries.csv` (one row per sample, [`COLUMNS`]),
//! `checkpoint.bin` (while the run is unfinished), `summary.json` (written last: its presence
//! means the run finished), `d_xy.svg`, with ParaView output `capsule.pvd`, `fluid.pvd` and
//! their `capsule_*.vtp`, `fluid_*.vti`; an ensemble member that failed leaves `failed.txt`.

use std::path::{Path, PathBuf};

/// Columns of `timeseries.csv` (θ in radians).
pub(crate) const COLUMNS: [&str; 11] = [
    "step",
    "kt",
    "phase",
    "D_xy",
    "theta",
    "volume",
    "area",
    "centroid_x",
    "centroid_y",
    "centroid_z",
    "max_node_speed",
];

/// One row of a run's time series as the reports read it back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct HistoryRow {
    /// Strain kt.
    pub kt: f64,
    /// Whether the row is in the shear phase.
    pub shear: bool,
    /// Taylor deformation D_xy.
    pub d_xy: f64,
    /// Inclination θ, radians.
    pub theta: f64,
}

/// A run's output folder and the paths of its files.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunFolder {
    dir: PathBuf,
}

impl RunFolder {
    /// The resolved scene.
    pub const SCENE: &'static str = "scene.toml";
    /// The time series.
    pub(crate) const TIMESERIES: &'static str = "timeseries.csv";
    /// The last checkpoint (removed when the run finishes).
    pub(crate) const CHECKPOINT: &'static str = "checkpoint.bin";
    /// The summary; written last, so it marks a finished run.
    pub(crate) const SUMMARY: &'static str = "summary.json";
    /// The D_xy(kt) plot.
    pub(crate) const PLOT: &'static str = "d_xy.svg";
    /// An ensemble member's error.
    pub const FAILED: &'static str = "failed.txt";
    /// The time scales scaled by the shell's normal mobility (`capsule mobility`).
    pub const MOBILITY: &'static str = "mobility.json";
    /// The ParaView collection of membrane surfaces.
    pub(crate) const CAPSULE_PVD: &'static str = "capsule.pvd";
    /// The ParaView collection of lattice fields.
    pub(crate) const FLUID_PVD: &'static str = "fluid.pvd";
    /// The files written through [`crate::io::atomic_write`] while a run is going, whose temp
    /// files a killed process leaves behind.
    pub(crate) const REPLACED: [&'static str; 3] =
        [Self::CHECKPOINT, Self::TIMESERIES, Self::SCENE];

    /// The run folder at `dir` (nothing is created).
    pub fn new(dir: impl Into<PathBuf>) -> RunFolder {
        RunFolder { dir: dir.into() }
    }
    /// The folder itself.
    pub fn dir(&self) -> &Path {
        &self.dir
    }
    /// `scene.toml`.
    pub fn scene(&self) -> PathBuf {
        self.dir.join(Self::SCENE)
    }
    /// `timeseries.csv`.
    pub fn timeseries(&self) -> PathBuf {
        self.dir.join(Self::TIMESERIES)
    }
    /// `checkpoint.bin`.
    pub fn checkpoint(&self) -> PathBuf {
        self.dir.join(Self::CHECKPOINT)
    }
    /// `summary.json`.
    pub fn summary(&self) -> PathBuf {
        self.dir.join(Self::SUMMARY)
    }
    /// `d_xy.svg`.
    pub fn plot(&self) -> PathBuf {
        self.dir.join(Self::PLOT)
    }
    /// `failed.txt`.
    pub fn failed(&self) -> PathBuf {
        self.dir.join(Self::FAILED)
    }
    /// `mobility.json`.
    pub fn mobility(&self) -> PathBuf {
        self.dir.join(Self::MOBILITY)
    }
    /// `capsule.pvd`.
    pub(crate) fn capsule_pvd(&self) -> PathBuf {
        self.dir.join(Self::CAPSULE_PVD)
    }
    /// `fluid.pvd`.
    pub(crate) fn fluid_pvd(&self) -> PathBuf {
        self.dir.join(Self::FLUID_PVD)
    }
    /// The name of the membrane surface of `step` (relative to the folder, as the `.pvd`
    /// lists it).
    pub(crate) fn capsule_vtp_name(step: u64) -> String {
        format!("capsule_{step:09}.vtp")
    }
    /// The name of the lattice fields of `step`.
    pub(crate) fn fluid_vti_name(step: u64) -> String {
        format!("fluid_{step:09}.vti")
    }
    /// Whether `name` is a file a run writes into its folder (its own files, ParaView
    /// output, the lock, and the temp files of an interrupted write).
    pub(crate) fn is_run_file(name: &str) -> bool {
        let own = [
            Self::SCENE,
            Self::TIMESERIES,
            Self::CHECKPOINT,
            Self::SUMMARY,
            Self::PLOT,
            Self::FAILED,
            Self::MOBILITY,
            Self::CAPSULE_PVD,
            Self::FLUID_PVD,
            super::LOCK_FILE,
        ];
        own.contains(&name)
            || (name.starts_with("capsule_") && name.ends_with(".vtp"))
            || (name.starts_with("fluid_") && name.ends_with(".vti"))
            || name.starts_with(".write-probe-")
            || own.iter().any(|n| name.starts_with(&format!(".{n}.tmp-")))
    }
    /// The first entry of the folder (by name) that no run writes, if any.
    pub(crate) fn foreign_file(&self) -> Option<String> {
        let mut names: Vec<String> = std::fs::read_dir(&self.dir)
            .ok()?
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| !Self::is_run_file(n))
            .collect();
        names.sort();
        names.into_iter().next()
    }
    /// Whether the run finished (its summary is there).
    pub(crate) fn is_finished(&self) -> bool {
        self.summary().exists()
    }
    /// Reads `summary.json`.
    pub fn read_summary(&self) -> Result<serde_json::Value, String> {
        let p = self.summary();
        std::fs::read_to_string(&p)
            .map_err(|e| e.to_string())
            .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
            .map_err(|e| format!("{}: {e}", p.display()))
    }
    /// `kt`, phase, `D_xy`, `theta` of every readable row of the time series (empty if the
    /// file is unreadable or lacks a column).
    pub(crate) fn read_history(&self) -> Vec<HistoryRow> {
        super::timeseries::read_columns(&self.timeseries(), &["kt", "phase", "D_xy", "theta"])
            .into_iter()
            .filter_map(|r| {
                Some(HistoryRow {
                    kt: r[0].parse().ok()?,
                    shear: r[1] == "shear",
                    d_xy: r[2].parse().ok()?,
                    theta: r[3].parse().ok()?,
                })
            })
            .collect()
    }
}
