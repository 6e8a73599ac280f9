//! Ensembles (`capsule sweep SWEEP.toml --out DIR`): a base scene, the keys to vary, and the
//! runs of their Cartesian product, several at a time.
//!
//! ```toml
//! base = "default.toml"          # the base scene, relative to this file
//! jobs = 2                       # runs at once (default: the machine's cores)
//! threads_per_run = 1            # lattice threads of each run (default: cores / jobs)
//! twins = true                   # also run the artificial-viscosity twins (Figs. 6-7)
//! one_v = 1.0                    # optional: only the runs at eta = 0 and at V = 1.0 (the
//!                                # paper's design of Figs. 6-7; needs physics.V and eta varied)
//! [set]                          # fixed overrides of the base scene, `section.key` paths
//! "physics.Ca" = 0.05
//! [vary]                         # lists, or ranges {from, to, num, spacing = "linear"|"log"}
//! "physics.V" = [0.2, 1.0, 5.0]
//! "physics.eta" = [0.0, 5.0, 10.0]
//! ```
//!
//! Each run has its own folder `DIR/runs/<label>-<key>`, where the key is the hash of the
//! resolved scene: a finished run (its `summary.json` is there) is not run again, an
//! interrupted one resumes from its checkpoint, a failed one leaves `failed.txt` with the
//! error and the others go on. Results do not depend on `jobs` or `threads_per_run` (the
//! lattice step is bitwise independent of the thread count).

use crate::app::run::{self, RunOptions};
use crate::io::checkpoint::scene_key;
use crate::io::RunFolder;
use crate::scene::Scene;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

pub mod cluster;
pub mod report;

/// A sweep file that cannot be used, in words that name the key.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The sweep file cannot be read or does not parse.
    #[error("{path}: {msg}")]
    File {
        /// The sweep file.
        path: String,
        /// What is wrong with it.
        msg: String,
    },
    /// A key under `[set]` or `[vary]` that names no scene field or has unusable values.
    #[error("sweep key `{key}`: {msg}")]
    Key {
        /// The key as `section.key`.
        key: String,
        /// What is wrong with it.
        msg: String,
    },
    /// No key under `[vary]` has two or more values.
    #[error(
        "the sweep varies nothing: give at least one key under [vary] with two or more values"
    )]
    NothingVaries,
    /// One run's resolved scene is invalid or cannot be planned.
    #[error("run {label}: {msg}")]
    Member {
        /// The run's label (its varied values).
        label: String,
        /// What is wrong with it.
        msg: String,
    },
    /// The report or the cluster plan cannot be written.
    #[error("{0}")]
    Output(String),
    /// `collect` found members that have not finished.
    #[error(
        "{} run(s) have not finished, so no report was written (collect again when they have, or pass --allow-incomplete to fit what there is and name the missing on the report):\n{listing}{}",
        .missing.len(),
        .next.iter().map(|n| format!("next: {n}\n")).collect::<String>()
    )]
    Incomplete {
        /// Every member's state, one per line.
        listing: String,
        /// The members (and twins) that have not finished.
        missing: Vec<String>,
        /// What to do next.
        next: Vec<String>,
    },
}

/// A parsed sweep file.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The base scene as a TOML table (with `[set]` applied).
    pub base: toml::Table,
    /// The varied keys (`section.key`) and their values, in file order.
    pub vary: Vec<(String, Vec<toml::Value>)>,
    pub(crate) jobs: Option<usize>,
    pub(crate) threads_per_run: Option<usize>,
    pub(crate) twins: bool,
    /// `one_v = V`: only the paper's sampling design of Figs. 6–7 (§4.2) out of the grid,
    /// the runs at η = 0 and those at this V (5 of a 3 × 3 grid's 9).
    pub(crate) one_v: Option<f64>,
}

/// One run of a sweep.
#[derive(Clone, Debug)]
pub struct Member {
    /// The varied values, e.g. `V=0.2 eta=5`.
    pub label: String,
    /// The base scene with `[set]` and this run's varied values applied, validated.
    pub scene: Scene,
    /// `<label>-<first 8 hex digits of the scene key>`.
    pub dir_name: String,
}

/// How one run ended.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Status {
    /// Run (or resumed) to the end in this invocation.
    Finished,
    /// Found finished; not run again.
    Reused,
    /// Failed, now or in an earlier invocation: the error.
    Failed(String),
}

fn key_err(key: &str, msg: impl Into<String>) -> SweepError {
    SweepError::Key {
        key: key.into(),
        msg: msg.into(),
    }
}

/// Sets `section.key` in a scene table.
pub(crate) fn set_path(t: &mut toml::Table, path: &str, v: toml::Value) -> Result<(), SweepError> {
    let (sec, key) = path
        .split_once('.')
        .ok_or_else(|| key_err(path, "must be `section.key`, e.g. `physics.V`"))?;
    let entry = t
        .entry(sec.to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let tab = entry
        .as_table_mut()
        .ok_or_else(|| key_err(path, format!("`{sec}` is not a table in the base scene")))?;
    tab.insert(key.to_string(), v);
    Ok(())
}

fn values_of(key: &str, v: &toml::Value) -> Result<Vec<toml::Value>, SweepError> {
    match v {
        toml::Value::Array(a) => Ok(a.clone()),
        toml::Value::Table(r) => {
            let num = |k: &str| -> Result<f64, SweepError> {
                match r.get(k) {
                    Some(toml::Value::Float(x)) => Ok(*x),
                    Some(toml::Value::Integer(i)) => Ok(*i as f64),
                    _ => Err(key_err(key, format!("a range needs a number `{k}`"))),
                }
            };
            for k in r.keys() {
                if !["from", "to", "num", "spacing"].contains(&k.as_str()) {
                    return Err(key_err(key, format!("unknown range field `{k}`")));
                }
            }
            let (from, to) = (num("from")?, num("to")?);
            let n = match r.get("num") {
                Some(toml::Value::Integer(i)) if *i >= 2 && *i <= 1000 => *i as usize,
                _ => return Err(key_err(key, "a range needs an integer `num` in 2..=1000")),
            };
            let log = match r.get("spacing").and_then(|s| s.as_str()) {
                None | Some("linear") => false,
                Some("log") => {
                    if !(from > 0.0 && to > 0.0) {
                        return Err(key_err(key, "a log range needs from, to > 0"));
                    }
                    true
                }
                Some(s) => return Err(key_err(key, format!("spacing `{s}`: linear or log"))),
            };
            Ok((0..n)
                .map(|i| {
                    let s = i as f64 / (n - 1) as f64;
                    let x = if log {
                        (from.ln() + s * (to.ln() - from.ln())).exp()
                    } else {
                        from + s * (to - from)
                    };
                    // Round to 12 significant digits so that a range's labels stay short.
                    toml::Value::Float(format!("{x:.12e}").parse().unwrap())
                })
                .collect())
        }
        _ => Err(key_err(key, "a list of values or a range table")),
    }
}

impl Sweep {
    /// Parses a sweep file; its `base` is read relative to the file.
    pub fn read(path: &Path) -> Result<Sweep, SweepError> {
        let text = std::fs::read_to_string(path).map_err(|e| SweepError::File {
            path: path.display().to_string(),
            msg: e.to_string(),
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Sweep::parse(&text, dir).map_err(|e| match e {
            SweepError::File { path: p, msg } if p == "<sweep>" => SweepError::File {
                path: path.display().to_string(),
                msg,
            },
            e => e,
        })
    }

    /// Parses sweep text; `base` is read relative to `dir`.
    pub fn parse(text: &str, dir: &Path) -> Result<Sweep, SweepError> {
        let file = |msg: String| SweepError::File {
            path: "<sweep>".into(),
            msg,
        };
        let t: toml::Table = toml::from_str(text).map_err(|e| file(e.to_string()))?;
        for k in t.keys() {
            if ![
                "base",
                "jobs",
                "threads_per_run",
                "twins",
                "one_v",
                "set",
                "vary",
            ]
            .contains(&k.as_str())
            {
                return Err(key_err(
                    k,
                    "unknown sweep key (base, jobs, threads_per_run, twins, one_v, [set], [vary])",
                ));
            }
        }
        let mut base: toml::Table = match t.get("base") {
            Some(toml::Value::String(b)) => {
                let p = dir.join(b);
                let s = std::fs::read_to_string(&p).map_err(|e| SweepError::File {
                    path: p.display().to_string(),
                    msg: e.to_string(),
                })?;
                toml::from_str(&s).map_err(|e| SweepError::File {
                    path: p.display().to_string(),
                    msg: e.to_string(),
                })?
            }
            None => toml::Table::new(),
            Some(_) => return Err(key_err("base", "a path string")),
        };
        let count = |k: &str| -> Result<Option<usize>, SweepError> {
            match t.get(k) {
                None => Ok(None),
                Some(toml::Value::Integer(i)) if *i >= 1 && *i <= 256 => Ok(Some(*i as usize)),
                Some(_) => Err(key_err(k, "an integer in 1..=256")),
            }
        };
        let (jobs, threads_per_run) = (count("jobs")?, count("threads_per_run")?);
        let twins = match t.get("twins") {
            None => false,
            Some(toml::Value::Boolean(b)) => *b,
            Some(_) => return Err(key_err("twins", "true or false")),
        };
        if let Some(s) = t.get("set") {
            let s = s.as_table().ok_or_else(|| key_err("set", "a table"))?;
            for (k, v) in s {
                set_path(&mut base, k, v.clone())?;
            }
        }
        let mut vary = Vec::new();
        if let Some(v) = t.get("vary") {
            let v = v.as_table().ok_or_else(|| key_err("vary", "a table"))?;
            for (k, vals) in v {
                let vals = values_of(k, vals)?;
                if vals.is_empty() {
                    return Err(key_err(k, "no values"));
                }
                set_path(&mut base.clone(), k, vals[0].clone())?;
                vary.push((k.clone(), vals));
            }
        }
        if vary.iter().all(|(_, v)| v.len() < 2) {
            return Err(SweepError::NothingVaries);
        }
        let one_v = match t.get("one_v") {
            None => None,
            Some(v) => {
                let need = "a value of V in [vary] \"physics.V\", with 0.0 among [vary] \"physics.eta\" (the runs at eta = 0 and at this V)";
                let num = |v: &toml::Value| v.as_float().or(v.as_integer().map(|i| i as f64));
                let has = |key: &str, x: f64| {
                    vary.iter()
                        .any(|(k, vals)| k == key && vals.iter().any(|v| num(v) == Some(x)))
                };
                match num(v) {
                    Some(x) if has("physics.V", x) && has("physics.eta", 0.0) => Some(x),
                    _ => return Err(key_err("one_v", need)),
                }
            }
        };
        Ok(Sweep {
            base,
            vary,
            jobs,
            threads_per_run,
            twins,
            one_v,
        })
    }

    /// The runs: the Cartesian product of the varied values (the first key varies slowest),
    /// each scene parsed and validated, so a bad value is refused before any run starts.
    pub fn members(&self) -> Result<Vec<Member>, SweepError> {
        let mut combos: Vec<Vec<(String, toml::Value)>> = vec![Vec::new()];
        for (k, vals) in &self.vary {
            combos = combos
                .into_iter()
                .flat_map(|c| {
                    vals.iter().map(move |v| {
                        let mut c = c.clone();
                        c.push((k.clone(), v.clone()));
                        c
                    })
                })
                .collect();
        }
        combos
            .into_iter()
            .map(|c| {
                let mut t = self.base.clone();
                for (k, v) in &c {
                    set_path(&mut t, k, v.clone())?;
                }
                let label = c
                    .iter()
                    .map(|(k, v)| format!("{}={}", k.rsplit('.').next().unwrap(), v))
                    .collect::<Vec<_>>()
                    .join(" ");
                member(label, &t)
            })
            .filter(|m| match (m, self.one_v) {
                (Ok(m), Some(v)) => m.scene.physics.eta == 0.0 || m.scene.physics.v == v,
                _ => true,
            })
            .collect()
    }
}

/// A member from a label and a scene table (parsed and validated).
pub(crate) fn member(label: String, t: &toml::Table) -> Result<Member, SweepError> {
    let text = toml::to_string(t).map_err(|e| SweepError::Output(e.to_string()))?;
    let scene = Scene::from_toml(&text).map_err(|e| SweepError::Member {
        label: label.clone(),
        msg: e.to_string(),
    })?;
    scene.validate().map_err(|e| SweepError::Member {
        label: label.clone(),
        msg: e.to_string(),
    })?;
    let key = scene_key(&scene.to_toml());
    let slug: String = label
        .chars()
        .map(|c| match c {
            ' ' => '_',
            '=' => '-',
            c if c.is_ascii_alphanumeric() || c == '.' || c == '-' || c == '_' => c,
            _ => '~',
        })
        .collect();
    let hex = key.trim_start_matches("xxh64:");
    Ok(Member {
        dir_name: format!("{slug}-{}", &hex[..8]),
        label,
        scene,
    })
}

/// How many runs at once and how many lattice threads each: `jobs` defaults to the cores
/// (at most the number of runs), `threads_per_run` to cores / jobs.
pub(crate) fn plan(
    sweep_jobs: Option<usize>,
    sweep_threads: Option<usize>,
    runs: usize,
) -> (usize, usize) {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = sweep_jobs.unwrap_or(cores).clamp(1, runs.max(1));
    let threads = sweep_threads.unwrap_or((cores / jobs).max(1));
    (jobs, threads)
}

/// Memory and disk of the members against this machine, before anything is written: a member
/// that does not fit alone is refused naming it and the fields; all members' outputs must fit
/// the disk together; `jobs` is lowered until that many of the largest members fit in memory
/// at once. Returns the jobs and, when memory lowered them, a sentence saying so.
pub(crate) fn fit_jobs(
    members: &[Member],
    jobs: usize,
    out: &Path,
) -> Result<(usize, Option<String>), SweepError> {
    fit_jobs_in(members, jobs, &crate::app::resources::Available::here(out))
}

/// [`fit_jobs`] against given resources.
pub(crate) fn fit_jobs_in(
    members: &[Member],
    jobs: usize,
    avail: &crate::app::resources::Available,
) -> Result<(usize, Option<String>), SweepError> {
    use crate::app::resources::{self, human};
    let mut largest = 0u64;
    let mut disk = 0u64;
    for m in members {
        let u = m.scene.lattice_units().map_err(|e| SweepError::Member {
            label: m.label.clone(),
            msg: e.to_string(),
        })?;
        let e = resources::estimate(&m.scene, &u, crate::app::run::storage_of(&m.scene));
        e.check(avail).map_err(|e| SweepError::Member {
            label: m.label.clone(),
            msg: e.to_string(),
        })?;
        largest = largest.max(e.memory());
        disk = disk.saturating_add(e.disk());
    }
    if let Some(free) = avail.disk {
        if disk > free {
            return Err(SweepError::Output(format!(
                "the {} runs need {} of disk together but {} is available ({}); fewer members, or a lower output.vtk_every_kt / output.sample_every_kt",
                members.len(),
                human(disk),
                human(free),
                avail.disk_source
            )));
        }
    }
    match avail.memory {
        Some(mem) if largest > 0 && jobs as u64 * largest > mem => {
            let fit = ((mem / largest) as usize).clamp(1, jobs);
            Ok((
                fit,
                Some(format!(
                    "{fit} run(s) at a time instead of {jobs}: each needs up to {} of memory and {} is available ({})",
                    human(largest),
                    human(mem),
                    avail.memory_source
                )),
            ))
        }
        _ => Ok((jobs, None)),
    }
}

/// Runs (or reuses) every member in `dir`, `jobs` at a time with `threads` lattice threads
/// each; returns each member's status in member order. Progress goes to stderr unless quiet.
pub(crate) fn run_members(
    members: &[Member],
    dir: &Path,
    jobs: usize,
    threads: usize,
    quiet: bool,
) -> Result<Vec<Status>, SweepError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| SweepError::Output(format!("{}: {e}", dir.display())))?;
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Status>>> = Mutex::new(vec![None; members.len()]);
    let n = members.len();
    let t0 = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1) {
            s.spawn(|| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads.max(1))
                    .build()
                    .expect("a thread pool");
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if i >= n {
                        break;
                    }
                    let m = &members[i];
                    let rdir = dir.join(&m.dir_name);
                    let started = Instant::now();
                    let st = pool.install(|| run_one(m, &rdir));
                    let k = done.fetch_add(1, Ordering::SeqCst) + 1;
                    if !quiet {
                        let what = match &st {
                            Status::Finished => {
                                format!("finished in {:.0} s", started.elapsed().as_secs_f64())
                            }
                            Status::Reused => "already finished".to_string(),
                            Status::Failed(e) => format!("FAILED: {e}"),
                        };
                        eprintln!(
                            "[{k}/{n}, {:.0} s] {}: {what}",
                            t0.elapsed().as_secs_f64(),
                            m.label
                        );
                    }
                    results.lock().unwrap()[i] = Some(st);
                }
            });
        }
    });
    Ok(results
        .into_inner()
        .unwrap()
        .into_iter()
        .map(|s| s.expect("every member ran"))
        .collect())
}

/// One member: reuse, resume, or run ([`run::complete`]); a failure is written to
/// `failed.txt` (not into a folder holding a finished run of another scene).
fn run_one(m: &Member, rdir: &Path) -> Status {
    let folder = RunFolder::new(rdir);
    let failed = folder.failed();
    if !folder.is_finished() {
        if let Ok(e) = std::fs::read_to_string(&failed) {
            return Status::Failed(e.trim().to_string());
        }
    }
    let opts = RunOptions {
        quiet: true,
        ..Default::default()
    };
    match run::complete(&m.scene, rdir, &opts) {
        Ok(run::Completed::Reused) => Status::Reused,
        Ok(run::Completed::Ran) => Status::Finished,
        Err(e) => {
            let msg = e.to_string();
            if !folder.is_finished() {
                let _ = crate::io::atomic_write(&failed, msg.as_bytes());
            }
            Status::Failed(msg)
        }
    }
}

/// What `capsule sweep` did: the report text and how many runs failed.
pub struct SweepOutcome {
    /// The report's Markdown (what `ensemble.md` holds).
    pub report: String,
    /// Runs (members and twins) that failed.
    pub failed: usize,
    /// Runs (members and twins) in the report.
    pub runs: usize,
}

/// `capsule sweep`: runs (or reuses) the members, fits, runs the artificial-viscosity twins
/// when asked, and writes the report ([`report`]) into `out`.
pub fn sweep(path: &Path, out: &Path, quiet: bool) -> Result<SweepOutcome, SweepError> {
    use self::report::Row;
    let sw = Sweep::read(path)?;
    let members = sw.members()?;
    let (jobs, threads) = plan(sw.jobs, sw.threads_per_run, members.len());
    let (jobs, limited) = fit_jobs(&members, jobs, out)?;
    // One sweep per folder at a time: a second one is refused here, not run by run.
    std::fs::create_dir_all(out)
        .map_err(|e| SweepError::Output(format!("{}: {e}", out.display())))?;
    let _lock = crate::io::lock_output_dir(out).map_err(|e| SweepError::Output(e.to_string()))?;
    if !quiet {
        eprintln!(
            "sweep {}: {} runs, {jobs} at a time with {threads} lattice thread(s) each, in {}",
            path.display(),
            members.len(),
            runs_dir(out).display()
        );
        if let Some(l) = &limited {
            eprintln!("sweep: {l}");
        }
    }
    let status = run_members(&members, &runs_dir(out), jobs, threads, quiet)?;
    let row = |m: &Member, s: &Status, dir: &Path| {
        let failed = match s {
            Status::Failed(e) => Some(e.clone()),
            _ => None,
        };
        Row::read(&m.label, &dir.join(&m.dir_name), &m.scene, failed)
    };
    let rows: Vec<Row> = members
        .iter()
        .zip(&status)
        .map(|(m, s)| row(m, s, &runs_dir(out)))
        .collect();
    let ens = report::ensembles(&rows);
    let mut twin_rows = Vec::new();
    let mut notes = Vec::new();
    if sw.twins {
        let (tw, n) = report::twins(&rows, &ens);
        notes = n;
        let tm = twin_members(&tw)?;
        if !quiet && !tm.is_empty() {
            eprintln!("artificial-viscosity twins: {} runs", tm.len());
        }
        let (jobs, threads) = plan(sw.jobs, sw.threads_per_run, tm.len());
        let (jobs, _) = fit_jobs(&tm, jobs, out)?;
        let ts = run_members(&tm, &twins_dir(out), jobs, threads, quiet)?;
        for ((t, m), s) in tw.into_iter().zip(&tm).zip(&ts) {
            twin_rows.push((t, row(m, s, &twins_dir(out))));
        }
    }
    let failed = rows
        .iter()
        .chain(twin_rows.iter().map(|(_, r)| r))
        .filter(|r| r.failed.is_some())
        .count();
    let report =
        report::write(out, &rows, &ens, &twin_rows, &notes, &[]).map_err(SweepError::Output)?;
    Ok(SweepOutcome {
        report,
        failed,
        runs: rows.len() + twin_rows.len(),
    })
}

/// The artificial-viscosity twins as members (their label names the run they mirror).
pub(crate) fn twin_members(tw: &[report::Twin]) -> Result<Vec<Member>, SweepError> {
    tw.iter()
        .map(|t| {
            let table: toml::Table = toml::from_str(&t.scene.to_toml())
                .map_err(|e| SweepError::Output(e.to_string()))?;
            member(
                format!(
                    "twin_{}({}) of {}: V*={:.4}",
                    if t.which == report::Which::Response {
                        "s"
                    } else {
                        "r"
                    },
                    t.definition,
                    t.of,
                    t.v_star
                ),
                &table,
            )
        })
        .collect()
}

/// The folder of a sweep's twins.
pub(crate) fn twins_dir(out: &Path) -> PathBuf {
    out.join("twins")
}

/// The folder of a sweep's runs.
pub fn runs_dir(out: &Path) -> PathBuf {
    out.join("runs")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jobs_fit_in_memory_and_a_member_too_large_is_named() {
        use crate::app::resources::Available;
        let d = Path::new(".");
        let s = Sweep::parse("[vary]\n\"capsule.radius\" = [8.0, 10.0]\n", d).unwrap();
        let m = s.members().unwrap();
        let avail = |mem: u64| Available {
            memory: Some(mem),
            memory_source: "test".into(),
            disk: Some(1 << 40),
            disk_source: "test".into(),
        };
        let need = |i: usize| {
            let u = m[i].scene.lattice_units().unwrap();
            crate::app::resources::estimate(
                &m[i].scene,
                &u,
                crate::app::run::storage_of(&m[i].scene),
            )
            .memory()
        };
        let (small, large) = (need(0), need(1));
        assert!(small < large);
        assert_eq!(fit_jobs_in(&m, 2, &avail(2 * large)).unwrap(), (2, None));
        let (jobs, why) = fit_jobs_in(&m, 2, &avail(2 * large - 1)).unwrap();
        assert_eq!(jobs, 1);
        assert!(why.unwrap().contains("1 run(s) at a time instead of 2"));
        let e = fit_jobs_in(&m, 2, &avail(large - 1))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("run radius=10") && e.contains("capsule.radius, domain.size_radii"),
            "{e}"
        );
    }

    #[test]
    fn product_ranges_and_refusals() {
        let d = Path::new(".");
        let s = Sweep::parse(
            "[set]\n\"capsule.radius\" = 4.0\n[vary]\n\"physics.V\" = [0.5, 2.0]\n\"physics.eta\" = {from = 1.0, to = 100.0, num = 3, spacing = \"log\"}\n",
            d,
        )
        .unwrap();
        let m = s.members().unwrap();
        assert_eq!(m.len(), 6);
        assert_eq!(m[0].label, "V=0.5 eta=1.0");
        assert_eq!(m[4].scene.physics.eta, 10.0);
        assert_eq!(m[5].scene.physics.v, 2.0);
        assert!(m.iter().all(|x| x.scene.capsule.radius == 4.0));
        let names: std::collections::HashSet<_> = m.iter().map(|x| &x.dir_name).collect();
        assert_eq!(names.len(), 6);
        assert!(matches!(
            Sweep::parse("[vary]\n\"physics.V\" = [2.0]\n", d),
            Err(SweepError::NothingVaries)
        ));
        let e = Sweep::parse("[vary]\n\"physics.V\" = [1.0, -2.0]\n", d)
            .unwrap()
            .members()
            .unwrap_err()
            .to_string();
        assert!(e.contains("V=-2.0") && e.contains("V"), "{e}");
        let e = Sweep::parse("[vary]\nV = [1.0, 2.0]\n", d)
            .unwrap_err()
            .to_string();
        assert!(e.contains("`V`") && e.contains("section.key"), "{e}");
        let e = Sweep::parse("jobz = 2\n[vary]\n\"physics.V\" = [1.0, 2.0]\n", d)
            .unwrap_err()
            .to_string();
        assert!(e.contains("jobz"), "{e}");
    }
}
