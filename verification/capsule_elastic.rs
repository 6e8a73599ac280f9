//! Elastic capsule in simple shear against Ramanujan & Pozrikidis 1998 (paper Fig. 4a):
//! neo-Hookean membrane, V = 1, Eb = 0, Ca = 0.025, 0.05, 0.1, 0.2, D_xy(kt) against the
//! digitised curves (digitisation error ±0.005; published codes differ by ±0.02 at Ca ≥ 0.05).
//!
//! Quick tier: a = 6 nodes, 1280 triangles, τ = 1.5, kt = 4 (the gate). At this resolution
//! the immersed boundary's kernel width makes the capsule effectively larger and softer
//! (Krüger et al. 2011: an O(h/a) bias), so D is over-predicted; the band is set from the error
//! measured here and stated below. Full tier (`#[ignore]`): the paper's a = 12.5, 5120
//! triangles, τ = 1, kt = 10, with the issue's ±0.01 on the late-time D.

use crate::capsule_common::{d_curve, interp, reference_curve, run_scene};
use crate::common::{out_dir, sig};
use capsule_lbm::report::plot::{Plot, Series};

fn scene(ca: f64, radius: f64, level: u32, tau: f64, kt: f64) -> String {
    format!(
        "[capsule]\nradius = {radius}\nmesh_level = {level}\n[physics]\nCa = {ca}\n[protocol]\nshear_kt = {kt}\nrecovery_kt = 0.0\n[numerics]\ntau = {tau}\n"
    )
}

/// Runs the four capillary numbers; returns (Ca, D at the end, R&P at the same kt, max curve
/// difference over the reference points).
fn compare(radius: f64, level: u32, tau: f64, kt: f64, tier: &str) -> Vec<(f64, f64, f64, f64)> {
    let mut plot = Plot::new(
        format!("Elastic capsule vs Ramanujan & Pozrikidis 1998 ({tier})"),
        "kt",
        "D_xy",
    );
    let mut rows = Vec::new();
    for ca in [0.025, 0.05, 0.1, 0.2] {
        let (_, samples) = run_scene(&scene(ca, radius, level, tau, kt), 0.05);
        let run = d_curve(&samples);
        let reference = reference_curve(&format!("rp1998_nh_lambda1_ca{ca}.csv"));
        let end = run.last().unwrap().0;
        let d_end = run.last().unwrap().1;
        let d_ref = interp(&reference, end);
        let max_diff = reference
            .iter()
            .filter(|(t, _)| *t <= end)
            .map(|(t, d)| (interp(&run, *t) - d).abs())
            .fold(0.0, f64::max);
        eprintln!("{tier} Ca {ca}: D(kt={end:.2}) = {d_end:.4}, R&P {d_ref:.4}, max curve diff {max_diff:.4}");
        plot = plot
            .with(Series::line(format!("this code, Ca = {ca}"), run))
            .with(Series::points(format!("R&P 1998, Ca = {ca}"), reference));
        rows.push((ca, d_end, d_ref, max_diff));
    }
    plot.write_svg(&out_dir("capsule_elastic").join(format!("d_xy_{tier}.svg")))
        .unwrap();
    rows
}

#[test]
fn elastic_capsule_quick() {
    let rows = compare(6.0, 3, 1.5, 4.0, "quick");
    for &(ca, d, d_ref, max_diff) in &rows {
        let rel = (d - d_ref) / d_ref;
        assert!(
            (BIAS_LO..BIAS_HI).contains(&rel),
            "Ca {ca}: D {d:.4} vs R&P {d_ref:.4} (relative {rel:+.3})"
        );
        assert!(
            max_diff < MAX_CURVE_DIFF,
            "Ca {ca}: curve differs by {max_diff:.4}"
        );
    }
    insta::assert_json_snapshot!(
        "capsule_elastic_quick",
        rows.iter()
            .map(|r| serde_json::json!({"Ca": r.0, "D_end": sig(r.1, 3), "D_rp1998": sig(r.2, 3)}))
            .collect::<Vec<_>>()
    );
}

/// Measured relative over-prediction of the late D at a = 6: +14.6 % (Ca 0.025, where R&P is
/// still rising), +9.9 % (0.05), +3.9 % (0.1), +1.7 % (0.2). It must stay an over-prediction
/// (the kernel's widening of the capsule) and below 17 %.
const BIAS_LO: f64 = 0.0;
const BIAS_HI: f64 = 0.17;
/// Measured largest |D − D_R&P| over the digitised points up to kt = 4: 0.019, 0.025, 0.015,
/// 0.017 for the four Ca; bound 0.03.
const MAX_CURVE_DIFF: f64 = 0.03;

#[test]
#[ignore = "full tier: the paper's resolution, about an hour per capillary number"]
fn elastic_capsule_full() {
    let rows = compare(12.5, 4, 1.0, 10.0, "full");
    for &(ca, d, d_ref, _) in &rows {
        assert!(
            (d - d_ref).abs() <= 0.01,
            "Ca {ca}: D {d:.4} vs R&P {d_ref:.4}"
        );
    }
}
