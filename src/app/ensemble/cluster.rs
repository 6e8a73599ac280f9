//! Ensembles through a Slurm job array: plan, `sbatch`, collect.
//!
//! `capsule sweep SWEEP.toml --out DIR --plan slurm` writes each member's resolved scene into
//! its own run folder (`DIR/runs/<label>-<key>/scene.toml`, the same folders the local
//! executor uses), and job-array scripts whose task `i` runs member `i`: `capsule run` on its
//! scene, or `capsule resume` when its folder holds a run in progress, so an array that was
//! preempted, timed out or cancelled is simply submitted again (finished members exit at once).
//! Each task's requests come from that member: `--time` from `capsule check`'s time estimate
//! (coupled steps timed on the planning machine with the member's threads) times a safety
//! factor, `--mem` from the memory estimate of [`crate::app::resources`] times a safety factor,
//! `--cpus-per-task` from the member's lattice threads. Slurm gives one job array one set of
//! requests, so members are grouped by equal (rounded) requests, one array per group, task
//! ids being member indices (`--array=0,2,5`); `slurm/submit-members.sh` submits them all.
//!
//! `capsule collect DIR` reads every member's folder: finished (`summary.json`), failed (the
//! error the task wrote to `failed.txt`), running (its folder lock is held), interrupted (a
//! checkpoint or time series but no process: resubmit to resume) or not started. It builds
//! the same report as the local executor from a complete set and refuses an incomplete one,
//! naming the missing members, unless `--allow-incomplete`, when the report says on its first
//! lines which are missing. With `twins = true` the twins need the members' fits: the first
//! complete collect plans them as a second stage (`slurm/submit-twins.sh`), and a later collect
//! reports them.

use super::{report, twin_members, Member, Sweep, SweepError};
use crate::io::{RunFolder, SweepFolder};
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What a user sets for their cluster, and the safety factors of the requests.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SlurmOptions {
    /// `#SBATCH --partition` (none: the cluster's default).
    pub partition: Option<String>,
    /// `#SBATCH --account` (none: the user's default).
    pub account: Option<String>,
    /// `module load` lines run before the member (e.g. `rust/1.89`), in order.
    pub modules: Vec<String>,
    /// Further `#SBATCH` options, verbatim (e.g. `--qos=short`).
    pub sbatch: Vec<String>,
    /// Requested time = this × the estimated wall time (at least `min_minutes`).
    pub time_factor: f64,
    /// Requested memory = this × the estimated peak memory.
    pub mem_factor: f64,
    /// The shortest time requested, minutes.
    pub min_minutes: u64,
    /// Lattice threads per member (= `--cpus-per-task`); none: the sweep's `threads_per_run`,
    /// else 1.
    pub threads: Option<usize>,
    /// Coupled steps timed per member for the time estimate (`capsule check --time-steps`).
    pub time_steps: u64,
    /// The `capsule` binary the tasks run (none: the binary that plans).
    pub capsule: Option<PathBuf>,
}

impl Default for SlurmOptions {
    fn default() -> Self {
        SlurmOptions {
            partition: None,
            account: None,
            modules: Vec::new(),
            sbatch: Vec::new(),
            time_factor: 3.0,
            mem_factor: 1.5,
            min_minutes: 5,
            threads: None,
            time_steps: 10,
            capsule: None,
        }
    }
}

impl SlurmOptions {
    fn validate(&self) -> Result<(), SweepError> {
        let bad = |m: String| Err(SweepError::Output(m));
        for (name, f) in [
            ("--time-factor", self.time_factor),
            ("--mem-factor", self.mem_factor),
        ] {
            if !(f.is_finite() && (1.0..=100.0).contains(&f)) {
                return bad(format!(
                    "{name} {f}: a safety factor in 1..=100 (below 1 requests less than the estimate)"
                ));
            }
        }
        if let Some(t) = self.threads {
            if !(1..=1024).contains(&t) {
                return bad(format!("--threads {t}: 1..=1024"));
            }
        }
        for (name, v) in [
            ("--partition", &self.partition),
            ("--account", &self.account),
        ] {
            if let Some(v) = v {
                if v.is_empty() || v.chars().any(|c| c.is_whitespace() || c == '\'') {
                    return bad(format!("{name} `{v}`: a name without spaces or quotes"));
                }
            }
        }
        for m in &self.modules {
            if m.is_empty() || m.chars().any(|c| !(c.is_ascii_graphic()) || c == '\'') {
                return bad(format!(
                    "--module `{m}`: a module name without spaces or quotes"
                ));
            }
        }
        for o in &self.sbatch {
            if !o.starts_with('-') || o.contains('\n') {
                return bad(format!(
                    "--sbatch `{o}`: one sbatch option on one line, e.g. --qos=short"
                ));
            }
        }
        Ok(())
    }
}

/// One member as planned: its scene and what its task requests.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Planned {
    /// Index in the stage = the array task id.
    pub index: usize,
    /// The member's label (its varied values), as in the local executor.
    pub label: String,
    /// The run folder's name under the stage's folder.
    pub dir_name: String,
    /// The resolved scene (TOML), as written to the run folder's `scene.toml`.
    pub scene: String,
    /// Coupled steps of the whole run.
    pub steps: u64,
    /// `capsule check`'s estimate of the wall time, seconds (planning machine, `cpus` threads).
    pub estimated_seconds: f64,
    /// The memory estimate (app::resources), bytes.
    pub estimated_memory_bytes: u64,
    /// `--time`, minutes.
    pub time_minutes: u64,
    /// `--mem`, MiB.
    pub mem_mib: u64,
    /// `--cpus-per-task`.
    pub cpus: usize,
    /// Which array script (groups of equal requests).
    pub group: usize,
}

/// One stage of a plan: the members, or the twins planned from the members' fits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stage {
    /// `members` or `twins`.
    pub name: String,
    /// The stage's members, in task-id order.
    pub members: Vec<Planned>,
}

/// `plan.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub(crate) version: u32,
    /// The sweep file it was planned from.
    pub sweep: String,
    /// Whether the sweep asks for the artificial-viscosity twins.
    pub twins: bool,
    /// The binary the tasks run.
    pub capsule: String,
    pub(crate) options: SlurmOptions,
    /// The stages planned so far: the members, then the twins once planned.
    pub stages: Vec<Stage>,
}

const PLAN_VERSION: u32 = 1;
/// The stage of the sweep's own members.
pub(crate) const MEMBERS: &str = "members";
/// The stage of the artificial-viscosity twins.
pub(crate) const TWINS: &str = "twins";

fn out_err(e: impl std::fmt::Display) -> SweepError {
    SweepError::Output(e.to_string())
}

/// Rounds a time request up to a value schedulers and readers like: whole 5 minutes to an
/// hour, half hours to ten hours, whole two hours beyond (so that members of nearly equal cost
/// share one array).
pub(crate) fn round_minutes(m: f64) -> u64 {
    let m = m.max(1.0).ceil() as u64;
    let step = if m <= 60 {
        5
    } else if m <= 600 {
        30
    } else {
        120
    };
    m.div_ceil(step) * step
}

/// Slurm's `D-HH:MM:SS`.
pub(crate) fn slurm_time(minutes: u64) -> String {
    format!(
        "{}-{:02}:{:02}:00",
        minutes / 1440,
        (minutes % 1440) / 60,
        minutes % 60
    )
}

/// The requests of one member from its estimates: (minutes, MiB).
pub fn requests(seconds: f64, memory_bytes: u64, o: &SlurmOptions) -> (u64, u64) {
    let minutes = round_minutes((o.time_factor * seconds / 60.0).max(o.min_minutes as f64));
    let mib = (o.mem_factor * memory_bytes as f64 / (1u64 << 20) as f64).ceil() as u64;
    (minutes, mib.max(1).div_ceil(64) * 64)
}

/// Estimates and plans `members` of one stage: times each with `threads` lattice threads
/// (progress to stderr unless quiet) and groups equal requests.
fn plan_members(
    members: &[Member],
    threads: usize,
    o: &SlurmOptions,
    quiet: bool,
) -> Result<Vec<Planned>, SweepError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(out_err)?;
    let mut planned: Vec<Planned> = Vec::new();
    let mut groups: Vec<(u64, u64)> = Vec::new();
    for (i, m) in members.iter().enumerate() {
        let member_err = |msg: String| SweepError::Member {
            label: m.label.clone(),
            msg,
        };
        let u = m
            .scene
            .lattice_units()
            .map_err(|e| member_err(e.to_string()))?;
        let mem =
            crate::app::resources::estimate(&m.scene, &u, crate::app::run::storage_of(&m.scene))
                .memory();
        let (secs, steps) = if o.time_steps > 0 {
            pool.install(|| crate::app::check::run_seconds(&m.scene, o.time_steps))
                .map_err(member_err)?
        } else {
            return Err(SweepError::Output(
                "--time-steps 0: the time request needs a measured step".into(),
            ));
        };
        let (minutes, mib) = requests(secs, mem, o);
        let key = (minutes, mib);
        let group = match groups.iter().position(|g| *g == key) {
            Some(g) => g,
            None => {
                groups.push(key);
                groups.len() - 1
            }
        };
        if !quiet {
            eprintln!(
                "[{}/{}] {}: {steps} steps, ~{:.0} s estimated, {} of memory -> --time {} --mem {mib}M",
                i + 1,
                members.len(),
                m.label,
                secs,
                crate::app::resources::human(mem),
                slurm_time(minutes)
            );
        }
        planned.push(Planned {
            index: i,
            label: m.label.clone(),
            dir_name: m.dir_name.clone(),
            scene: m.scene.to_toml(),
            steps,
            estimated_seconds: secs,
            estimated_memory_bytes: mem,
            time_minutes: minutes,
            mem_mib: mib,
            cpus: threads,
            group,
        });
    }
    Ok(planned)
}

/// Single-quotes a string for the shell.
fn sh(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// The job-array script of one group: its requests, then the member of each task id, then
/// run or resume.
pub(crate) fn sbatch_script(
    sf: &SweepFolder,
    stage: &str,
    group: usize,
    members: &[&Planned],
    capsule: &str,
    o: &SlurmOptions,
) -> String {
    let first = members[0];
    let runs = if stage == TWINS {
        sf.twins()
    } else {
        sf.runs()
    };
    let ids: Vec<String> = members.iter().map(|m| m.index.to_string()).collect();
    let slowest = members
        .iter()
        .map(|m| m.estimated_seconds)
        .fold(0.0, f64::max);
    let largest = members
        .iter()
        .map(|m| m.estimated_memory_bytes)
        .max()
        .unwrap_or(0);
    let mut s = String::new();
    let _ = writeln!(s, "#!/bin/bash");
    let _ = writeln!(
        s,
        "# capsule sweep, stage `{stage}`, group {group}: {} member(s) with equal requests; written by `capsule sweep --plan slurm`.",
        members.len()
    );
    let _ = writeln!(
        s,
        "# Task i runs member i ({}): `capsule run` on its scene, or `capsule resume` when its folder",
        sf.plan().display()
    );
    let _ = writeln!(
        s,
        "# holds a run in progress. Submit again after a preemption, a time-out or scancel: finished"
    );
    let _ = writeln!(
        s,
        "# members exit at once, interrupted ones resume. A member that failed ({}) is not run",
        RunFolder::FAILED
    );
    let _ = writeln!(s, "# again until that file is removed.");
    let _ = writeln!(
        s,
        "# --time: {} x the slowest member's estimated {slowest:.0} s (at least {} min, rounded up).",
        o.time_factor, o.min_minutes
    );
    let _ = writeln!(
        s,
        "# --mem: {} x the largest member's estimated {} (rounded up to 64 MiB).",
        o.mem_factor,
        crate::app::resources::human(largest)
    );
    let _ = writeln!(s, "#SBATCH --job-name=capsule-{stage}");
    let _ = writeln!(s, "#SBATCH --array={}", ids.join(","));
    let _ = writeln!(s, "#SBATCH --ntasks=1");
    let _ = writeln!(s, "#SBATCH --cpus-per-task={}", first.cpus);
    let _ = writeln!(s, "#SBATCH --time={}", slurm_time(first.time_minutes));
    let _ = writeln!(s, "#SBATCH --mem={}M", first.mem_mib);
    let _ = writeln!(
        s,
        "#SBATCH --output={}/{stage}-%A_%a.out",
        sf.slurm_logs().display()
    );
    if let Some(p) = &o.partition {
        let _ = writeln!(s, "#SBATCH --partition={p}");
    }
    if let Some(a) = &o.account {
        let _ = writeln!(s, "#SBATCH --account={a}");
    }
    for x in &o.sbatch {
        let _ = writeln!(s, "#SBATCH {x}");
    }
    s.push_str("set -u\n");
    for m in &o.modules {
        let _ = writeln!(s, "module load {}", sh(m));
    }
    s.push_str("export RAYON_NUM_THREADS=\"${SLURM_CPUS_PER_TASK:-1}\"\n");
    let _ = writeln!(s, "CAPSULE={}", sh(capsule));
    s.push_str("case \"${SLURM_ARRAY_TASK_ID:-}\" in\n");
    for m in members {
        let _ = writeln!(
            s,
            "  {}) D={} ;; # {}",
            m.index,
            sh(&runs.join(&m.dir_name).display().to_string()),
            m.label.replace('\n', " ")
        );
    }
    s.push_str(
        "  *) echo \"array task ${SLURM_ARRAY_TASK_ID:-unset} is no member of this script\" >&2; exit 2 ;;\nesac\n",
    );
    let _ = writeln!(
        s,
        r#"if [ -e "$D/{summary}" ]; then echo "$D: finished already"; exit 0; fi
if [ -e "$D/{failed}" ]; then echo "$D: failed earlier (remove $D/{failed} to run it again):" >&2; cat "$D/{failed}" >&2; exit 1; fi
if [ -e "$D/{ckpt}" ] || [ -e "$D/{ts}" ]; then
  set -- resume --quiet "$D"
else
  set -- run --quiet "$D/{scene}" --out "$D"
fi
E="{logs}/{stage}-task$SLURM_ARRAY_TASK_ID.stderr"
echo "$(date -u +%FT%TZ) capsule $*"
"$CAPSULE" "$@" 2>"$E"
rc=$?
cat "$E" >&2
# Exit 1 is capsule's own error (bad input, unstable run, no room): the member failed, and its
# error goes to its folder for `capsule collect`. A signal (scancel, time-out) is no failure: the
# next submission resumes. A folder in use by another task is not this member's failure either.
if [ "$rc" = 1 ] && ! grep -q "in use by another capsule process" "$E"; then
  sed -n 's/^error: //p' "$E" >"$D/.{failed}.tmp-$$" && mv "$D/.{failed}.tmp-$$" "$D/{failed}"
fi
exit "$rc""#,
        summary = RunFolder::SUMMARY,
        failed = RunFolder::FAILED,
        ckpt = RunFolder::CHECKPOINT,
        ts = RunFolder::TIMESERIES,
        scene = RunFolder::SCENE,
        logs = sf.slurm_logs().display(),
    );
    s
}

fn write_exec(path: &Path, text: &str) -> Result<(), SweepError> {
    crate::io::atomic_write(path, text.as_bytes())
        .map_err(|e| SweepError::Output(format!("{}: {e}", path.display())))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755))
            .map_err(|e| SweepError::Output(format!("{}: {e}", path.display())))?;
    }
    Ok(())
}

/// Writes one stage: each member's `scene.toml` (a folder holding another scene is refused,
/// a finished run of the same scene is left as it is), the array scripts and the submit script.
fn write_stage(
    sf: &SweepFolder,
    stage: &str,
    planned: &[Planned],
    capsule: &str,
    o: &SlurmOptions,
) -> Result<(), SweepError> {
    let runs = if stage == TWINS {
        sf.twins()
    } else {
        sf.runs()
    };
    for p in planned {
        let dir = runs.join(&p.dir_name);
        let folder = RunFolder::new(&dir);
        match std::fs::read_to_string(folder.scene()) {
            Ok(t) if t == p.scene => continue,
            Ok(_) => {
                return Err(SweepError::Member {
                    label: p.label.clone(),
                    msg: format!(
                        "{} holds a run of another scene; nothing was changed",
                        dir.display()
                    ),
                })
            }
            Err(_) => {}
        }
        if let Some(f) = folder.foreign_file() {
            return Err(SweepError::Member {
                label: p.label.clone(),
                msg: format!("{} holds {f}, which is no run's file", dir.display()),
            });
        }
        std::fs::create_dir_all(&dir).map_err(|e| out_err(format!("{}: {e}", dir.display())))?;
        crate::io::atomic_write(&folder.scene(), p.scene.as_bytes())
            .map_err(|e| out_err(format!("{}: {e}", folder.scene().display())))?;
    }
    std::fs::create_dir_all(sf.slurm_logs())
        .map_err(|e| out_err(format!("{}: {e}", sf.slurm_logs().display())))?;
    let groups = planned.iter().map(|p| p.group).max().map_or(0, |g| g + 1);
    let mut submit = format!(
        "#!/bin/bash\n# Submits every job array of stage `{stage}` ({} member(s) in {groups} group(s) of equal requests).\n# Arguments go to each sbatch (e.g. --dependency=...). Submit again to resume after an interruption.\nset -euo pipefail\n",
        planned.len()
    );
    for g in 0..groups {
        let ms: Vec<&Planned> = planned.iter().filter(|p| p.group == g).collect();
        let path = sf.sbatch_script(stage, g);
        write_exec(&path, &sbatch_script(sf, stage, g, &ms, capsule, o))?;
        let _ = writeln!(submit, "sbatch \"$@\" {}", sh(&path.display().to_string()));
    }
    write_exec(&sf.submit_script(stage), &submit)
}

fn write_plan(sf: &SweepFolder, plan: &Plan) -> Result<(), SweepError> {
    let text = serde_json::to_string_pretty(plan).map_err(out_err)?;
    crate::io::atomic_write(&sf.plan(), text.as_bytes())
        .map_err(|e| out_err(format!("{}: {e}", sf.plan().display())))
}

/// Reads `plan.json`.
pub fn read_plan(out: &Path) -> Result<Plan, SweepError> {
    let sf = SweepFolder::new(out);
    let p = sf.plan();
    let text = std::fs::read_to_string(&p).map_err(|e| {
        out_err(format!(
            "{}: {e}; a cluster sweep is planned with `capsule sweep SWEEP.toml --out {} --plan slurm`",
            p.display(),
            out.display()
        ))
    })?;
    let plan: Plan =
        serde_json::from_str(&text).map_err(|e| out_err(format!("{}: {e}", p.display())))?;
    if plan.version != PLAN_VERSION {
        return Err(out_err(format!(
            "{}: plan version {}, this binary reads {PLAN_VERSION}",
            p.display(),
            plan.version
        )));
    }
    Ok(plan)
}

/// What a plan wrote: the plan and the submit command.
#[derive(Debug)]
pub struct Planning {
    /// The plan as written to `plan.json`.
    pub plan: Plan,
    /// The script that submits the members.
    pub submit: PathBuf,
}

/// `capsule sweep SWEEP.toml --out DIR --plan slurm`: plans the members for a Slurm job
/// array. `out` is made absolute (the scripts run elsewhere). Planning again over a plan of
/// the same sweep rewrites the scripts and leaves the runs alone.
pub fn plan(
    sweep_path: &Path,
    out: &Path,
    o: &SlurmOptions,
    quiet: bool,
) -> Result<Planning, SweepError> {
    o.validate()?;
    let sw = Sweep::read(sweep_path)?;
    let members = sw.members()?;
    let threads = o.threads.or(sw.threads_per_run).unwrap_or(1);
    std::fs::create_dir_all(out).map_err(|e| out_err(format!("{}: {e}", out.display())))?;
    let out = std::fs::canonicalize(out).map_err(|e| out_err(format!("{}: {e}", out.display())))?;
    let _lock = crate::io::lock_output_dir(&out).map_err(out_err)?;
    // The disk of the shared folder must hold every member's output; memory is the compute
    // node's, requested per task.
    let avail = crate::app::resources::Available {
        memory: None,
        memory_source: "the compute node's (requested per task)".into(),
        ..crate::app::resources::Available::here(&out)
    };
    super::fit_jobs_in(&members, 1, &avail)?;
    let capsule = match &o.capsule {
        Some(c) => c.display().to_string(),
        None => std::env::current_exe()
            .map_err(|e| out_err(format!("the path of this binary: {e}")))?
            .display()
            .to_string(),
    };
    let sf = SweepFolder::new(&out);
    if let Ok(old) = read_plan(&out) {
        let same = old
            .stages
            .iter()
            .find(|s| s.name == MEMBERS)
            .is_some_and(|s| {
                s.members.len() == members.len()
                    && s.members
                        .iter()
                        .zip(&members)
                        .all(|(p, m)| p.dir_name == m.dir_name)
            });
        if !same {
            return Err(out_err(format!(
                "{} holds the plan of another sweep ({}); choose another folder",
                out.display(),
                old.sweep
            )));
        }
    }
    if !quiet {
        eprintln!(
            "planning {} members for Slurm ({threads} lattice thread(s) each; timing {} coupled steps of each)",
            members.len(),
            o.time_steps
        );
    }
    let planned = plan_members(&members, threads, o, quiet)?;
    write_stage(&sf, MEMBERS, &planned, &capsule, o)?;
    let sweep = std::fs::canonicalize(sweep_path)
        .unwrap_or_else(|_| sweep_path.to_path_buf())
        .display()
        .to_string();
    let plan = Plan {
        version: PLAN_VERSION,
        sweep,
        twins: sw.twins,
        capsule,
        options: o.clone(),
        stages: vec![Stage {
            name: MEMBERS.into(),
            members: planned,
        }],
    };
    write_plan(&sf, &plan)?;
    Ok(Planning {
        plan,
        submit: sf.submit_script(MEMBERS),
    })
}

/// Where a planned member is.
#[derive(Clone, Debug, PartialEq)]
pub enum State {
    /// `summary.json` is there (of the planned scene).
    Finished,
    /// The error: from `failed.txt`, or a folder that holds another scene.
    Failed(String),
    /// A process holds its folder's lock.
    Running,
    /// A run in progress that no process holds: resubmit to resume. `true` when it has a
    /// checkpoint (else it restarts from step 0).
    Interrupted(bool),
    /// Nothing run yet (queued, or never submitted).
    NotStarted,
}

impl State {
    /// Finished or failed: the member will not change by itself.
    pub(crate) fn is_done(&self) -> bool {
        matches!(self, State::Finished | State::Failed(_))
    }
    fn describe(&self) -> String {
        match self {
            State::Finished => "finished".into(),
            State::Failed(e) => format!("FAILED: {e}"),
            State::Running => "still running".into(),
            State::Interrupted(true) => {
                "interrupted (a checkpoint, no process): submit again to resume".into()
            }
            State::Interrupted(false) => {
                "interrupted before its first checkpoint: submit again to restart it".into()
            }
            State::NotStarted => "not started (queued, or not submitted)".into(),
        }
    }
}

/// The state of one planned member in `dir`.
pub fn state_of(p: &Planned, dir: &Path) -> State {
    let f = RunFolder::new(dir);
    if f.is_finished() {
        return match std::fs::read_to_string(f.scene()) {
            Ok(s) if s == p.scene => State::Finished,
            _ => State::Failed(format!(
                "{} holds a finished run of a different scene",
                dir.display()
            )),
        };
    }
    if let Ok(e) = std::fs::read_to_string(f.failed()) {
        return State::Failed(e.trim().to_string());
    }
    if crate::io::is_locked(dir) {
        return State::Running;
    }
    if f.checkpoint().exists() {
        return State::Interrupted(true);
    }
    if f.timeseries().exists() {
        return State::Interrupted(false);
    }
    State::NotStarted
}

/// What `capsule collect` found and did.
#[derive(Debug)]
pub struct Collected {
    /// Each stage's members with their states, in plan order.
    pub states: Vec<(String, Vec<(String, State)>)>,
    /// The report's text, when one was written.
    pub report: Option<String>,
    /// Runs (members and twins) in the report that failed.
    pub failed: usize,
    /// Runs (members and twins) in the report.
    pub runs: usize,
    /// Members (and twins) not in the report because they have not finished.
    pub missing: Vec<String>,
    /// What to do next, if anything (submit the twins, resubmit the interrupted).
    pub next: Vec<String>,
}

/// The listing of `capsule collect`: one line per member.
pub fn listing(c: &Collected) -> String {
    let mut s = String::new();
    for (stage, ms) in &c.states {
        let done = ms.iter().filter(|(_, st)| *st == State::Finished).count();
        let _ = writeln!(s, "{stage}: {done} of {} finished", ms.len());
        for (label, st) in ms {
            let _ = writeln!(s, "  {label}: {}", st.describe());
        }
    }
    s
}

/// `capsule collect DIR`: the states of the planned members; with a complete set (or
/// `allow_incomplete`), the same report as the local executor. Plans the twins' stage when the
/// sweep asks for them and the members are complete.
pub fn collect(out: &Path, allow_incomplete: bool, quiet: bool) -> Result<Collected, SweepError> {
    use report::Row;
    let mut plan = read_plan(out)?;
    // Absolute: a twins' stage planned here writes scripts that run elsewhere.
    let out =
        &std::fs::canonicalize(out).map_err(|e| out_err(format!("{}: {e}", out.display())))?;
    let sf = SweepFolder::new(out);
    let _lock = crate::io::lock_output_dir(out).map_err(out_err)?;
    let stage_states = |stage: &Stage, runs: &Path| -> Vec<(String, State)> {
        stage
            .members
            .iter()
            .map(|p| (p.label.clone(), state_of(p, &runs.join(&p.dir_name))))
            .collect()
    };
    let members_stage = plan
        .stages
        .iter()
        .find(|s| s.name == MEMBERS)
        .cloned()
        .ok_or_else(|| out_err(format!("{}: no stage `{MEMBERS}`", sf.plan().display())))?;
    let mstates = stage_states(&members_stage, &sf.runs());
    let mut c = Collected {
        states: vec![(MEMBERS.into(), mstates.clone())],
        report: None,
        failed: 0,
        runs: 0,
        missing: Vec::new(),
        next: Vec::new(),
    };
    let scene_of = |p: &Planned| -> Result<Scene, SweepError> {
        Scene::from_toml(&p.scene).map_err(|e| SweepError::Member {
            label: p.label.clone(),
            msg: e.to_string(),
        })
    };
    let row_of = |p: &Planned, st: &State, runs: &Path| -> Result<Row, SweepError> {
        let failed = match st {
            State::Failed(e) => Some(e.clone()),
            _ => None,
        };
        Ok(Row::read(
            &p.label,
            &runs.join(&p.dir_name),
            &scene_of(p)?,
            failed,
        ))
    };
    let mut rows = Vec::new();
    for (p, (_, st)) in members_stage.members.iter().zip(&mstates) {
        if st.is_done() {
            rows.push(row_of(p, st, &sf.runs())?);
        } else {
            c.missing.push(format!("{} ({})", p.label, st.describe()));
        }
    }
    if mstates
        .iter()
        .any(|(_, s)| matches!(s, State::Interrupted(_) | State::NotStarted))
    {
        c.next.push(format!(
            "submit the members again to run the rest: {}",
            sf.submit_script(MEMBERS).display()
        ));
    }
    let ens = report::ensembles(&rows);
    let mut twin_rows = Vec::new();
    let mut notes = Vec::new();
    if plan.twins {
        if !c.missing.is_empty() {
            c.missing.push(
                "the artificial-viscosity twins (planned once every member has finished)".into(),
            );
        } else {
            let (tw, n) = report::twins(&rows, &ens);
            notes = n;
            let tm = twin_members(&tw)?;
            let planned_same = plan.stages.iter().find(|s| s.name == TWINS).filter(|s| {
                s.members.len() == tm.len()
                    && s.members
                        .iter()
                        .zip(&tm)
                        .all(|(p, m)| p.dir_name == m.dir_name)
            });
            let stage = match planned_same {
                Some(s) => s.clone(),
                None if tm.is_empty() => Stage {
                    name: TWINS.into(),
                    members: Vec::new(),
                },
                None => {
                    let threads = members_stage.members.first().map_or(1, |p| p.cpus);
                    if !quiet {
                        eprintln!("planning {} artificial-viscosity twins", tm.len());
                    }
                    let planned = plan_members(&tm, threads, &plan.options, quiet)?;
                    write_stage(&sf, TWINS, &planned, &plan.capsule, &plan.options)?;
                    let stage = Stage {
                        name: TWINS.into(),
                        members: planned,
                    };
                    plan.stages.retain(|s| s.name != TWINS);
                    plan.stages.push(stage.clone());
                    write_plan(&sf, &plan)?;
                    c.next.push(format!(
                        "the twins are planned: submit {} and collect again",
                        sf.submit_script(TWINS).display()
                    ));
                    stage
                }
            };
            let tstates = stage_states(&stage, &sf.twins());
            if tstates
                .iter()
                .any(|(_, s)| matches!(s, State::Interrupted(_)))
            {
                c.next.push(format!(
                    "submit the twins again to run the rest: {}",
                    sf.submit_script(TWINS).display()
                ));
            }
            for ((t, p), (_, st)) in tw.into_iter().zip(&stage.members).zip(&tstates) {
                if st.is_done() {
                    twin_rows.push((t, row_of(p, st, &sf.twins())?));
                } else {
                    c.missing.push(format!("{} ({})", p.label, st.describe()));
                }
            }
            c.states.push((TWINS.into(), tstates));
        }
    }
    if !c.missing.is_empty() && !allow_incomplete {
        return Err(SweepError::Incomplete {
            listing: listing(&c),
            missing: c.missing.clone(),
            next: c.next.clone(),
        });
    }
    c.failed = rows
        .iter()
        .chain(twin_rows.iter().map(|(_, r)| r))
        .filter(|r| r.failed.is_some())
        .count();
    c.runs = rows.len() + twin_rows.len();
    c.report = Some(
        report::write(out, &rows, &ens, &twin_rows, &notes, &c.missing)
            .map_err(SweepError::Output)?,
    );
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_round_up_with_their_factors() {
        let o = SlurmOptions::default();
        // 100 s x 3 = 5 min; 1 s is lifted to the 5-minute floor; 70 min -> 90 (half hours).
        assert_eq!(requests(100.0, 1 << 20, &o).0, 5);
        assert_eq!(requests(1.0, 1 << 20, &o).0, 5);
        assert_eq!(requests(101.0, 1 << 20, &o).0, 10);
        assert_eq!(requests(1400.0, 1 << 20, &o).0, 90);
        assert_eq!(round_minutes(601.0), 720);
        // 1.5 x 100 MiB = 150 MiB -> 192 MiB.
        assert_eq!(requests(1.0, 100 << 20, &o).1, 192);
        assert_eq!(slurm_time(5), "0-00:05:00");
        assert_eq!(slurm_time(1530), "1-01:30:00");
        let mut bad = o.clone();
        bad.time_factor = 0.5;
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("--time-factor 0.5"));
        let mut bad = o.clone();
        bad.partition = Some("a b".into());
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("--partition"));
        let mut bad = o;
        bad.sbatch = vec!["qos=x".into()];
        assert!(bad.validate().unwrap_err().to_string().contains("--sbatch"));
    }

    #[test]
    fn the_script_of_a_group_names_its_members_and_requests() {
        let sf = SweepFolder::new("/c/sweep");
        let p = |index, dir: &str| Planned {
            index,
            label: format!("V={index}"),
            dir_name: dir.into(),
            scene: String::new(),
            steps: 100,
            estimated_seconds: 40.0 * index as f64,
            estimated_memory_bytes: 30 << 20,
            time_minutes: 10,
            mem_mib: 64,
            cpus: 2,
            group: 1,
        };
        let (a, b) = (p(0, "V-0-aa"), p(2, "V-2-bb"));
        let o = SlurmOptions {
            partition: Some("short".into()),
            account: Some("proj42".into()),
            modules: vec!["rust/1.89".into()],
            sbatch: vec!["--qos=normal".into()],
            ..Default::default()
        };
        let s = sbatch_script(&sf, MEMBERS, 1, &[&a, &b], "/opt/capsule", &o);
        for want in [
            "#SBATCH --array=0,2\n",
            "#SBATCH --cpus-per-task=2\n",
            "#SBATCH --time=0-00:10:00\n",
            "#SBATCH --mem=64M\n",
            "#SBATCH --partition=short\n",
            "#SBATCH --account=proj42\n",
            "#SBATCH --qos=normal\n",
            "#SBATCH --output=/c/sweep/slurm/logs/members-%A_%a.out\n",
            "module load 'rust/1.89'\n",
            "CAPSULE='/opt/capsule'\n",
            "  2) D='/c/sweep/runs/V-2-bb' ;; # V=2\n",
            "3 x the slowest member's estimated 80 s",
            "set -- resume --quiet \"$D\"",
            "set -- run --quiet \"$D/scene.toml\" --out \"$D\"",
            "[ -e \"$D/checkpoint.bin\" ]",
            "\"$D/failed.txt\"",
        ] {
            assert!(s.contains(want), "missing {want:?} in\n{s}");
        }
        assert!(!s.contains("  1) "), "task 1 is in another group");
    }
}
