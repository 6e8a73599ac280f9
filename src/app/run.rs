//! Running a scene to the end with its outputs: the time series, checkpoints, ParaView files,
//! a progress bar (or log lines when stderr is not a terminal), the summary and the D_xy(kt)
//! plot. `run` starts a new output folder; `resume` continues from its last checkpoint and
//! ends byte-identical to a run that was never interrupted.
//!
//! The folder's files are named in one place, [`RunFolder`].

use crate::analysis::fits;
use crate::io::{
    self, checkpoint,
    timeseries::{Existing, Field, TimeSeries},
    vtk, RunFolder, COLUMNS,
};
use crate::report::plot::{Plot, Series};
use crate::report::reference;
use crate::scene::Scene;
use crate::sim::{
    Cadence, Cost, Event, Observer, Sample, SimError, Simulation, Snapshot, Stability,
};
use crate::Real;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// A run failed: what happened, in words that name the file, field or step.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The simulation stopped: bad input, an unstable step, or an observer's failure.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A file of the run folder could not be used.
    #[error("{0}")]
    Output(String),
}

fn out_err(e: impl std::fmt::Display) -> RunError {
    RunError::Output(e.to_string())
}

/// An observer's file error, as the run loop carries it.
fn obs_err(e: impl std::fmt::Display) -> SimError {
    SimError::Observer(e.to_string())
}

fn key_of(scene: &Scene) -> String {
    checkpoint::scene_key(&scene.to_toml())
}

fn row(s: &Sample) -> [Field<'_>; 11] {
    [
        Field::Int(s.step),
        Field::Real(s.kt),
        Field::Text(s.phase.name()),
        Field::Real(s.d_xy),
        Field::Real(s.theta),
        Field::Real(s.volume),
        Field::Real(s.area),
        Field::Real(s.centroid[0]),
        Field::Real(s.centroid[1]),
        Field::Real(s.centroid[2]),
        Field::Real(s.max_node_speed),
    ]
}

/// How a scene's lattice stores its populations (for the memory estimate).
pub fn storage_of(scene: &Scene) -> crate::app::resources::Storage {
    use crate::lbm::{Precision, StreamPattern};
    let (precision, stream) = scene.numerics.lattice_storage();
    crate::app::resources::Storage {
        arrays: match stream {
            StreamPattern::InPlace => 1,
            StreamPattern::TwoArray => 2,
        },
        bytes_per_value: match precision {
            Precision::F64 => 8,
            Precision::F32 | Precision::F32Math => 4,
        },
    }
}

/// Options of a run that are not part of the scene (they do not change its result).
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Stop (as if killed) after this many steps of this invocation: for tests of resume.
    pub stop_after: Option<u64>,
    /// No progress output.
    pub quiet: bool,
}

/// Starts a new run of `scene` in `out`.
pub fn run(scene: &Scene, out: &Path, opts: &RunOptions) -> Result<PathBuf, RunError> {
    scene.validate().map_err(SimError::from)?;
    // Refused before the folder is made or the lattice allocated when it does not fit.
    crate::app::resources::preflight(scene, storage_of(scene), out)
        .map_err(|e| RunError::Output(e.to_string()))?;
    let folder = RunFolder::new(out);
    // Before anything is written (the folder's lock file included).
    if let Some(f) = folder.foreign_file() {
        return Err(RunError::Output(format!(
            "{} is not empty and does not hold a run ({f} is no run's file); nothing was changed. Choose a new or empty folder",
            out.display()
        )));
    }
    if let Ok(text) = std::fs::read_to_string(folder.scene()) {
        if text != scene.to_toml() {
            return Err(RunError::Output(format!(
                "{} holds a run of another scene (its {} differs from this one); nothing was changed. Choose another folder",
                out.display(),
                RunFolder::SCENE
            )));
        }
    }
    io::ensure_output_dir(out, RunFolder::SUMMARY).map_err(out_err)?;
    let _lock = io::lock_output_dir(out).map_err(out_err)?;
    if folder.checkpoint().exists() || folder.timeseries().exists() {
        return Err(RunError::Output(format!(
            "{} already holds a run in progress; continue it with `capsule resume {}`",
            out.display(),
            out.display()
        )));
    }
    let sim = Simulation::new(scene)?;
    io::atomic_write(&folder.scene(), scene.to_toml().as_bytes()).map_err(out_err)?;
    let ts =
        TimeSeries::create(&folder.timeseries(), &COLUMNS, Existing::Refuse).map_err(out_err)?;
    drive(sim, ts, Vec::new(), 0.0, out, opts)
}

/// How [`complete`] brought a run to its end.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Completed {
    /// A finished run of the same scene was there; nothing was run.
    Reused,
    /// Run, or resumed, to the end now.
    Ran,
}

/// Brings the run of `scene` in `out` to its end, as a sweep does for each member: a finished
/// run of the same scene is reused, an interrupted one resumed from its checkpoint (ending
/// byte-identical to a run never interrupted), one killed before its first checkpoint started
/// again. A finished or resumable run of another scene is an error and nothing is changed.
pub fn complete(scene: &Scene, out: &Path, opts: &RunOptions) -> Result<Completed, RunError> {
    let folder = RunFolder::new(out);
    let other = || std::fs::read_to_string(folder.scene()).is_ok_and(|t| t != scene.to_toml());
    if folder.is_finished() || folder.checkpoint().exists() {
        if other() {
            let what = if folder.is_finished() {
                "finished"
            } else {
                "resumable"
            };
            return Err(RunError::Output(format!(
                "{} holds a {what} run of a different scene",
                out.display()
            )));
        }
        if folder.is_finished() {
            return Ok(Completed::Reused);
        }
        return resume(out, opts).map(|_| Completed::Ran);
    }
    // Killed before its first checkpoint: start again.
    for f in [folder.timeseries(), folder.scene()] {
        let _ = std::fs::remove_file(f);
    }
    run(scene, out, opts).map(|_| Completed::Ran)
}

/// Continues the run in `out` from its checkpoint; without one (killed before its first),
/// from step 0. A temp file left by a kill mid-write is removed.
pub fn resume(out: &Path, opts: &RunOptions) -> Result<PathBuf, RunError> {
    let folder = RunFolder::new(out);
    if folder.is_finished() {
        return Err(RunError::Output(format!(
            "{} holds a finished run; nothing to resume",
            out.display()
        )));
    }
    if !out.is_dir() {
        return Err(RunError::Output(format!(
            "{} is not a folder: there is no run to resume",
            out.display()
        )));
    }
    if !folder.scene().exists() {
        return Err(RunError::Output(format!(
            "{} holds no run to resume (no {}); start one with `capsule run SCENE --out {}`",
            out.display(),
            RunFolder::SCENE,
            out.display()
        )));
    }
    let text = std::fs::read_to_string(folder.scene())
        .map_err(|e| RunError::Output(format!("{}: {e}", folder.scene().display())))?;
    // Held to the end of the run (dropped when this function returns).
    let _lock = io::lock_output_dir(out).map_err(out_err)?;
    if folder.is_finished() {
        // Finished by the process that held the lock a moment ago.
        return Err(RunError::Output(format!(
            "{} holds a finished run; nothing to resume",
            out.display()
        )));
    }
    let scene = Scene::from_toml(&text).map_err(SimError::from)?;
    // Memory only: the outputs already written hold part of the disk estimate.
    if let Err(crate::app::resources::PreflightError::Resources(e)) =
        crate::app::resources::preflight(&scene, storage_of(&scene), out)
    {
        if e.resource == "memory" {
            return Err(RunError::Output(e.to_string()));
        }
    }
    scene.validate().map_err(SimError::from)?;
    // A process killed while writing a file leaves its temp file (`.name.tmp-<pid>-<n>`, the
    // size of the whole lattice for a checkpoint); repeated kills would fill the disk.
    io::remove_stale_temp_files(out, &RunFolder::REPLACED);
    let ck = folder.checkpoint();
    if !ck.exists() {
        return restart_from_zero(Simulation::new(&scene)?, out, opts);
    }
    if let Some(msg) = other_precision(&scene, &ck) {
        return Err(RunError::Output(msg));
    }
    // The checkpoint is read and decoded before the lattice is allocated, so the file's bytes
    // and the decoded state are never held beside the lattice: the resume's peak memory is then
    // the run's (measured at a = 5: 50.3 MB with the lattice allocated first, a state more than
    // the run's 38.2 MB).
    let (step, st): (u64, Snapshot) = checkpoint::read(&ck, &key_of(&scene)).map_err(out_err)?;
    let mut sim = Simulation::new(&scene)?;
    let (samples, secs) = sim.restore(st)?;
    debug_assert_eq!(sim.step(), step);
    let ts = TimeSeries::open_for_resume(&folder.timeseries(), &COLUMNS, step).map_err(out_err)?;
    drive(sim, ts, samples, secs, out, opts)
}

/// A checkpoint written with another `numerics.precision` (its key is the scene's with the
/// precision changed) is refused by name: the key alone would only say "a different scene".
fn other_precision(scene: &Scene, ck: &Path) -> Option<String> {
    let found = checkpoint::peek(ck).ok()?.scene_key;
    if found == key_of(scene) {
        return None;
    }
    let this = &scene.numerics.precision;
    crate::lbm::Precision::ALL
        .map(|p| p.name())
        .into_iter()
        .filter(|p| p != this)
        .find(|p| {
            let mut other = scene.clone();
            other.numerics.precision = (*p).into();
            found == key_of(&other)
        })
        .map(|p| {
            format!(
                "{} was written with numerics.precision = \"{p}\" and this scene has \"{this}\"; \
                 a checkpoint resumes only with the precision that wrote it",
                ck.display(),
            )
        })
}

/// `resume` of a run killed before its first checkpoint (or of a scene without
/// checkpoints): nothing but the time series can have been written, and the run is
/// deterministic, so it starts again from step 0. The time series is replaced only if it is
/// this run's (its header is the one `run` writes), so a stray folder is not clobbered.
fn restart_from_zero(sim: Simulation, out: &Path, opts: &RunOptions) -> Result<PathBuf, RunError> {
    let csv = RunFolder::new(out).timeseries();
    if let Ok(text) = std::fs::read_to_string(&csv) {
        let first = text.lines().next().unwrap_or("");
        if !text.is_empty() && first != COLUMNS.join(",") {
            return Err(RunError::Output(format!(
                "{} has no checkpoint.bin, and {} is not this run's time series (header {first:?}); nothing was changed",
                out.display(),
                csv.display()
            )));
        }
    }
    if !opts.quiet {
        eprintln!(
            "{}: no checkpoint yet (the run stopped before its first one); starting again from step 0",
            out.display()
        );
    }
    let ts = TimeSeries::create(&csv, &COLUMNS, Existing::Replace).map_err(out_err)?;
    drive(sim, ts, Vec::new(), 0.0, out, opts)
}

/// Appends each sample to `timeseries.csv`.
struct SeriesWriter(TimeSeries);

impl Observer for SeriesWriter {
    fn after_step(&mut self, e: &Event) -> Result<(), SimError> {
        match e.sample() {
            Some(s) => self.0.append(&row(s)).map_err(obs_err),
            None => Ok(()),
        }
    }
}

/// Writes `checkpoint.bin` every `every` steps before the end.
struct Checkpointer {
    path: PathBuf,
    key: String,
    every: u64,
    cost: Cost,
}

impl Observer for Checkpointer {
    fn after_step(&mut self, e: &Event) -> Result<(), SimError> {
        let step = e.sim.step();
        if self.every > 0 && step % self.every == 0 && step < e.sim.total_steps() {
            let st = e.sim.snapshot(e.samples, self.cost.wall_seconds());
            checkpoint::write(&self.path, &self.key, step, &st).map_err(obs_err)?;
        }
        Ok(())
    }
}

/// Writes the membrane (`.vtp`) and the lattice (`.vti`) every `every` steps, listed in
/// `capsule.pvd` and `fluid.pvd`.
struct VtkWriter {
    folder: RunFolder,
    every: u64,
    capsule: vtk::Pvd,
    fluid: vtk::Pvd,
}

impl VtkWriter {
    /// The collections as they were at the current step (later entries of an interrupted
    /// run dropped).
    fn open(folder: &RunFolder, every: u64, sim: &Simulation) -> Result<VtkWriter, RunError> {
        let (mut capsule, mut fluid) = (
            load_pvd(&folder.capsule_pvd())?,
            load_pvd(&folder.fluid_pvd())?,
        );
        let t = sim.step() as Real * sim.units().k;
        capsule.truncate_after(t).map_err(out_err)?;
        fluid.truncate_after(t).map_err(out_err)?;
        Ok(VtkWriter {
            folder: folder.clone(),
            every,
            capsule,
            fluid,
        })
    }
}

impl Observer for VtkWriter {
    fn after_step(&mut self, e: &Event) -> Result<(), SimError> {
        if e.sim.step() % self.every == 0 {
            write_vtk(e.sim, &self.folder, &mut self.capsule, &mut self.fluid).map_err(obs_err)?;
        }
        Ok(())
    }
}

/// Stops the run, as if killed, after `n` steps of this invocation (a test hook).
struct StopAfter {
    n: Option<u64>,
    taken: u64,
}

impl Observer for StopAfter {
    fn before_step(&mut self, sim: &Simulation) -> Result<(), SimError> {
        if self.n == Some(self.taken) {
            return Err(SimError::Observer(format!(
                "stopped after {} steps at step {} (as asked)",
                self.taken,
                sim.step()
            )));
        }
        self.taken += 1;
        Ok(())
    }
    fn after_step(&mut self, _: &Event) -> Result<(), SimError> {
        Ok(())
    }
}

/// The run loop with the run folder's observers, in this order after each step: time
/// series, stability, checkpoint, ParaView, progress; then the summary and the plot.
fn drive(
    mut sim: Simulation,
    mut ts: TimeSeries,
    mut samples: Vec<Sample>,
    secs0: f64,
    out: &Path,
    opts: &RunOptions,
) -> Result<PathBuf, RunError> {
    let folder = RunFolder::new(out);
    let every = |kt: Real| sim.units().steps_every(kt);
    let o = &sim.scene().output;
    let (sample_every, ckpt_every, vtk_every) = (
        every(o.sample_every_kt),
        every(o.checkpoint_every_kt),
        every(o.vtk_every_kt),
    );
    let total = sim.total_steps();
    if samples.is_empty() {
        let s = sim.sample();
        ts.append(&row(&s)).map_err(out_err)?;
        samples.push(s);
    }
    let mut vtk = if vtk_every > 0 {
        Some(VtkWriter::open(&folder, vtk_every, &sim)?)
    } else {
        None
    };
    let cost = Cost::start(secs0, sim.step());
    let mut series = SeriesWriter(ts);
    let mut checkpoints = Checkpointer {
        path: folder.checkpoint(),
        key: key_of(sim.scene()),
        every: ckpt_every,
        cost,
    };
    let mut progress = Progress::new(total, sim.step(), opts.quiet, cost);
    let mut stop = StopAfter {
        n: opts.stop_after,
        taken: 0,
    };
    let mut stability = Stability;
    let mut observers: Vec<&mut dyn Observer> =
        vec![&mut stop, &mut series, &mut stability, &mut checkpoints];
    if let Some(v) = vtk.as_mut() {
        observers.push(v);
    }
    observers.push(&mut progress);
    let cadence = Cadence {
        every: sample_every,
        at_stop: true,
    };
    sim.run(total, Some(cadence), &mut samples, &mut observers)?;
    drop(observers);
    progress.finish();
    write_summary(&sim, &samples, cost.wall_seconds(), out)?;
    // A finished run cannot be resumed: its checkpoint (the whole lattice) is only bulk now.
    let _ = std::fs::remove_file(folder.checkpoint());
    Ok(folder.plot())
}

fn load_pvd(p: &Path) -> Result<vtk::Pvd, RunError> {
    if p.exists() {
        vtk::Pvd::load(p).map_err(out_err)
    } else {
        Ok(vtk::Pvd::new(p))
    }
}

fn write_vtk(
    sim: &Simulation,
    folder: &RunFolder,
    cap: &mut vtk::Pvd,
    flu: &mut vtk::Pvd,
) -> Result<(), RunError> {
    let out = folder.dir();
    let t = sim.step() as Real * sim.units().k;
    let capsule = sim.capsule();
    let tris = &capsule.membrane.reference().triangles;
    let name = RunFolder::capsule_vtp_name(sim.step());
    let mut arrays = vec![
        vtk::DataArray::vectors_from("force", &capsule.forces),
        vtk::DataArray::vectors_from("velocity", &capsule.velocities),
    ];
    if let Some(h) = capsule.membrane.bending() {
        arrays.push(vtk::DataArray::new("mean_curvature", 1, h.kappa().to_vec()));
        arrays.push(vtk::DataArray::new(
            "gaussian_curvature",
            1,
            h.kappa_g().to_vec(),
        ));
    }
    vtk::write_vtp(&out.join(&name), &capsule.positions, tris, &arrays).map_err(out_err)?;
    cap.add(t, &name).map_err(out_err)?;
    let lattice = sim.lattice();
    let (rho, u) = lattice.macroscopic();
    let d = lattice.dims();
    let uv: Vec<Real> = (0..d.cells())
        .flat_map(|c| [u[0][c], u[1][c], u[2][c]])
        .collect();
    let mut fa = vec![
        vtk::DataArray::new("density", 1, rho),
        vtk::DataArray::new("velocity", 3, uv),
    ];
    if let Some(s) = lattice.s_nu_field() {
        fa.push(vtk::DataArray::new(
            "viscosity",
            1,
            s.iter()
                .map(|s| crate::lbm::viscosity_of_rate(*s))
                .collect::<Vec<_>>(),
        ));
    }
    let fname = RunFolder::fluid_vti_name(sim.step());
    vtk::write_vti(
        &out.join(&fname),
        [d.nx, d.ny, d.nz],
        [0.0; 3],
        [1.0; 3],
        &fa,
    )
    .map_err(out_err)?;
    flu.add(t, &fname).map_err(out_err)?;
    Ok(())
}

fn write_summary(
    sim: &Simulation,
    samples: &[Sample],
    wall: f64,
    out: &Path,
) -> Result<(), RunError> {
    let last = samples.last().copied().unwrap_or_else(|| sim.sample());
    let max_d = samples
        .iter()
        .max_by(|a, b| a.d_xy.total_cmp(&b.d_xy))
        .copied()
        .unwrap_or(last);
    let drift = samples
        .iter()
        .map(|s| (s.volume / sim.volume0() - 1.0).abs())
        .fold(0.0, Real::max);
    let steps = sim.step();
    let cells = sim.lattice().dims().cells() as f64;
    let stop = samples
        .iter()
        .filter(|s| s.step <= sim.units().steps_shear)
        .last()
        .copied()
        .unwrap_or(last);
    let pos: Vec<u8> = sim
        .capsule()
        .positions
        .iter()
        .flat_map(|p| [p.x, p.y, p.z])
        .flat_map(f64::to_le_bytes)
        .collect();
    let hist = postcard::to_allocvec(sim.capsule().membrane.history()).map_err(out_err)?;
    // The populations' bytes are hashed as they are read, never held a second time.
    let fingerprint = io::digest_then_reals(&[&pos, &hist], &sim.lattice().populations());
    // Eqs. 4.1-4.2: response over the shear phase, recovery from the stop (times in kt).
    let curve = Curve {
        kt: samples.iter().map(|s| s.kt).collect(),
        d_xy: samples.iter().map(|s| s.d_xy).collect(),
        n_shear: samples
            .iter()
            .filter(|s| s.step <= sim.units().steps_shear)
            .count(),
        recovery: sim.units().steps_recovery > 0,
    };
    let (response, recovery) = curve.fits();
    let p = &sim.scene().physics;
    // τ_e = V μ_a a / E_s and τ_b = V μ_a a³ / E_B, in kt units: k τ_e = V Ca.
    let k_tau_e = p.v * p.ca;
    let k_tau_b = (p.eb > 0.0).then(|| p.v * p.ca / p.eb);
    let fit_json = |f: &Result<fits::ExpFit, fits::FitError>, amp: &str| match f {
        Ok(f) => serde_json::json!({
            "k_tau": f.tau, amp: f.amplitude, "R2": f.r2, "window_kt": [f.window.0, f.window.1], "rule": f.rule,
            "tau_over_tau_e": f.tau / k_tau_e,
            "tau_over_tau_b": k_tau_b.map(|b| f.tau / b),
        }),
        Err(e) => serde_json::json!({"error": e.to_string()}),
    };
    let summary = serde_json::json!({
        "final_state_xxh64": fingerprint,
        "response_fit": fit_json(&response, "D_max"),
        "recovery_fit": if sim.units().steps_recovery > 0 { fit_json(&recovery, "D_stop") } else { serde_json::json!({"error": "no recovery phase"}) },
        "scene": sim.scene(),
        "lattice": sim.units(),
        "lattice_storage": {"precision": sim.lattice().params().precision.name(), "stream": sim.lattice().params().stream.name()},
        // The MRT rates of the non-viscous moments (`follow`: [Λ_q, Λ_m] when s_q, s_m follow
        // the local viscosity, `numerics.ghost_rates = "follow"`).
        "mrt_rates": sim.lattice().params().rates,
        "final": {"kt": last.kt, "D_xy": last.d_xy, "theta": last.theta, "volume": last.volume, "area": last.area},
        "at_stop": {"kt": stop.kt, "D_xy": stop.d_xy, "theta": stop.theta},
        "max_D_xy": {"kt": max_d.kt, "D_xy": max_d.d_xy, "theta": max_d.theta},
        "max_volume_drift": drift,
        "volume0": sim.volume0(),
        "area0": sim.area0(),
        "cost": {
            "steps": steps,
            "cell_updates": cells * steps as f64,
            "wall_seconds": wall,
            "MLUPS": cells * steps as f64 / wall.max(1e-9) / 1e6,
            "threads": rayon::current_num_threads(),
            "version": env!("CARGO_PKG_VERSION"),
            "viscosity_rebuilds": sim.viscosity_rebuilds(),
            // This process's peak resident memory so far (VmHWM: per process image, so it
            // counts this run and not the process that started it), after the fingerprint.
            "peak_resident_bytes": super::resources::self_status_bytes("VmHWM"),
        },
    });
    d_xy_plot(sim.scene(), &curve, &response, &recovery)
        .write_svg(&RunFolder::new(out).plot())
        .map_err(RunError::Output)?;
    io::atomic_write(
        &RunFolder::new(out).summary(),
        serde_json::to_string_pretty(&summary)
            .map_err(out_err)?
            .as_bytes(),
    )
    .map_err(out_err)?;
    Ok(())
}

/// A run's D_xy(kt) in sample order: the samples through the stop of the shear (the stop is
/// the last of them, `n_shear` ≥ 1) and, when the scene has a recovery phase, the rest.
struct Curve {
    kt: Vec<Real>,
    d_xy: Vec<Real>,
    n_shear: usize,
    recovery: bool,
}

impl Curve {
    fn stop_kt(&self) -> Real {
        self.kt[self.n_shear - 1]
    }
    /// Eq. 4.1 over the shear samples (through the stop) and eq. 4.2 over the recovery samples
    /// (from the stop, times from it).
    fn fits(
        &self,
    ) -> (
        Result<fits::ExpFit, fits::FitError>,
        Result<fits::ExpFit, fits::FitError>,
    ) {
        let n = self.n_shear;
        let response = fits::response(&self.kt[..n], &self.d_xy[..n]);
        let (t0, rec) = (
            self.stop_kt(),
            if self.recovery { n - 1 } else { self.kt.len() },
        );
        let recovery = fits::recovery(
            &self.kt[rec..].iter().map(|t| t - t0).collect::<Vec<_>>(),
            &self.d_xy[rec..],
        );
        (response, recovery)
    }
}

/// The run's figure, `d_xy.svg`: D_xy against kt with the fits of eqs. 4.1-4.2 (dashed), the
/// stop of the shear, and the published curve of the same physics where there is one.
fn d_xy_plot(
    sc: &Scene,
    c: &Curve,
    response: &Result<fits::ExpFit, fits::FitError>,
    recovery: &Result<fits::ExpFit, fits::FitError>,
) -> Plot {
    let stop_kt = c.stop_kt();
    let end_kt = c.kt.last().copied().unwrap_or(stop_kt);
    let p = &sc.physics;
    let mut plot = Plot::new(
        format!(
            "Taylor deformation D_xy against strain kt: Ca = {}, V = {}, η = {}, Eb = {}",
            p.ca, p.v, p.eta, p.eb
        ),
        "strain kt",
        "D_xy",
    )
    .caption(format!(
        "{}; shear to kt = {}{}; fits: eqs. 4.1-4.2 (dashed)",
        crate::report::plot::resolution(
            sc.capsule.radius,
            crate::membrane::Mesh::icosphere_triangles(sc.capsule.mesh_level),
            sc.numerics.tau
        ),
        crate::report::plot::tick(stop_kt),
        if c.recovery {
            ", then recovery"
        } else {
            " (no recovery phase)"
        }
    ))
    .x_range(0.0, end_kt.max(stop_kt))
    .with(
        Series::line(
            "this run",
            c.kt.iter().copied().zip(c.d_xy.iter().copied()).collect(),
        )
        .color(0),
    );
    if c.recovery {
        plot = plot.vline(
            stop_kt,
            format!(
                "stop of the shear, kt = {}",
                crate::report::plot::tick(stop_kt)
            ),
        );
    }
    if let Ok(f) = response {
        plot = plot.with(
            Series::fit(
                format!("response fit (eq. 4.1): kτ_s = {:.3}", f.tau),
                c.kt[..c.n_shear]
                    .iter()
                    .map(|&t| (t, f.amplitude * (1.0 - (-t / f.tau).exp())))
                    .collect(),
            )
            .color(1),
        );
    }
    if let (Ok(f), true) = (recovery, c.recovery) {
        plot = plot.with(
            Series::fit(
                format!("recovery fit (eq. 4.2): kτ_r = {:.3}", f.tau),
                c.kt[c.n_shear - 1..]
                    .iter()
                    .map(|&t| (t, f.amplitude * (-(t - stop_kt) / f.tau).exp()))
                    .collect(),
            )
            .color(2),
        );
    }
    if let Some((name, curve)) = reference::matching(p.ca, p.v, p.eta, p.eb) {
        plot = plot.with(
            // A curve under steady shear: comparable up to the stop only.
            Series::points(
                format!("{name} (shear)"),
                curve
                    .into_iter()
                    .filter(|&(kt, _)| kt <= stop_kt + 1e-9)
                    .collect(),
            )
            .color(6)
            .marker(crate::report::plot::Marker::Circle),
        );
    }
    plot
}

/// The scene of the run in `folder`, as its `scene.toml` records it; a folder without one is
/// named as not a run folder.
pub(crate) fn read_run_scene(folder: &RunFolder) -> Result<Scene, String> {
    let text = std::fs::read_to_string(folder.scene()).map_err(|e| {
        format!(
            "{}: {e} (not a run folder: `capsule run` writes scene.toml there)",
            folder.scene().display()
        )
    })?;
    Scene::from_toml(&text).map_err(|e| format!("{}: {e}", folder.scene().display()))
}

/// `capsule replot DIR`: draws a run's `d_xy.svg` again from its folder (`scene.toml` and
/// `timeseries.csv`) in the current plotting style, running nothing. The fits are those of the
/// finished run, bit for bit: the time series holds every sample at full precision.
pub fn replot(out: &Path) -> Result<PathBuf, RunError> {
    let folder = RunFolder::new(out);
    let scene = read_run_scene(&folder).map_err(RunError::Output)?;
    let units = scene
        .lattice_units()
        .map_err(|e| RunError::Output(format!("{}: {e}", folder.scene().display())))?;
    let rows = folder.read_history();
    let n_shear = rows.iter().take_while(|r| r.shear).count();
    if n_shear == 0 {
        return Err(RunError::Output(format!(
            "{}: no readable sample of the shear phase",
            folder.timeseries().display()
        )));
    }
    let curve = Curve {
        kt: rows.iter().map(|r| r.kt).collect(),
        d_xy: rows.iter().map(|r| r.d_xy).collect(),
        n_shear,
        recovery: units.steps_recovery > 0,
    };
    let (response, recovery) = curve.fits();
    d_xy_plot(&scene, &curve, &response, &recovery)
        .write_svg(&folder.plot())
        .map_err(RunError::Output)?;
    Ok(folder.plot())
}

/// A progress bar with ETA and MLUPS on a terminal, log lines every 5 % otherwise.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    total: u64,
    next_log: u64,
    quiet: bool,
    cost: Cost,
}

impl Progress {
    fn new(total: u64, start: u64, quiet: bool, cost: Cost) -> Progress {
        let tty = std::io::stderr().is_terminal();
        let bar = (tty && !quiet).then(|| {
            let b = indicatif::ProgressBar::new(total);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} steps  {msg}  ETA {eta}",
                )
                .expect("valid template"),
            );
            b.set_position(start);
            b
        });
        Progress {
            bar,
            total,
            next_log: start + total / 20,
            quiet,
            cost,
        }
    }
    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish();
        }
    }
}

impl Observer for Progress {
    fn after_step(&mut self, e: &Event) -> Result<(), SimError> {
        let step = e.sim.step();
        let mlups = self.cost.mlups(e.sim.lattice().dims().cells() as f64, step);
        let d = e.samples.last().map_or(0.0, |s| s.d_xy);
        if let Some(b) = &self.bar {
            if step % 64 == 0 || step == self.total {
                b.set_position(step);
                b.set_message(format!("{mlups:.1} MLUPS  D = {d:.4}"));
            }
        } else if !self.quiet && step >= self.next_log {
            eprintln!(
                "step {step}/{} ({:.0} %)  {mlups:.1} MLUPS  D_xy = {d:.4}",
                self.total,
                100.0 * step as f64 / self.total as f64
            );
            self.next_log = step + (self.total / 20).max(1);
        }
        Ok(())
    }
}
