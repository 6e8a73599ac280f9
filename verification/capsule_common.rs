//! Shared helpers of the capsule cases: running a scene, reading reference curves.
#![allow(dead_code)]

use capsule_lbm::scene::Scene;
use capsule_lbm::sim::{Cadence, Sample, Simulation, Stability};
use std::path::PathBuf;

/// Runs a scene to its end, sampling every `every_kt`.
/// One lattice thread ([`crate::common::one_thread`]).
pub fn run_scene(toml: &str, every_kt: f64) -> (Simulation, Vec<Sample>) {
    crate::common::one_thread(|| run_scene_here(toml, every_kt))
}

fn run_scene_here(toml: &str, every_kt: f64) -> (Simulation, Vec<Sample>) {
    let scene = Scene::from_toml(toml).expect("scene parses");
    let mut sim = Simulation::new(&scene).expect("scene is valid");
    let cadence = Cadence {
        every: ((every_kt / sim.units().k).round() as u64).max(1),
        at_stop: false,
    };
    let mut samples = vec![sim.sample()];
    let total = sim.total_steps();
    sim.run(total, Some(cadence), &mut samples, &mut [&mut Stability])
        .expect("stable");
    (sim, samples)
}

/// A digitised curve `kt,D` from `reference-data/` (comment lines start with `#`).
pub fn reference_curve(file: &str) -> Vec<(f64, f64)> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("reference-data")
        .join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .skip(1)
        .map(|l| {
            let mut it = l.split(',').map(|v| v.trim().parse::<f64>().unwrap());
            (it.next().unwrap(), it.next().unwrap())
        })
        .collect()
}

/// Linear interpolation of a sampled curve at x (clamped to its ends).
pub fn interp(curve: &[(f64, f64)], x: f64) -> f64 {
    if x <= curve[0].0 {
        return curve[0].1;
    }
    for w in curve.windows(2) {
        if x <= w[1].0 {
            let t = (x - w[0].0) / (w[1].0 - w[0].0);
            return w[0].1 + t * (w[1].1 - w[0].1);
        }
    }
    curve[curve.len() - 1].1
}

/// D_xy(kt) of a run.
pub fn d_curve(samples: &[Sample]) -> Vec<(f64, f64)> {
    samples.iter().map(|s| (s.kt, s.d_xy)).collect()
}

/// Runs a scene to its end in the run folder `dir` as `capsule run` does (time series,
/// checkpoints, summary), on every core, prints its cost and returns its (kt, D_xy) rows and
/// summary. A finished run of the same scene there is reused and an interrupted one resumed
/// ([`capsule_lbm::app::run::complete`], what a sweep does for each member), so a full tier of
/// hours survives a stop.
pub fn run_in_folder(toml: &str, dir: &std::path::Path) -> (Vec<(f64, f64)>, serde_json::Value) {
    use capsule_lbm::app::run::{self, RunOptions};
    use capsule_lbm::io::{timeseries, RunFolder};
    let scene = Scene::from_toml(toml).expect("scene parses");
    let opts = RunOptions {
        quiet: true,
        ..Default::default()
    };
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
        .install(|| run::complete(&scene, dir, &opts))
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let folder = RunFolder::new(dir);
    let curve = timeseries::read_columns(&folder.timeseries(), &["kt", "D_xy"])
        .iter()
        .map(|r| (r[0].parse().unwrap(), r[1].parse().unwrap()))
        .collect();
    let summary = folder.read_summary().expect("summary");
    eprintln!(
        "{}: {} s, {} cell updates",
        dir.display(),
        summary["cost"]["wall_seconds"],
        summary["cost"]["cell_updates"]
    );
    (curve, summary)
}
