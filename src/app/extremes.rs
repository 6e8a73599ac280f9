//! `capsule report extremes`: the corners of the parameter space at a coarse resolution (a = 4,
//! 320 triangles, τ = 1.5 unless the corner is about τ), each either run to the end of a short
//! shear-and-recovery protocol with its invariants held or refused by `check` (the scene's
//! validation and [`crate::units::derive`]) before any step, naming the bound. The table of
//! corners, their outcomes and the deciding bound is written to `extremes.md` and
//! `extremes.json`.

use crate::scene::Scene;
use crate::sim::{Cadence, Event, Observer, SimError, Simulation, Stability};
use crate::Real;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// What a corner is expected to do.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Expect {
    /// Runs to the end with its invariants held.
    Completes,
    /// Refused before any step with a message containing this text (the field and bound).
    Refused(&'static str),
}

/// One corner: a name, the scene lines that differ from the coarse base, and the expectation.
#[derive(Clone, Debug, Serialize)]
pub struct Corner {
    /// What the corner is, e.g. the extreme value it tries.
    pub name: &'static str,
    pub(crate) physics: &'static str,
    pub(crate) tau: Real,
    pub(crate) shear_kt: Real,
    pub(crate) recovery_kt: Real,
    /// The mesh level when the corner needs its own (else the report's).
    pub level: Option<u32>,
    /// Whether it should run to the end or be refused.
    pub expect: Expect,
}

/// How a corner went.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub enum Outcome {
    /// The run reached the end of its protocol.
    Completed {
        /// Coupled steps taken.
        steps: u64,
        /// The largest D_xy of the samples.
        max_d: Real,
        /// D_xy of the last sample.
        final_d: Real,
        /// The largest |V/V₀ − 1| of the samples.
        max_volume_drift: Real,
        /// The smallest membrane area over its initial area.
        min_area_ratio: Real,
        /// The scene's membrane stiffness number (refused above
        /// [`crate::units::MAX_MEMBRANE_STIFFNESS`]).
        membrane_stiffness: Real,
        /// Wall seconds of the run.
        wall_seconds: Real,
    },
    /// Refused before any step, with the message.
    Refused(String),
    /// A run that stopped with an error (the observer's or the membrane's).
    Failed(String),
}

/// The corners of the parameter space: Ca 0.005–0.4, V 0.1–10, η up to 50, G 1–1000, Eb up to 0.1,
/// c₀ ≠ 0, τ of either fluid near ½ and large, and the hardest combinations.
pub fn corners() -> Vec<Corner> {
    use Expect::*;
    let c = |name, physics, tau, expect| Corner {
        name,
        physics,
        tau,
        shear_kt: 1.0,
        recovery_kt: 0.5,
        level: None,
        expect,
    };
    vec![
        c("small Ca", "Ca = 0.005", 1.5, Completes),
        c("large Ca, no bending", "Ca = 0.4\nEb = 0.0", 1.5, Completes),
        c("small V", "V = 0.1", 1.5, Completes),
        c("large V", "V = 10.0", 1.5, Completes),
        c(
            "inner tau near 1/2 (V = 0.01, tau_c = 0.51)",
            "V = 0.01",
            1.5,
            Completes,
        ),
        c(
            "inner tau large (V = 100, tau_c = 100.5)",
            "V = 100.0",
            1.5,
            Refused("physics.V"),
        ),
        c("large eta", "eta = 50.0\nG = 50.0", 1.5, Completes),
        c("small G", "eta = 10.0\nG = 1.0", 1.5, Completes),
        c(
            "large G (Ca = 0.1, eta = 10, G = 1000)",
            "Ca = 0.1\neta = 10.0\nG = 1000.0",
            1.5,
            Refused("explicit membrane step"),
        ),
        c(
            "small Ca with large G",
            "Ca = 0.005\neta = 10.0\nG = 1000.0",
            1.5,
            Refused("explicit membrane step"),
        ),
        c(
            "large V with large eta",
            "V = 10.0\neta = 50.0\nG = 50.0",
            1.5,
            Completes,
        ),
        c(
            "Kelvin-Voigt, eta = 2",
            "eta = 2.0\nG = inf",
            1.5,
            Completes,
        ),
        c(
            "Kelvin-Voigt, eta = 10",
            "eta = 10.0\nG = inf",
            1.5,
            Refused("explicit membrane step"),
        ),
        // Just below the explicit-step limit (8): E_s = 7.9 (Ca = ν k a / 7.9 at a = 4,
        // τ = 1.5) and a Kelvin–Voigt dashpot of stiffness 2.6 μ_s = 7.8 (μ_s = 3.0). At a = 4
        // only. A viscous instability can grow for over a thousand steps before it shows
        // (`crate::units::viscous_weight`): until session 27 the Kelvin–Voigt corner was
        // η = 2.9 (μ_s = 3.87, then accepted), which completed its 960 steps of shear and
        // goes unstable at step 1320 of a longer shear; it now shears for kt 3 (2880 steps)
        // on the finer mesh where the limit is lower, and η = 2.9's neighbour 2.5 is refused.
        c(
            "elastic just below the stiffness limit (E_s = 7.9 at a = 4)",
            "Ca = 1.758e-4",
            1.5,
            Completes,
        ),
        Corner {
            shear_kt: 3.0,
            recovery_kt: 0.5,
            level: Some(3),
            ..c(
                "Kelvin-Voigt just below the limit (eta = 2.25, 1280 triangles, kt 3)",
                "eta = 2.25\nG = inf",
                1.5,
                Completes,
            )
        },
        Corner {
            level: Some(3),
            ..c(
                "Kelvin-Voigt just above the limit (eta = 2.5, 1280 triangles; unstable at step 1450 of a longer shear)",
                "eta = 2.5\nG = inf",
                1.5,
                Refused("explicit membrane step"),
            )
        },
        Corner {
            level: Some(3),
            ..c(
                "SLS with tau_1 near one step (Ca = 0.1, eta = 10, G = 2000, tau = 1; unstable at step 3363)",
                "Ca = 0.1\neta = 10.0\nG = 2000.0",
                1.0,
                Refused("explicit membrane step"),
            )
        },
        c("bending Eb = 0.1", "Eb = 0.1", 1.5, Completes),
        // Large Ca with bending over a longer shear (kt 6): 320 triangles invert an element at
        // kt 4.4 (measured), 1280 run.
        Corner {
            shear_kt: 6.0,
            recovery_kt: 1.0,
            level: Some(2),
            ..c(
                "large Ca with bending, coarsest mesh (Ca = 0.4, Eb = 0.025, kt 6)",
                "Ca = 0.4\nEb = 0.025",
                2.0,
                Refused("capsule.mesh_level"),
            )
        },
        Corner {
            shear_kt: 6.0,
            recovery_kt: 1.0,
            level: Some(3),
            ..c(
                "large Ca with bending, 1280 triangles (Ca = 0.4, Eb = 0.025, kt 6)",
                "Ca = 0.4\nEb = 0.025",
                2.0,
                Completes,
            )
        },
        Corner {
            shear_kt: 6.0,
            recovery_kt: 1.0,
            ..c(
                "large Ca, no bending, kt 6",
                "Ca = 0.4\nEb = 0.0",
                2.0,
                Completes,
            )
        },
        c(
            "bending with small Ca",
            "Ca = 0.005\nEb = 0.1",
            1.5,
            Completes,
        ),
        c(
            "spontaneous curvature c0 = -2",
            "Eb = 0.05\nc0 = -2.0",
            1.5,
            Completes,
        ),
        c(
            "spontaneous curvature c0 = 2",
            "Eb = 0.05\nc0 = 2.0",
            1.5,
            Completes,
        ),
        Corner {
            shear_kt: 0.3,
            recovery_kt: 0.2,
            ..c(
                "outer tau near 1/2 (tau = 0.55)",
                "Ca = 0.05",
                0.55,
                Completes,
            )
        },
        c(
            "outer tau large, small Ca (tau = 3, Ca = 0.005)",
            "Ca = 0.005",
            3.0,
            Completes,
        ),
        c("outer tau 5: wall Mach", "Ca = 0.05", 5.0, Refused("Mach")),
    ]
}

/// The corner's scene at radius `a` and mesh `level`.
pub fn scene_text(c: &Corner, a: Real, level: u32) -> String {
    format!(
        "[capsule]\nradius = {a}\nmesh_level = {level}\n[physics]\n{}\n[protocol]\nshear_kt = {}\nrecovery_kt = {}\n[numerics]\ntau = {}\n",
        c.physics,
        c.shear_kt,
        c.recovery_kt,
        c.tau,
        level = c.level.unwrap_or(level)
    )
}

/// Runs (or refuses) one corner.
pub(crate) fn evaluate(c: &Corner, a: Real, level: u32) -> Outcome {
    let scene = match Scene::from_toml(&scene_text(c, a, level)) {
        Ok(s) => s,
        Err(e) => return Outcome::Refused(e.to_string()),
    };
    let t0 = Instant::now();
    let mut sim = match Simulation::new(&scene) {
        Ok(s) => s,
        Err(e) => return Outcome::Refused(e.to_string()),
    };
    let total = sim.total_steps();
    let mut invariants = Invariants {
        area0: sim.area0(),
        volume0: sim.volume0(),
        max_d: 0.0,
        drift: 0.0,
        min_area: Real::INFINITY,
    };
    let cadence = Cadence {
        every: (total / 200).max(1),
        at_stop: false,
    };
    let mut samples = Vec::new();
    if let Err(e) = sim.run(
        total,
        Some(cadence),
        &mut samples,
        &mut [&mut Stability, &mut invariants],
    ) {
        return Outcome::Failed(e.to_string());
    }
    let s = sim.sample();
    Outcome::Completed {
        steps: sim.step(),
        max_d: invariants.max_d,
        final_d: s.d_xy,
        max_volume_drift: invariants.drift,
        min_area_ratio: invariants.min_area,
        membrane_stiffness: sim.units().membrane_stiffness,
        wall_seconds: t0.elapsed().as_secs_f64(),
    }
}

/// The largest D, the largest volume drift and the smallest area of a corner's samples.
struct Invariants {
    area0: Real,
    volume0: Real,
    max_d: Real,
    drift: Real,
    min_area: Real,
}

impl Observer for Invariants {
    fn after_step(&mut self, e: &Event) -> Result<(), SimError> {
        if let Some(s) = e.sample() {
            self.max_d = Real::max(self.max_d, s.d_xy);
            self.drift = Real::max(self.drift, (s.volume / self.volume0 - 1.0).abs());
            self.min_area = Real::min(self.min_area, s.area / self.area0);
        }
        Ok(())
    }
}

/// Whether an outcome is what the corner expects.
pub fn as_expected(c: &Corner, o: &Outcome) -> bool {
    match (c.expect, o) {
        (Expect::Completes, Outcome::Completed { max_d, final_d, .. }) => {
            max_d.is_finite() && *max_d < 1.0 && final_d.is_finite()
        }
        (Expect::Refused(text), Outcome::Refused(m)) => m.contains(text),
        _ => false,
    }
}

/// Evaluates every corner (in parallel over corners; a run's result does not depend on the
/// thread count) and writes `extremes.md` and `extremes.json` into `out`.
pub fn report(out: &Path, a: Real, level: u32) -> Result<Vec<(Corner, Outcome)>, String> {
    use rayon::prelude::*;
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let cs = corners();
    let outcomes: Vec<Outcome> = cs.par_iter().map(|c| evaluate(c, a, level)).collect();
    let mut md = format!("# Extremes: a = {a}, mesh level {level}\n\nEach corner runs a short protocol (shear, then recovery; kt given) with the stability observer on (NaN, node Mach 0.1, volume drift 5 %, inverted element), or is refused by `capsule check` before any step. `membrane stiffness` is the explicit-step number of `capsule_lbm::units::membrane_stiffness` (limit {}).\n\n| corner | scene | tau | kt | expected | outcome | deciding bound / invariants |\n|---|---|---|---|---|---|---|\n", crate::units::MAX_MEMBRANE_STIFFNESS);
    for (c, o) in cs.iter().zip(&outcomes) {
        let expected = match c.expect {
            Expect::Completes => "completes".to_string(),
            Expect::Refused(t) => format!("refused ({t})"),
        };
        let (what, detail) = match o {
            Outcome::Completed {
                steps,
                max_d,
                final_d,
                max_volume_drift,
                min_area_ratio,
                membrane_stiffness,
                wall_seconds,
            } => (
                "completed".to_string(),
                format!("{steps} steps, max D {max_d:.4}, final D {final_d:.4}, volume drift {max_volume_drift:.1e}, min area/area0 {min_area_ratio:.4}, membrane stiffness {membrane_stiffness:.3}, {wall_seconds:.1} s"),
            ),
            Outcome::Refused(m) => ("refused".to_string(), m.replace('|', "/")),
            Outcome::Failed(m) => ("FAILED".to_string(), m.replace('|', "/")),
        };
        let mark = if as_expected(c, o) {
            ""
        } else {
            " (UNEXPECTED)"
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {}+{} | {expected} | {what}{mark} | {detail} |",
            c.name,
            c.physics.replace('\n', ", "),
            c.tau,
            c.shear_kt,
            c.recovery_kt
        );
    }
    std::fs::write(out.join("extremes.md"), &md).map_err(|e| e.to_string())?;
    let json: Vec<_> = cs
        .iter()
        .zip(&outcomes)
        .map(|(c, o)| serde_json::json!({"corner": c, "outcome": o, "as_expected": as_expected(c, o)}))
        .collect();
    std::fs::write(
        out.join("extremes.json"),
        serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?,
    )
    .map_err(|e| e.to_string())?;
    Ok(cs.into_iter().zip(outcomes).collect())
}
