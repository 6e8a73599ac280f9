//! Bending stiffness against Le 2010 (paper Fig. 4b): a neo-Hookean capsule with Helfrich
//! bending (two-ring quartic curvature fit, c₀ = 0), Ca = 0.05, Eb = 0.0375, V = 1, D_xy(kt)
//! against the digitised Le 2010 curve (late D 0.146; digitisation ±0.005), with Le 2009
//! (0.164) and Pozrikidis 2001 (0.143) plotted as the spread of published bending models.
//! Physics claims: bending resists deformation, so D falls monotonically with Eb
//! (Eb = 0, 0.0375, 0.1), and Eb = 0 is exactly the elastic case (no bending force is built).
//!
//! Quick tier: a = 6 nodes, 1280 triangles, τ = 1.5; Eb = 0, 0.0375 and 0.1 to kt = 2 (Le 2010
//! is steady from kt ≈ 1.5); D is compared across Eb at kt = 2. That Eb = 0 is the elastic case
//! is asserted on the scenes (Eb = 0 written out resolves to the same scene as Eb left out, and
//! a scene determines its run bitwise: `faults`, `capsule_restart`); until 2026-12-18 the Eb = 0
//! run also went on to kt = 4 to meet the tradeoff case's 0.287, the same scene run twice. As
//! in the elastic case the kernel width makes the capsule effectively larger and softer (an O(h/a) bias, +9.9 % on D at Eb = 0), but with
//! bending the over-prediction measured here is only +1.9 % of Le 2010: part of the agreement
//! is a cancellation of errors at this resolution, so the band is the measured error with a
//! small margin, not evidence of convergence. Run time measured on this machine (one
//! thread, alone): 69 s (the bending force costs about 6 ms per step at a = 6).
//! Full tier (`#[ignore]`): the paper's a = 12.5, 5120 triangles, τ = 1, to kt = 3 (it was to
//! kt = 5, the end of the Le 2010 record, and never run: Le 2010 is steady from kt ≈ 1.5,
//! within 0.0007 from there to kt = 3 and 0.001 from kt = 3 to 5, below its digitisation
//! error), late D within ±0.01 of Le 2010 and D still decreasing with Eb. Run on 2026-12-24
//! (`reports/bending_full/`, 84 min on two threads): **passes**, D(kt = 3) = 0.2796, 0.1397,
//! 0.0763 for Eb = 0, 0.0375, 0.1, Le 2010 0.1464 (−0.0067). From a = 6 to 12.5 the bending D
//! fell 0.0098 and crossed Le 2010: the quick tier's +0.0028 is a crossing.
//! Command: `cargo test --release --test verification bending_capsule_full -- --ignored`.

use crate::capsule_common::{d_curve, interp, reference_curve, run_in_folder, run_scene};
use crate::common::{out_dir, sig};
use capsule_lbm::report::plot::{Plot, Series};
use capsule_lbm::scene::Scene;

const CA: f64 = 0.05;
const LE2010: &str = "bending_ca0.05_eb0.0375_le2010.csv";

fn scene(eb: Option<f64>, radius: f64, level: u32, tau: f64, kt: f64) -> String {
    let eb = eb.map_or(String::new(), |e| format!("Eb = {e}\n"));
    format!(
        "[capsule]\nradius = {radius}\nmesh_level = {level}\n[physics]\nCa = {CA}\n{eb}[protocol]\nshear_kt = {kt}\nrecovery_kt = 0.0\n[numerics]\ntau = {tau}\n"
    )
}

struct Row {
    eb: f64,
    /// D at the run's last sample.
    d_end: f64,
    /// D interpolated at `kt`, for the comparison across Eb.
    d_at: f64,
    curve: Vec<(f64, f64)>,
}

/// Runs Eb = 0, 0.0375, 0.1 to `kt` (Le 2010 is steady from kt ≈ 1.5); plots them beside the
/// three published curves. The quick tier runs in memory on one thread; the full tier in run
/// folders under `target/verification/capsule_bending_full/` on every core, reused when
/// finished and resumed when interrupted.
fn sweep(radius: f64, level: u32, tau: f64, kt: f64, tier: &str) -> Vec<Row> {
    let mut plot = Plot::new(
        format!("Bending, Ca = 0.05: this code vs Le 2010 and others ({tier})"),
        "kt",
        "D_xy",
    );
    let mut rows = Vec::new();
    for eb in [0.0, 0.0375, 0.1] {
        let toml = scene(Some(eb), radius, level, tau, kt);
        let curve = if tier == "full" {
            let dir = out_dir("capsule_bending_full").join(format!("Eb={eb}"));
            run_in_folder(&toml, &dir).0
        } else {
            d_curve(&run_scene(&toml, 0.05).1)
        };
        let d_end = curve.last().unwrap().1;
        let d_at = interp(&curve, kt);
        eprintln!("{tier} Eb {eb}: D(end) = {d_end:.4}, D(kt={kt}) = {d_at:.4}");
        plot = plot.with(Series::line(format!("this code, Eb = {eb}"), curve.clone()));
        rows.push(Row {
            eb,
            d_end,
            d_at,
            curve,
        });
    }
    for (name, file) in [
        ("Le 2010, Eb = 0.0375", LE2010),
        ("Le 2009, Eb = 0.0375", "bending_ca0.05_eb0.0375_le2009.csv"),
        (
            "Pozrikidis 2001, Eb = 0.0375",
            "bending_ca0.05_eb0.0375_pozrikidis2001.csv",
        ),
    ] {
        plot = plot.with(Series::points(name, reference_curve(file)));
    }
    plot.write_svg(&out_dir("capsule_bending").join(format!("d_xy_{tier}.svg")))
        .unwrap();
    rows
}

/// D of the bending run against Le 2010: (D_end − Le at the same kt, largest |difference| over
/// the digitised points up to the end).
fn against_le2010(run: &[(f64, f64)]) -> (f64, f64, f64) {
    let reference = reference_curve(LE2010);
    let (end, d_end) = *run.last().unwrap();
    let d_ref = interp(&reference, end);
    let max_diff = reference
        .iter()
        .filter(|(t, _)| *t <= end)
        .map(|(t, d)| (interp(run, *t) - d).abs())
        .fold(0.0, f64::max);
    (d_ref, d_end - d_ref, max_diff)
}

#[test]
fn bending_capsule_quick() {
    // Eb = 0 written out is the same scene as Eb left out (the elastic case's scene).
    assert_eq!(
        Scene::from_toml(&scene(Some(0.0), 6.0, 3, 1.5, 2.0)).unwrap(),
        Scene::from_toml(&scene(None, 6.0, 3, 1.5, 2.0)).unwrap()
    );
    let t0 = std::time::Instant::now();
    let rows = sweep(6.0, 3, 1.5, 2.0, "quick");
    let (d_ref, diff, max_diff) = against_le2010(&rows[1].curve);
    eprintln!(
        "quick: Le 2010 {d_ref:.4}, D - Le {diff:+.4} (relative {:+.3}), max curve diff {max_diff:.4}, {:.1} s",
        diff / d_ref,
        t0.elapsed().as_secs_f64()
    );
    insta::assert_json_snapshot!(
        "bending_quick",
        serde_json::json!({
            "D_kt2": rows.iter().map(|r| serde_json::json!({"Eb": r.eb, "D": sig(r.d_at, 3)})).collect::<Vec<_>>(),
            "D_le2010": sig(d_ref, 3),
            "D_minus_le2010": sig(diff, 3),
            "max_curve_diff": sig(max_diff, 3),
        })
    );
    // Bending resists deformation: D strictly decreases with Eb (measured D(kt = 2) = 0.2809,
    // 0.1494, 0.0829 for Eb = 0, 0.0375, 0.1).
    for w in rows.windows(2) {
        assert!(
            w[1].d_at < w[0].d_at,
            "D(Eb = {}) = {:.4} not below D(Eb = {}) = {:.4}",
            w[1].eb,
            w[1].d_at,
            w[0].eb,
            w[0].d_at
        );
    }
    assert!(
        (DIFF_LO..DIFF_HI).contains(&diff),
        "D {:.4} vs Le 2010 {d_ref:.4}: difference {diff:+.4}",
        rows[1].d_end
    );
    assert!(max_diff < MAX_CURVE_DIFF, "curve differs by {max_diff:.4}");
}

/// Measured D − Le 2010 at kt = 2: +0.0028 (0.1494 against 0.1466; an over-prediction, the
/// kernel's widening); band [0, 0.005), the digitisation error.
const DIFF_LO: f64 = 0.0;
const DIFF_HI: f64 = 0.005;
/// Measured largest |D − Le 2010| over the digitised points up to kt = 2: 0.0032; bound 0.005.
const MAX_CURVE_DIFF: f64 = 0.005;

#[test]
#[ignore = "full tier: the paper's resolution, three runs of 27-29 min on two threads (resumed when interrupted)"]
fn bending_capsule_full() {
    let rows = sweep(12.5, 4, 1.0, 3.0, "full");
    let (d_ref, diff, _) = against_le2010(&rows[1].curve);
    assert!(
        diff.abs() <= 0.01,
        "D {:.4} vs Le 2010 {d_ref:.4}",
        rows[1].d_end
    );
    for w in rows.windows(2) {
        assert!(w[1].d_at < w[0].d_at, "D not decreasing with Eb");
    }
}
