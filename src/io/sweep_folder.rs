//! The sweep folder: the one place that knows the names of what `capsule sweep` leaves in
//! `--out DIR`, locally or planned for a cluster.
//!
//! `runs/<member>/` and `twins/<member>/` (each a [`super::RunFolder`]), the report
//! (`ensemble.md`, `ensemble.json`, `runs.csv`, SVGs), and for a cluster plan `plan.json` (the
//! members, their requests and the options) with `slurm/` holding the job-array scripts
//! (`<stage>-<group>.sbatch`), the submit scripts (`submit-<stage>.sh`) and `slurm/logs/`.

use std::path::PathBuf;

/// A sweep's output folder and the paths in it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct SweepFolder {
    dir: PathBuf,
}

impl SweepFolder {
    /// The cluster plan.
    pub(crate) const PLAN: &'static str = "plan.json";
    /// The report's text.
    pub(crate) const REPORT: &'static str = "ensemble.md";

    /// The sweep folder at `dir` (nothing is created).
    pub fn new(dir: impl Into<PathBuf>) -> SweepFolder {
        SweepFolder { dir: dir.into() }
    }
    /// `runs/`: the members.
    pub fn runs(&self) -> PathBuf {
        self.dir.join("runs")
    }
    /// `twins/`: the artificial-viscosity twins.
    pub fn twins(&self) -> PathBuf {
        self.dir.join("twins")
    }
    /// `ensemble.md`.
    pub fn report(&self) -> PathBuf {
        self.dir.join(Self::REPORT)
    }
    /// `plan.json`.
    pub fn plan(&self) -> PathBuf {
        self.dir.join(Self::PLAN)
    }
    /// `slurm/`.
    pub fn slurm(&self) -> PathBuf {
        self.dir.join("slurm")
    }
    /// `slurm/logs/`: one output file per array task.
    pub(crate) fn slurm_logs(&self) -> PathBuf {
        self.slurm().join("logs")
    }
    /// The job-array script of one group of a stage (`members` or `twins`).
    pub(crate) fn sbatch_script(&self, stage: &str, group: usize) -> PathBuf {
        self.slurm().join(format!("{stage}-{group}.sbatch"))
    }
    /// The script that submits every group of a stage.
    pub fn submit_script(&self, stage: &str) -> PathBuf {
        self.slurm().join(format!("submit-{stage}.sh"))
    }
}
