//! The normal mobility of an immersed-boundary shell (issue 13: why the time scales converge
//! slowly): the capsule's marker shell, held in a periodic box, loaded with the normal part
//! 5μ(n·E·n)n of the strain traction (a pure l = 2 normal load, as an elastic membrane's
//! restoring traction mostly is). A continuum shell with the same fluid inside and out moves
//! its shape at u·n = (4/35)·σ a/μ · Y under σ Y n (`app::moment_radii::drop_mobility_l2` at viscosity ratio 1); the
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
//! 3. The model: scaled by its own shell's r∞ · a/a_m (`capsule mobility`, the shell at the
//!    run's τ = 2), the recovery time of the committed runs
//!    `reports/recovery_stages/a{5,8}_ca0.05_cosine_none` (elastic, Ca = 0.05, V = 1, 1280
//!    triangles) no longer depends on a: raw 0.8614 and 0.7669 (12.3 % apart, of the a = 8
//!    value; asserted > 8 %), scaled 0.6989 and 0.7013 (0.34 %; with the shells at τ = 1.5 of
//!    `reports/normal_mobility/scaling.md` 0.6962 and 0.7001, 0.56 %); asserted within 1.5 %
//!    (about 3× the larger measured, an eighth of the raw gap). Roma's 3-point kernel at a = 5
//!    (raw 0.8089) scales to 0.7040, 0.39 % from the cosine's a = 8 (0.14 % at τ = 1.5); held
//!    to the same 1.5 %, the bound of the cosine pair. About 15 s more.
//!
//! 4. The viscosity field (eqs. 2.9–2.10, μ = λμ inside) about the same shells: the clean
//!    interface's l = 2 mobility is m_2(λ) = 10(λ+1)/((2λ+3)(19λ+16)) (Rallison 1980's drop
//!    relaxation rate over the mode's restoring traction; 0.178 at λ = 0.2, 0.0416 at λ = 5,
//!    against 4/35 = 0.114 at 1). With r the lattice's mobility over m_2(λ), the deficit
//!    1 − r∞ falls at second order towards 0 at λ = 0.2 and 5 as at 1 (a = 4 to 8: measured
//!    orders 1.76 and 1.70, r∞ 0.720 → 0.917 and 0.803 → 0.939); asserted r∞ < 1 and the order
//!    in 1.4–2.4, the bound of claim 2. Were the field's viscosity wrong by a factor, the limit
//!    would not be 1 and the order would fall out of the band (against λ = 1's m_2 the λ = 5
//!    shell's r would be 0.34). About 10 s.
//!
//! 5. The MRT's ghost rates are a discretisation error, not a different fluid: with s_q and s_m
//!    following the viscosity field (`numerics.ghost_rates = "follow"`, Λ inside = Λ outside
//!    instead of V times it; `reports/ghost_rates/`) the λ = 5 shells of claim 4 converge to
//!    the same m_2(5) at second order (measured r∞ 0.771, 0.926; order 1.63; asserted in the
//!    band of claim 2), and their gap to the paper's fixed rates, 0.0316 at a = 4 and 0.0132 at
//!    a = 8, falls at order 1.26 (asserted > 1: a consistent scheme's error, vanishing with a).
//!    In the case of claim 4, about 5 s more.
//!
//! Full tier (`#[ignore]`, about 10 minutes of one core): `capsule report normal_mobility
//! --tier full` (normal and tangential parts at a = 4, 5, 6, 8, 12; the capsule runs' shells).
//! The continuum limit is the analytic m_2 = 4/35: r∞ extrapolated at second order through
//! a = 8 and 12 is 1 within 0.01 (measured 0.998; with the viscosity field 0.9995 at λ = 0.2
//! and 0.9977 at λ = 5, the same bound). `reports/normal_mobility/` holds the run
//! and `scaling.py`, which sets the capsules' kτ beside these r∞.

use crate::common::out_dir;
use capsule_lbm::app::moment_radii::Load;
use capsule_lbm::app::normal_mobility::{self, isolated, order, ShellSpec};
use std::path::Path;

/// Measures `shells` (two radii of one ladder) under the normal load and asserts claims 1–2
/// (or 4) for them: r∞ < 1 at both, and the deficit 1 − r∞ falls at an observed order in
/// 1.4–2.4 from the first radius to the second. Returns (a, r∞) of each shell.
fn deficit_falls_at_second_order(label: &str, shells: &[ShellSpec]) -> Vec<(f64, f64)> {
    let rs: Vec<(f64, f64)> = shells
        .iter()
        .map(|&s| {
            let i = isolated(s, Load::Normal).unwrap_or_else(|e| panic!("{e}"));
            eprintln!(
                "normal {label} a = {} level {}: r(4a) {:.5}, r(6a) {:.5}, r_inf {:.5}",
                s.a, s.level, i.boxes[0].compliance, i.boxes[1].compliance, i.compliance
            );
            (s.a, i.compliance)
        })
        .collect();
    for &(a, r) in &rs {
        assert!(r < 1.0, "{label}, a = {a}: r_inf = {r:.5} is not below 1");
    }
    let p = order(rs[0].0, 1.0 - rs[0].1, rs[1].0, 1.0 - rs[1].1).expect("both below 1");
    eprintln!(
        "{label}: observed order of 1 - r_inf from a = {} to {}: {p:.3}",
        rs[0].0, rs[1].0
    );
    assert!(
        (1.4..2.4).contains(&p),
        "{label}: order {p:.3} of the normal mobility's deficit outside 1.4–2.4"
    );
    rs
}

#[test]
fn normal_mobility_quick() {
    // Claims 1–2 (measured r_inf 0.729, 0.916; order 1.70).
    deficit_falls_at_second_order("V = 1", &normal_mobility::convergence_ladder(false));
}

#[test]
fn viscosity_field_shell_converges_to_the_drop_mobility() {
    // Claim 4 (measured r_inf 0.720, 0.917 and order 1.76 at V = 0.2; 0.803, 0.939 and 1.70
    // at V = 5).
    let ladder = normal_mobility::ratio_ladder(false);
    let at = |lambda: f64| -> Vec<ShellSpec> {
        ladder
            .iter()
            .copied()
            .filter(|s| s.viscosity_ratio == lambda)
            .collect()
    };
    deficit_falls_at_second_order("V = 0.2", &at(0.2));
    let paper = deficit_falls_at_second_order("V = 5", &at(5.0));
    // Claim 5, the same V = 5 shells with following ghost rates (measured: r_inf 0.771, 0.926,
    // order 1.63; gaps to the paper's rates 0.0316, 0.0132, order 1.26).
    let follow: Vec<ShellSpec> = at(5.0)
        .into_iter()
        .map(|s| ShellSpec {
            follow_rates: true,
            ..s
        })
        .collect();
    let follow = deficit_falls_at_second_order("V = 5, following rates", &follow);
    let gap: Vec<(f64, f64)> = paper
        .iter()
        .zip(&follow)
        .map(|(&(a, rp), &(_, rf))| (a, rp - rf))
        .collect();
    for &(a, g) in &gap {
        eprintln!("V = 5, a = {a}: r_inf paper - follow = {g:.5}");
    }
    let p = order(gap[0].0, gap[0].1.abs(), gap[1].0, gap[1].1.abs()).expect("non-zero gaps");
    eprintln!("order of the ghost-rate gap from a = 4 to 8: {p:.3}");
    assert!(
        p > 1.0,
        "the gap between the paper's and the following ghost rates falls at order {p:.3} < 1"
    );
}

#[test]
#[ignore = "full tier: normal and tangential loads at a = 4 ... 12 and the capsule runs' shells, about 10 minutes of one core"]
fn normal_mobility_full() {
    let out = out_dir("normal_mobility_full");
    let r = normal_mobility::report(&out, true, false).unwrap();
    // Second-order Richardson of the normal load's r_inf through a = 8 and 12, against the
    // continuum's 1 (measured 0.998 at V = 1 in `convergence`; 0.9995 at V = 0.2 and 0.9977 at
    // V = 5 in `ratio_convergence`).
    let ladders = [
        (1.0, &r.convergence),
        (0.2, &r.ratio_convergence),
        (5.0, &r.ratio_convergence),
    ];
    for (lambda, ladder) in ladders {
        let at = |a: f64| {
            ladder
                .iter()
                .find(|i| {
                    i.load == Load::Normal && i.shell.a == a && i.shell.viscosity_ratio == lambda
                })
                .map(|i| i.compliance)
                .unwrap()
        };
        let (r8, r12) = (at(8.0), at(12.0));
        let r_inf = (r12 * 144.0 - r8 * 64.0) / 80.0;
        eprintln!("V = {lambda}: r_inf(8) {r8:.5}, r_inf(12) {r12:.5}: limit {r_inf:.4}");
        assert!(
            (r_inf - 1.0).abs() < 0.01,
            "V = {lambda}: the limit {r_inf:.4} is not the continuum's m_2(V) within 1 %"
        );
    }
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
    // Measured 12.3 % raw, 0.34 % scaled.
    assert!((raw5 - raw8) / raw8 > 0.08, "raw {raw5:.4} vs {raw8:.4}");
    assert!(
        ((s5 - s8) / s8).abs() < 0.015,
        "scaled k tau_r {s5:.4} (a = 5) vs {s8:.4} (a = 8)"
    );
    // Measured 0.39 %.
    assert!(
        ((roma5 - s8) / s8).abs() < 0.015,
        "scaled k tau_r roma3 a = 5 {roma5:.4} vs cosine a = 8 {s8:.4}"
    );
}
