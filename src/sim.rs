//! The simulation: a capsule in simple shear, the paper's set-up (§3) and protocol — shear
//! from an undeformed sphere for `shear_kt`, then stop the flow and let it recover for
//! `recovery_kt` — and the one run loop ([`Simulation::run`]) with its observers
//! (waLBerla's timeloop with functors): the stability observer and the cost meter live here;
//! the application adds the time series, checkpoints, ParaView files and progress
//! (`app::run`), a study or a test its own. The simulation snapshots and restores
//! itself ([`Simulation::snapshot`], [`Simulation::restore`]); nothing outside writes its
//! fields.

use crate::coupling::{Capsule, Coupling, CouplingError, Window};
use crate::lbm::{Boundary, Dims, Lattice, LatticeParams, LbmError};
use crate::membrane::ElementHistory;
use crate::membrane::{geometry, Bending, Law, Membrane, MembraneError, Mesh, VolumeMoments};
use crate::scene::{MembraneViscosity, Params, Scene, SceneError, StartStop};
use crate::units::LatticeUnits;
use crate::Real;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Largest node speed accepted by the stability observer, as a Mach number (|U|·√3).
pub(crate) const MAX_NODE_MACH: Real = 0.1;

/// Where the protocol is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    /// The walls move: the capsule deforms under shear rate k.
    Shear,
    /// The walls are at rest: the capsule relaxes back.
    Recovery,
    /// Both phases are over.
    Done,
}

impl Phase {
    pub(crate) fn name(&self) -> &'static str {
        match self {
            Phase::Shear => "shear",
            Phase::Recovery => "recovery",
            Phase::Done => "done",
        }
    }
}

/// One row of the time series.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub(crate) step: u64,
    /// Dimensionless time k·t of the sample.
    pub kt: Real,
    pub(crate) phase: Phase,
    /// Taylor deformation D_xy = (L − W)/(L + W) of the capsule's section in the shear (xy)
    /// plane ([`VolumeMoments::taylor_xy`]).
    pub d_xy: Real,
    /// Inclination of the major axis to x, radians.
    pub theta: Real,
    /// Enclosed volume (nodes³).
    pub volume: Real,
    /// Membrane area (nodes²).
    pub area: Real,
    pub(crate) centroid: [Real; 3],
    /// Largest node speed (lattice units).
    pub(crate) max_node_speed: Real,
}

/// What stops a run: bad input, or the stability observer naming step, quantity and place.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scene is invalid.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The lattice could not be built (a parameter, an allocation).
    #[error("lattice: {0}")]
    Lattice(#[from] LbmError),
    /// The membrane could not be built.
    #[error("membrane: {0}")]
    Membrane(#[from] MembraneError),
    /// A coupled step failed.
    #[error("step {step}: {source}")]
    Coupling {
        /// The step.
        step: u64,
        /// What failed.
        source: CouplingError,
    },
    /// The stability observer stopped the run.
    #[error("step {step}: unstable: {quantity} = {value} at {place} (bound {bound})")]
    Unstable {
        /// The step.
        step: u64,
        /// What went out of bounds: a node position, D_xy, the node Mach number, the volume
        /// drift.
        quantity: String,
        /// Its value.
        value: String,
        /// Where: a node, or the capsule as a whole.
        place: String,
        /// The bound.
        bound: String,
    },
    /// A snapshot that does not fit this simulation.
    #[error("{0}")]
    Restore(String),
    /// An observer's own failure (a file it could not write, a stop it was asked for).
    #[error("{0}")]
    Observer(String),
}

/// The whole state of a run.
pub struct Simulation {
    scene: Scene,
    params: Params,
    units: LatticeUnits,
    lattice: Lattice,
    capsule: Capsule,
    coupling: Coupling,
    /// Steps taken.
    step: u64,
    volume0: Real,
    area0: Real,
    /// The lattice node at the box centre, where the capsule starts.
    centre: Vector3<Real>,
}

/// Everything needed to continue a run exactly: the simulation's state and the run's record
/// so far (its samples and wall seconds), so that a resumed run's summary covers the whole
/// run. Serialised with postcard as a checkpoint's payload: the field order is the layout
/// (checkpoint format version 2), so do not reorder.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Snapshot {
    /// Steps taken.
    pub step: u64,
    /// Membrane node positions, velocities and forces.
    pub positions: Vec<[Real; 3]>,
    pub(crate) velocities: Vec<[Real; 3]>,
    pub(crate) forces: Vec<[Real; 3]>,
    /// The viscoelastic history of every element.
    pub history: Vec<ElementHistory>,
    /// The lattice populations.
    pub populations: Vec<Real>,
    /// The walls (moving during the shear, at rest after the stop).
    pub boundary: Boundary,
    /// The box of the spread force and the force inside it.
    pub(crate) force_window: Option<Window>,
    pub(crate) force_box: [Vec<Real>; 3],
    /// The run's samples so far.
    pub samples: Vec<Sample>,
    /// Wall seconds spent so far, across resumes.
    pub wall_seconds: f64,
    /// Node positions of the last viscosity-field rebuild, when the field is kept between
    /// rebuilds (`numerics.viscosity_rebuild > 0`), and the rebuild count.
    pub(crate) viscosity_reference: Option<Vec<[Real; 3]>>,
    pub(crate) viscosity_rebuilds: u64,
}

fn v3(v: &[Vector3<Real>]) -> Vec<[Real; 3]> {
    v.iter().map(|p| [p.x, p.y, p.z]).collect()
}
fn unv3(v: &[[Real; 3]]) -> Vec<Vector3<Real>> {
    v.iter().map(|p| Vector3::new(p[0], p[1], p[2])).collect()
}

/// When the run loop samples the capsule.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cadence {
    /// Every this many steps (and at the last step of the protocol).
    pub every: u64,
    /// Also at the step the shear stops (so the summary's `at_stop` is exact).
    pub at_stop: bool,
}

/// What the run loop hands its observers after a step.
pub struct Event<'a> {
    /// The simulation after the step.
    pub sim: &'a Simulation,
    /// Every sample of the run so far, including those restored from a checkpoint.
    pub samples: &'a [Sample],
    /// Whether this step took a sample (then it is the last of `samples`).
    pub sampled: bool,
}

impl Event<'_> {
    /// This step's sample, if it took one.
    pub fn sample(&self) -> Option<&Sample> {
        if self.sampled {
            self.samples.last()
        } else {
            None
        }
    }
}

/// An observer of the run loop: called in order after every step (time series, stability,
/// checkpoints, ParaView files, progress, cost); an error stops the run.
pub trait Observer {
    /// Before a step; an error stops the run before it.
    fn before_step(&mut self, _sim: &Simulation) -> Result<(), SimError> {
        Ok(())
    }
    /// After a step.
    fn after_step(&mut self, event: &Event) -> Result<(), SimError>;
}

/// The stability observer: on every sample, NaN, node Mach number and volume drift
/// (`Simulation::check_stability`); inverted elements stop the step itself.
#[derive(Clone, Copy, Debug, Default)]
pub struct Stability;

impl Observer for Stability {
    fn after_step(&mut self, e: &Event) -> Result<(), SimError> {
        match e.sample() {
            Some(s) => e.sim.check_stability(s),
            None => Ok(()),
        }
    }
}

/// Wall time of a run, across resumes: the seconds of earlier invocations plus those since
/// this one started.
#[derive(Clone, Copy, Debug)]
pub struct Cost {
    earlier: f64,
    t0: std::time::Instant,
    start_step: u64,
}

impl Cost {
    /// Starts the clock at step `start_step`, with `earlier` seconds already spent.
    pub fn start(earlier: f64, start_step: u64) -> Cost {
        Cost {
            earlier,
            t0: std::time::Instant::now(),
            start_step,
        }
    }
    /// Seconds since this invocation started.
    pub fn elapsed(&self) -> f64 {
        self.t0.elapsed().as_secs_f64()
    }
    /// Wall seconds of the whole run so far.
    pub fn wall_seconds(&self) -> f64 {
        self.earlier + self.elapsed()
    }
    /// Million lattice-cell updates per second of this invocation at `step`.
    pub(crate) fn mlups(&self, cells: f64, step: u64) -> f64 {
        cells * (step - self.start_step) as f64 / self.elapsed().max(1e-9) / 1e6
    }
}

impl Simulation {
    /// Builds the paper's set-up for a scene: validates, converts to lattice units, places an
    /// undeformed sphere at the centre and starts the shear.
    pub fn new(scene: &Scene) -> Result<Simulation, SimError> {
        let params = scene.validate()?;
        let units = scene.lattice_units()?;
        let dims = Dims::new(units.nx, units.ny, units.nz);
        let mut lp = LatticeParams::new(dims, units.tau_outer, Boundary::shear(units.k, units.ny));
        lp.forcing = params.forcing;
        if params.ghost_rates == crate::scene::GhostRates::Follow {
            let held = scene.numerics.ghost_rates_tau.unwrap_or(units.tau_outer);
            lp.rates = lp.rates.following(held);
        }
        (lp.precision, lp.stream) = scene.numerics.lattice_storage();
        let mut lattice = Lattice::new(lp)?;
        // The fields the coupling fills, allocated here so that a refused allocation is an
        // error before the first step (zero force and the uniform rate: the first step's
        // results are those of fields allocated on first use).
        lattice.try_force_mut()?;
        if params.models.viscosity_field {
            lattice.try_s_nu_field_mut()?;
        }
        let centre = Vector3::new(
            (units.nx as Real - 1.0) / 2.0,
            (units.ny as Real - 1.0) / 2.0,
            (units.nz as Real - 1.0) / 2.0,
        );
        // The markers at a, or at a − δ with `numerics.radius_correction` (validated).
        let a_m = crate::ibm::hydrodynamic::membrane_radius(
            units.a,
            &scene.numerics.kernel,
            &scene.numerics.radius_correction,
        )
        .unwrap_or(units.a);
        let sphere = Mesh::icosphere(scene.capsule.mesh_level, a_m).map_err(MembraneError::from)?;
        let positions: Vec<Vector3<Real>> = sphere.vertices.iter().map(|v| v + centre).collect();
        let law = match (params.models.membrane_viscosity, units.e_m) {
            (MembraneViscosity::None, _) => Law::NeoHookean { e_s: units.e_s },
            (MembraneViscosity::StandardLinearSolid, Some(e_m)) => Law::StandardLinearSolid {
                e_s: units.e_s,
                e_m,
                mu_s: units.mu_s,
            },
            _ => Law::KelvinVoigt {
                e_s: units.e_s,
                mu_s: units.mu_s,
            },
        };
        let bending = params.models.bending.then_some(Bending {
            e_b: units.e_b,
            c0: units.c0,
            fit: params.curvature_fit,
        });
        let membrane = Membrane::new(sphere.clone(), law, bending)?;
        let viscosity = params
            .models
            .viscosity_field
            .then_some(crate::viscosity::Contrast {
                mu_c: units.nu_inner,
                mu_a: units.nu_outer,
                half_width: scene.numerics.heaviside_half_width,
                shift: scene.viscosity_shift(),
            });
        let coupling = Coupling::new(
            params.kernel,
            [units.nx, units.ny, units.nz],
            &sphere,
            viscosity,
            scene.numerics.viscosity_rebuild,
        );
        if params.start == StartStop::Impulsive {
            let (k, h) = (units.k, units.ny as Real);
            lattice.set_equilibrium(|_, y, _| (1.0, [k * (y as Real + 0.5 - 0.5 * h), 0.0, 0.0]));
        }
        let volume0 = geometry::volume(&positions, &sphere.triangles);
        let area0 = geometry::area(&positions, &sphere.triangles);
        let capsule = Capsule::new(membrane, positions);
        Ok(Simulation {
            scene: scene.clone(),
            params,
            units,
            lattice,
            capsule,
            coupling,
            step: 0,
            volume0,
            area0,
            centre,
        })
    }

    /// The scene it runs.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }
    /// The scene's resolved choices and models.
    pub(crate) fn params(&self) -> &Params {
        &self.params
    }
    /// The lattice parameters derived from the scene.
    pub fn units(&self) -> &LatticeUnits {
        &self.units
    }
    /// The fluid.
    pub fn lattice(&self) -> &Lattice {
        &self.lattice
    }
    /// The membrane and its nodes.
    pub fn capsule(&self) -> &Capsule {
        &self.capsule
    }
    /// Steps taken.
    pub fn step(&self) -> u64 {
        self.step
    }
    /// Volume and area of the undeformed capsule.
    pub fn volume0(&self) -> Real {
        self.volume0
    }
    /// Area of the undeformed capsule.
    pub fn area0(&self) -> Real {
        self.area0
    }
    /// The lattice node at the box centre, where the capsule starts.
    pub fn centre(&self) -> Vector3<Real> {
        self.centre
    }
    /// How often the viscosity field has been rebuilt (0 without one).
    pub fn viscosity_rebuilds(&self) -> u64 {
        self.coupling.viscosity_rebuilds()
    }
    /// The parts of one step, to time them one at a time (`benches/coupling.rs`); a run
    /// never needs them.
    #[doc(hidden)]
    pub fn parts_mut(&mut self) -> (&mut Lattice, &mut Capsule, &mut Coupling) {
        (&mut self.lattice, &mut self.capsule, &mut self.coupling)
    }

    /// Steps of the whole protocol (shear and recovery).
    pub fn total_steps(&self) -> u64 {
        self.units.steps_shear + self.units.steps_recovery
    }

    /// Where the protocol is now.
    pub fn phase(&self) -> Phase {
        if self.step < self.units.steps_shear {
            Phase::Shear
        } else if self.step < self.total_steps() {
            Phase::Recovery
        } else {
            Phase::Done
        }
    }

    /// One coupled step, with the protocol's stop applied when the shear phase ends.
    pub fn advance(&mut self) -> Result<(), SimError> {
        if self.step == self.units.steps_shear && self.step > 0 {
            self.stop_shear()?;
        }
        let step = self.step;
        self.coupling
            .step(&mut self.lattice, &mut self.capsule)
            .map_err(|source| SimError::Coupling { step, source })?;
        self.step += 1;
        Ok(())
    }

    /// Wall seconds per coupled step: the fastest of `rounds` rounds of `steps` steps each,
    /// after three warm-up steps that fault in the second population array and the force
    /// field. The fastest round is the machine's own speed; other load shows up as slow
    /// rounds. The simulation advances by 3 + rounds × steps steps.
    pub(crate) fn seconds_per_step(&mut self, rounds: u32, steps: u64) -> Result<f64, SimError> {
        let mut none = Vec::new();
        self.run(self.step + 3, None, &mut none, &mut [])?;
        let mut best = f64::INFINITY;
        for _ in 0..rounds.max(1) {
            let cost = Cost::start(0.0, self.step);
            self.run(self.step + steps.max(1), None, &mut none, &mut [])?;
            best = best.min(cost.elapsed() / steps.max(1) as f64);
        }
        Ok(best)
    }

    /// The run loop: advances to step `until`, sampling at `cadence` (none: no samples) into
    /// `samples`, and calls each observer in order before and after every step. The first
    /// observer error, or an unstable step, stops the run and is returned.
    pub fn run(
        &mut self,
        until: u64,
        cadence: Option<Cadence>,
        samples: &mut Vec<Sample>,
        observers: &mut [&mut dyn Observer],
    ) -> Result<(), SimError> {
        let total = self.total_steps();
        while self.step < until {
            for o in observers.iter_mut() {
                o.before_step(self)?;
            }
            self.advance()?;
            let step = self.step;
            let sampled = cadence.is_some_and(|c| {
                step % c.every == 0
                    || step == total
                    || (c.at_stop && step == self.units.steps_shear)
            });
            if sampled {
                samples.push(self.sample());
            }
            let event = Event {
                sim: self,
                samples,
                sampled,
            };
            for o in observers.iter_mut() {
                o.after_step(&event)?;
            }
        }
        Ok(())
    }

    /// The state and the run's record (`samples`, `wall_seconds`) as a [`Snapshot`].
    pub fn snapshot(&self, samples: &[Sample], wall_seconds: f64) -> Snapshot {
        let mut force_box: [Vec<Real>; 3] = Default::default();
        let w = self.coupling.force_window();
        if let (Some(w), Some(f)) = (w, self.lattice.force()) {
            let d = self.lattice.dims();
            w.for_each([d.nx, d.ny, d.nz], |_, c| {
                for k in 0..3 {
                    force_box[k].push(f[k][c]);
                }
            });
        }
        Snapshot {
            step: self.step,
            positions: v3(&self.capsule.positions),
            velocities: v3(&self.capsule.velocities),
            forces: v3(&self.capsule.forces),
            history: self.capsule.membrane.history().to_vec(),
            // As stored (exact for f32 storage too); for f64 the logical state.
            populations: self.lattice.stored_populations().into_owned(),
            boundary: self.lattice.params().boundary,
            force_window: w,
            force_box,
            samples: samples.to_vec(),
            wall_seconds,
            viscosity_reference: self.coupling.viscosity_reference().map(v3),
            viscosity_rebuilds: self.coupling.viscosity_rebuilds(),
        }
    }

    /// Puts a [`Snapshot`] of this scene back; returns the run's record (samples, wall
    /// seconds). Continuing from here gives the same bytes as never having stopped.
    pub fn restore(&mut self, st: Snapshot) -> Result<(Vec<Sample>, f64), SimError> {
        let bad = |e: &dyn std::fmt::Display| SimError::Restore(e.to_string());
        self.step = st.step;
        self.lattice.set_time(st.step);
        self.capsule.positions = unv3(&st.positions);
        self.capsule.velocities = unv3(&st.velocities);
        self.capsule.forces = unv3(&st.forces);
        self.capsule
            .membrane
            .set_history(st.history)
            .map_err(|e| bad(&e))?;
        self.lattice
            .set_stored_populations(&st.populations)
            .map_err(|e| bad(&e))?;
        self.lattice
            .set_boundary(st.boundary)
            .map_err(|e| bad(&e))?;
        if let Some(w) = st.force_window {
            let d = self.lattice.dims();
            let f = self.lattice.force_mut();
            w.for_each([d.nx, d.ny, d.nz], |l, c| {
                for k in 0..3 {
                    f[k][c] = st.force_box[k][l];
                }
            });
        }
        self.coupling
            .set_force_window(&mut self.lattice, st.force_window);
        let reference = st.viscosity_reference.as_deref().map(unv3);
        self.coupling
            .restore_viscosity(
                &mut self.lattice,
                reference.as_deref(),
                st.viscosity_rebuilds,
            )
            .map_err(|e| bad(&e))?;
        Ok((st.samples, st.wall_seconds))
    }

    /// The flow stops: the walls come to rest and, for the impulsive protocol, the fluid is
    /// set to rest too.
    fn stop_shear(&mut self) -> Result<(), SimError> {
        self.lattice.set_boundary(Boundary::RESTING_WALLS)?;
        if self.params.start == StartStop::Impulsive {
            self.lattice.set_equilibrium(|_, _, _| (1.0, [0.0; 3]));
        }
        Ok(())
    }

    /// Geometry of the capsule now: Taylor deformation and inclination from the inertia of
    /// the enclosed volume (paper §3), volume, area.
    pub fn sample(&self) -> Sample {
        let tris = &self.capsule.membrane.reference().triangles;
        let m = VolumeMoments::of(&self.capsule.positions, tris);
        let (d_xy, theta) = m.taylor_xy();
        let max_node_speed = self
            .capsule
            .velocities
            .iter()
            .map(|u| u.norm())
            .fold(0.0, Real::max);
        Sample {
            step: self.step,
            kt: self.step as Real * self.units.k,
            phase: if self.step <= self.units.steps_shear {
                Phase::Shear
            } else {
                self.phase()
            },
            d_xy,
            theta,
            volume: m.volume,
            area: geometry::area(&self.capsule.positions, tris),
            centroid: [m.centroid.x, m.centroid.y, m.centroid.z],
            max_node_speed,
        }
    }

    /// The stability test of a sample: NaN, node Mach number, volume drift. (Inverted
    /// elements stop the step itself, naming the element.) [`Stability`] runs it on every
    /// sample of the run loop.
    pub(crate) fn check_stability(&self, s: &Sample) -> Result<(), SimError> {
        let unstable =
            |quantity: &str, value: String, place: String, bound: String| SimError::Unstable {
                step: s.step,
                quantity: quantity.into(),
                value,
                place,
                bound,
            };
        if let Some((i, p)) = self
            .capsule
            .positions
            .iter()
            .enumerate()
            .find(|(_, p)| !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()))
        {
            return Err(unstable(
                "node position",
                format!("{p:?}"),
                format!("node {i}"),
                "finite".into(),
            ));
        }
        if !(s.d_xy.is_finite() && s.theta.is_finite()) {
            return Err(unstable(
                "D_xy",
                format!("{} (theta {})", s.d_xy, s.theta),
                "capsule".into(),
                "finite".into(),
            ));
        }
        let mach = s.max_node_speed * 3f64.sqrt();
        if mach > MAX_NODE_MACH {
            let (i, _) = self
                .capsule
                .velocities
                .iter()
                .enumerate()
                .fold(
                    (0, 0.0),
                    |b, (i, u)| if u.norm() > b.1 { (i, u.norm()) } else { b },
                );
            return Err(unstable(
                "node Mach number",
                format!("{mach:.4}"),
                format!("node {i}"),
                format!("{MAX_NODE_MACH}"),
            ));
        }
        let drift = (s.volume / self.volume0 - 1.0).abs();
        if drift > self.scene.output.max_volume_drift {
            return Err(unstable(
                "volume drift |V/V0 - 1|",
                format!("{drift:.3e}"),
                "capsule".into(),
                format!("{}", self.scene.output.max_volume_drift),
            ));
        }
        Ok(())
    }
}
