//! The normal mobility of an immersed-boundary shell (issue 13: why the time scales converge
//! slowly): the capsule's marker shell, held in a periodic box, loaded with the normal part
//! 5μ(n·E·n)n of the strain traction (a pure l = 2 normal load, as an elastic membrane's
//! restoring traction mostly is). A continuum shell with the same fluid inside and out moves
//! its shape at u·n = (4/35)·σ a/μ · Y under σ Y n (`app::moment_radii::normal_mobility`); the
//! compliance r is the lattice's over that, 1 for the continuum (`app::normal_mobility` gives
//! the method).
//!
//! Claims, quick tier (cosine kernel, a = 4 at level 3 and a = 8 at level 4, boxes 4a and 6a,
//! τ = 1.5, Re = 1e-3; about 10 s of one core):
//! 1. The shell's shape is slow: r∞ < 1 at both radii (measured 0.729 and 0.916).
//! 2. The deficit e = 1 − r∞ is a second-order error, not the drag's first-order offset
//!    (a fixed δ ≈ 0.49 would give e ≈ 3δ/a, order 1): the observed order from a = 4 to 8,
//!    taking the continuum's r = 1 as the limit, is measured 1.70; asserted in 1.4–2.4 (the
//!    full tier's next step, 8 → 12, measures 1.94).
//!
//! 3. The model: scaled by its own shell's r∞ · a/a_m (`capsule mobility`), the recovery time of
//!    the committed runs `reports/recovery_stages/a{5,8}_ca0.05_cosine_none` (elastic,
//!    Ca = 0.05, V = 1, 1280 triangles) no longer depends on a: raw 0.8614 and 0.7669 (12.3 %
//!    apart, of the a = 8 value; asserted > 8 %), scaled 0.6962 and 0.7001 (0.56 %); asserted
//!    within 1.5 % (about 3× the measured, an eighth of the raw gap). Roma's 3-point kernel at
//!    a = 5 (raw 0.8089) scales to 0.7011, 0.14 % from the cosine's a = 8; held to the same
//!    1.5 %, the bound of the cosine pair. About 15 s more.
//!
//! Full tier (`#[ignore]`, about 10 minutes of one core): `capsule report normal_mobility
//! --tier full` (normal and tangential parts at a = 4, 5, 6, 8, 12; the capsule runs' shells).
//! The continuum limit is the analytic m_2 = 4/35: r∞ extrapolated at second order through
//! a = 8 and 12 is 1 within 0.01 (measured 0.998). `reports/normal_mobility/` holds the run
//! and `scaling.py`, which sets the capsules' kτ beside these r∞.

use crate::common::out_dir;
use capsule_lbm::app::moment_radii::Load;
use capsule_lbm::app::normal_mobility::{self, isolated, order, ShellSpec};
use std::path::Path;

#[test]
fn normal_mobility_quick() {
    let shells = normal_mobility::convergence_ladder(false);
    let rs: Vec<(f64, f64)> = shells
        .iter()
        .map(|&s: &ShellSpec| {
            let i = isolated(s, Load::Normal).unwrap_or_else(|e| panic!("{e}"));
            eprintln!(
                "normal a = {} level {}: r(4a) {:.5}, r(6a) {:.5}, r_inf {:.5}",
                s.a, s.level, i.boxes[0].compliance, i.boxes[1].compliance, i.compliance
            );
            (s.a, i.compliance)
        })
        .collect();
    // Claim 1 (measured 0.729, 0.916).
    for &(a, r) in &rs {
        assert!(
            r < 1.0,
            "a = {a}: r_inf = {r:.5} is not below the continuum's 1"
        );
    }
    // Claim 2 (measured 1.70).
    let p = order(rs[0].0, 1.0 - rs[0].1, rs[1].0, 1.0 - rs[1].1).expect("both below 1");
    eprintln!("observed order of 1 - r_inf from a = 4 to 8: {p:.3}");
    assert!(
        (1.4..2.4).contains(&p),
        "order {p:.3} of the normal mobility's deficit outside 1.4–2.4"
    );
}

#[test]
#[ignore = "full tier: normal and tangential loads at a = 4 ... 12 and the capsule runs' shells, about 10 minutes of one core"]
fn normal_mobility_full() {
    let out = out_dir("normal_mobility_full");
    let r = normal_mobility::report(&out, true, false).unwrap();
    let normal: Vec<_> = r
        .convergence
        .iter()
        .filter(|i| i.load == Load::Normal)
        .collect();
    let at = |a: f64| {
        normal
            .iter()
            .find(|i| i.shell.a == a)
            .map(|i| i.compliance)
            .unwrap()
    };
    // Second-order Richardson through a = 8 and 12 (measured 0.998).
    let (r8, r12) = (at(8.0), at(12.0));
    let r_inf = (r12 * 144.0 - r8 * 64.0) / 80.0;
    eprintln!("r_inf(8) {r8:.5}, r_inf(12) {r12:.5}: limit {r_inf:.4}");
    assert!(
        (r_inf - 1.0).abs() < 0.01,
        "the normal mobility's limit {r_inf:.4} is not the continuum's 4/35 within 1 %"
    );
}

/// Copies a committed run's scene and summary into the case's folder (so that
/// `mobility.json` is written there, not into `reports/`).
fn committed_run(name: &str) -> std::path::PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("reports/recovery_stages")
        .join(name);
    let dst = out_dir("normal_mobility_scaling").join(name);
    std::fs::create_dir_all(&dst).unwrap();
    for f in ["scene.toml", "summary.json"] {
        std::fs::copy(src.join(f), dst.join(f)).unwrap();
    }
    dst
}

#[test]
fn normal_mobility_scales_out_the_recovery_error() {
    let scaled = |name: &str| {
        let m = normal_mobility::scale_run(&committed_run(name)).unwrap_or_else(|e| panic!("{e}"));
        let [raw, s] = m.k_tau_r.expect("a recovery fit");
        eprintln!("{name}: r_inf {:.5}, k tau_r {raw:.4} -> {s:.4}", m.r_inf);
        assert!(m.tested, "{}", m.note);
        (raw, s)
    };
    let (raw5, s5) = scaled("a5_ca0.05_cosine_none");
    let (raw8, s8) = scaled("a8_ca0.05_cosine_none");
    let (_, roma5) = scaled("a5_ca0.05_roma3_none");
    // Measured 12.3 % raw, 0.56 % scaled.
    assert!((raw5 - raw8) / raw8 > 0.08, "raw {raw5:.4} vs {raw8:.4}");
    assert!(
        ((s5 - s8) / s8).abs() < 0.015,
        "scaled k tau_r {s5:.4} (a = 5) vs {s8:.4} (a = 8)"
    );
    // Measured 0.14 %.
    assert!(
        ((roma5 - s8) / s8).abs() < 0.015,
        "scaled k tau_r roma3 a = 5 {roma5:.4} vs cosine a = 8 {s8:.4}"
    );
}
