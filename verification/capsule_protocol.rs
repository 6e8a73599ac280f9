//! The capsule protocol and its limits:
//! - **Small deformation**: at Ca = 0.0125 the steady D/Ca approaches the small-deformation
//!   value 25/4 (Barthès-Biesel, paper's Ca) and θ approaches π/4 from below.
//! - **Recovery**: after the stop the capsule returns towards a sphere (D → 0) and its area
//!   recovers; the two start/stop modes (impulsive, walls only) are compared.
//! - **Determinism**: one and two threads give bitwise the same capsule and lattice, with the
//!   viscosity field, the SLS history and bending all on.
//! Quick tier a = 6 (1280 triangles), τ = 1.5, except the recovery case at a = 4 (1280
//! triangles: a qualitative claim, at a seventh of the cost); tolerances are the errors
//! measured there.

use crate::capsule_common::{d_curve, run_scene};
use crate::common::{out_dir, sig};
use capsule_lbm::report::plot::{Plot, Series};
use capsule_lbm::scene::Scene;
use capsule_lbm::sim::Simulation;
use std::f64::consts::PI;

#[test]
fn small_deformation_limit() {
    let ca = 0.0125;
    // With the radius correction (the paper's method over-predicts D/Ca by 14 % here: 7.10 at
    // a = 6, τ = 1.5); τ = 2 takes two thirds of the steps (D moves by ≤ 1e-3 relative between
    // τ = 1.5 and 2 in `reports/bias/`).
    let toml = format!("[capsule]\nradius = 6.0\nmesh_level = 3\n[physics]\nCa = {ca}\n[protocol]\nshear_kt = 3.0\nrecovery_kt = 0.0\n[numerics]\ntau = 2.0\nradius_correction = \"hydrodynamic\"\n");
    let (_, samples) = run_scene(&toml, 0.05);
    let last = samples.last().unwrap();
    let ratio = last.d_xy / ca;
    eprintln!(
        "small deformation: D/Ca = {ratio:.4} (25/4 = 6.25), theta/pi = {:.4}",
        last.theta / PI
    );
    Plot::new("Small deformation, Ca = 0.0125", "kt", "D / Ca")
        .with(Series::line(
            "this code (a = 6, 1280 triangles, tau = 2, radius correction)",
            samples.iter().map(|s| (s.kt, s.d_xy / ca)).collect(),
        ))
        .with(Series::line("25/4", vec![(0.0, 6.25), (3.0, 6.25)]))
        .write_svg(&out_dir("capsule_protocol").join("small_deformation.svg"))
        .unwrap();
    // Measured with the correction: D/Ca = 6.62 at a = 6 (+5.9 %; the paper's method 7.10,
    // +13.6 %), 6.42 at a = 8 (+2.7 %, `reports/bias/`). Bound: within 8 % of 25/4 at this
    // a = 6 (it was a 20 % band on the paper's method). A regression check: D here is read
    // at kt = 3, where a mesh finer than the kernel resolves has drifted it by an amount that
    // does not scale with Ca. The physics claim, the slope dD/dCa converging to 25/4 and the
    // paper's method being the corrected capsule at radius a + δ, is
    // `capsule_small_deformation`.
    assert!(
        (ratio / 6.25 - 1.0).abs() < SMALL_DEF_BOUND,
        "D/Ca = {ratio}"
    );
    // θ below π/4 (measured 0.221 π).
    assert!(
        last.theta < PI / 4.0 && last.theta > 0.2 * PI,
        "theta = {}",
        last.theta
    );
    insta::assert_json_snapshot!(
        "small_deformation",
        serde_json::json!({"D_over_Ca": sig(ratio, 3), "theta_over_pi": sig(last.theta / PI, 3)})
    );
}

/// See `small_deformation_limit`.
const SMALL_DEF_BOUND: f64 = 0.08;

#[test]
fn recovery_in_both_start_stop_modes() {
    let mut plot = Plot::new(
        "Shear then recovery, Ca = 0.05 (a = 4, 1280 triangles, tau = 1.5)",
        "kt",
        "D_xy",
    );
    let mut rows = Vec::new();
    for mode in ["impulsive", "walls"] {
        let toml = format!("[capsule]\nradius = 4.0\nmesh_level = 3\n[protocol]\nshear_kt = 2.5\nrecovery_kt = 2.5\nstart = \"{mode}\"\n[numerics]\ntau = 1.5\n");
        let (sim, samples) = run_scene(&toml, 0.05);
        let stop = samples
            .iter()
            .filter(|s| s.kt <= 2.5 + 1e-9)
            .last()
            .unwrap();
        let last = samples.last().unwrap();
        let area_excess_stop = stop.area / sim.area0() - 1.0;
        let area_excess_end = last.area / sim.area0() - 1.0;
        let vol = samples
            .iter()
            .map(|s| (s.volume / sim.volume0() - 1.0).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "{mode}: D(stop) {:.4} D(end) {:.4} area excess {area_excess_stop:.4} -> {area_excess_end:.4}, max volume drift {vol:.2e}",
            stop.d_xy, last.d_xy
        );
        // Recovery: D falls by more than 5x over kt = 2.5 (measured at a = 4: 0.279 -> 0.021
        // impulsive, 0.278 -> 0.025 walls only; at a = 6 0.285 -> 0.012 and 0.284 -> 0.015).
        assert!(
            last.d_xy < stop.d_xy / 5.0,
            "{mode}: D {} -> {}",
            stop.d_xy,
            last.d_xy
        );
        assert!(
            area_excess_end < area_excess_stop / 5.0,
            "{mode}: area does not recover"
        );
        // Volume: measured drift at a = 4 1.54e-3 (impulsive: the stop resets the fluid) and
        // 5.9e-4 (walls only); at a = 6 it was ≤ 1.1e-3. Bound 2e-3, unchanged.
        assert!(vol < 2e-3, "{mode}: volume drift {vol}");
        plot = plot.with(Series::line(mode, d_curve(&samples)));
        rows.push(serde_json::json!({"mode": mode, "D_stop": sig(stop.d_xy, 3), "D_end": sig(last.d_xy, 3)}));
    }
    plot.write_svg(&out_dir("capsule_protocol").join("recovery_modes.svg"))
        .unwrap();
    insta::assert_json_snapshot!("recovery_modes", rows);
}

#[test]
fn one_and_two_threads_give_the_same_capsule() {
    let toml = "[capsule]\nradius = 4.0\nmesh_level = 2\n[physics]\nCa = 0.1\nV = 3.0\neta = 2.0\nG = 20.0\nEb = 0.02\n[protocol]\nshear_kt = 0.05\nrecovery_kt = 0.02\n[numerics]\ntau = 1.0\n[domain]\nsize_radii = [10.0, 10.0, 8.0]\n";
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sim = Simulation::new(&Scene::from_toml(toml).unwrap()).unwrap();
            let total = sim.total_steps();
            sim.run(total, None, &mut Vec::new(), &mut []).unwrap();
            let pos: Vec<u64> = sim
                .capsule()
                .positions
                .iter()
                .flat_map(|p| [p.x, p.y, p.z])
                .map(f64::to_bits)
                .collect();
            let pops: Vec<u64> = sim
                .lattice()
                .populations()
                .iter()
                .map(|v| v.to_bits())
                .collect();
            (sim.step(), pos, pops)
        })
    };
    let (a, b) = (run(1), run(2));
    assert!(a.0 > 100, "the run must take steps ({})", a.0);
    assert!(
        a.1 == b.1,
        "capsule positions differ between 1 and 2 threads"
    );
    assert!(
        a.2 == b.2,
        "lattice populations differ between 1 and 2 threads"
    );
}
