//! The hydrodynamic radius of an immersed-boundary sphere (issue 13, item 1; Krüger, Varnik &
//! Raabe 2011): a marker sphere of radius a (the capsule's icosphere) loaded with a uniform
//! traction in a periodic box moves as a rigid sphere of radius a_h = a + δ, with the
//! Hasimoto (1959) / Sangani & Acrivos (1982) periodic-array drag F = 6πμ a_h V K(a_h/L)
//! (`app::hydrodynamic_radius` gives the method and why it was chosen).
//!
//! Claims, quick tier (cosine kernel, a = 4 and 6, τ = 1.5, Re ≈ 1e-3, < 30 s):
//! 1. The periodic correction is Hasimoto's: δ from a single box at L = 16 and 24 (φ = 0.065,
//!    0.019) agrees to the measured 0.0085, where the uncorrected Stokes drag would give
//!    a_h = 1/M = 16.0 and 9.2.
//! 2. δ is a length, not a fraction of a: from a = 4 to 6 the extrapolated δ changes by the
//!    measured −0.019, where a relative offset (δ ∝ a) would add +0.26.
//! 3. (Regression check, not physics:) the sub-grid scatter of δ over three centre positions
//!    stays at its measured 0.004.
//! Full tier (`#[ignore]`): the whole ladder of the report (3 kernels, a = 4 … 16), the free
//! fit of the image coefficient at a = 4 (L = 16 … 64) against Hasimoto's 2.837297, and the
//! slope of a_h against a.

use crate::common::{out_dir, sig};
use capsule_lbm::analysis::convergence::fit_line;
use capsule_lbm::app::hydrodynamic_radius::{
    extrapolate, level_for, measure, mobility, radius_of_drag, Case, KernelKind, Measurement,
    OFFSETS,
};

fn case(a: f64, l: usize, offset: [f64; 3], kernel: KernelKind) -> Case {
    Case {
        a,
        mesh_level: level_for(a, 0.7),
        l,
        tau: 1.5,
        kernel,
        offset,
        re: 1e-3,
    }
}

fn run(c: Case) -> Measurement {
    let m = measure(&c).unwrap_or_else(|e| panic!("{e}"));
    eprintln!(
        "{} a = {} L = {} offset {:?}: a_h = {:.5}, delta = {:+.5}, Re = {:.1e}, {} steps, {:.1} s",
        c.kernel.name(),
        c.a,
        c.l,
        c.offset,
        m.a_h,
        m.delta,
        m.re,
        m.steps,
        m.wall_seconds
    );
    m
}

/// Sub-grid scatter of the single-box δ: max − min over the centres.
fn scatter(ms: &[Measurement]) -> f64 {
    let d: Vec<f64> = ms.iter().map(|m| m.delta).collect();
    d.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - d.iter().cloned().fold(f64::INFINITY, f64::min)
}

#[test]
fn hydrodynamic_radius_quick() {
    let k = KernelKind::Cosine;
    let a4_16: Vec<Measurement> = OFFSETS.iter().map(|&o| run(case(4.0, 16, o, k))).collect();
    let a4_24: Vec<Measurement> = OFFSETS.iter().map(|&o| run(case(4.0, 24, o, k))).collect();
    let a6_24 = run(case(6.0, 24, OFFSETS[0], k));
    // Consistency of the single-box solver with the extrapolation's inverse.
    assert!((radius_of_drag(1.0 / mobility(&a4_24[0]), 24.0).unwrap() - a4_24[0].a_h).abs() < 1e-9);
    let a6_36 = run(case(6.0, 36, OFFSETS[0], k));

    // 1. Hasimoto's correction: single-box δ at L = 16 and 24 (centred).
    let (d16, d24) = (a4_16[0].delta, a4_24[0].delta);
    let raw16 = 1.0 / mobility(&a4_16[0]);
    let raw24 = 1.0 / mobility(&a4_24[0]);
    eprintln!("single-box delta L = 16: {d16:.5}, L = 24: {d24:.5}; uncorrected a_h {raw16:.2}, {raw24:.2}");
    // Measured |d16 − d24| = 0.0085: the O(φ) image term of the smeared shell differs from a
    // rigid sphere's (the full tier fits it); 0.02 is that with the sub-grid scatter.
    assert!((d16 - d24).abs() < 0.02, "{d16} vs {d24}");
    assert!(
        (raw16 - raw24).abs() > 4.0,
        "the uncorrected radii should differ by L-scale amounts"
    );

    // 2. δ is a length: extrapolated to the isolated sphere from two boxes (4a, 6a).
    let (ah4, _) = extrapolate(16.0, mobility(&a4_16[0]), 24.0, mobility(&a4_24[0])).unwrap();
    let (ah6, _) = extrapolate(24.0, mobility(&a6_24), 36.0, mobility(&a6_36)).unwrap();
    let (dl4, dl6) = (ah4 - 4.0, ah6 - 6.0);
    eprintln!("extrapolated delta a = 4: {dl4:.5}, a = 6: {dl6:.5}");
    // Measured δ6 − δ4 = −0.019 (the full tier shows δ falling slowly with a, and the (4a, 6a)
    // extrapolation 0.0075 high at a = 4 against L = 32–64); 0.05 bounds that with room for
    // the sub-grid scatter, and is a fifth of what a relative offset would give (+0.26).
    assert!((dl6 - dl4).abs() < 0.05, "delta a = 4: {dl4}, a = 6: {dl6}");
    assert!(
        (dl6 - 1.5 * dl4).abs() > 0.2,
        "a relative offset is not rejected"
    );
    assert!(
        dl4 > 0.4 && dl6 > 0.4,
        "the IBM sphere is larger than its markers by ~h/2"
    );

    // 3. Regression check: sub-grid scatter (max − min over the three centres), measured
    // 0.0039 (L = 16) and 0.0041 (L = 24).
    let (s16, s24) = (scatter(&a4_16), scatter(&a4_24));
    eprintln!("sub-grid scatter L = 16: {s16:.5}, L = 24: {s24:.5}");
    assert!(s16 < 0.006 && s24 < 0.006, "{s16} {s24}");

    insta::assert_json_snapshot!(
        "hydrodynamic_radius_quick",
        serde_json::json!({
            "delta_single_box_L16": sig(d16, 3),
            "delta_single_box_L24": sig(d24, 3),
            "delta_extrapolated_a4": sig(dl4, 3),
            "delta_extrapolated_a6": sig(dl6, 3),
        })
    );
}

#[test]
#[ignore]
fn hydrodynamic_radius_full() {
    use capsule_lbm::app::hydrodynamic_radius::report;
    let out = out_dir("ibm_hydrodynamic_radius");
    let ms = report(&out, true, false).unwrap();
    let ex = capsule_lbm::app::hydrodynamic_radius::extrapolated(&ms);
    // Hasimoto's image coefficient: free fit of M = A − B/L + C/L³ at a = 4 (cosine, centred)
    // over the ladder's boxes L = 16, 24, 32, 48.
    let pts: Vec<(f64, f64)> = ms
        .iter()
        .filter(|m| {
            m.case.kernel == KernelKind::Cosine && m.case.a == 4.0 && m.case.offset == OFFSETS[0]
        })
        .map(|m| (m.case.l as f64, mobility(m)))
        .collect();
    assert!(pts.len() >= 4);
    let b = free_image_coefficient(&pts);
    eprintln!("free-fit image coefficient B = {b:.4} (Hasimoto 2.837297)");
    // Measured 2.833-2.836 from three-box subsets (0.15 % below the theory); 0.01 is 0.35 %.
    assert!((b - 2.837297).abs() < 0.01, "B = {b}");
    for k in KernelKind::ALL {
        let pts: Vec<(f64, f64)> = ex
            .iter()
            .filter(|e| e.kernel == k)
            .map(|e| (e.a, e.a_h))
            .collect();
        if pts.len() < 3 {
            continue;
        }
        let (s, d0) = fit_line(&pts).unwrap();
        let deltas: Vec<f64> = pts.iter().map(|p| p.1 - p.0).collect();
        eprintln!("{}: a_h = {s:.4} a + {d0:.4}; deltas {deltas:?}", k.name());
        // A length-scale offset: slope 1 (measured 0.9984, 0.9974, 0.9958 for cosine a = 4-16,
        // Peskin a = 4-12, Roma a = 4-8,
        // where a relative offset δ/a ≈ 0.1 would give 1.1); 0.01 is three times the measured
        // deviation. δ₀ is the offset itself (≈ h/2).
        assert!((s - 1.0).abs() < 0.01, "{}: slope {s}", k.name());
        assert!(d0 > 0.3, "{}: offset {d0}", k.name());
    }
}

/// Least-squares fit of M = A − B/L + C/L³; returns B.
fn free_image_coefficient(pts: &[(f64, f64)]) -> f64 {
    // Normal equations of the 3-parameter linear model in (1, −1/L, 1/L³).
    let mut ata = [[0.0; 3]; 3];
    let mut atb = [0.0; 3];
    for &(l, m) in pts {
        let r = [1.0, -1.0 / l, 1.0 / l.powi(3)];
        for i in 0..3 {
            for j in 0..3 {
                ata[i][j] += r[i] * r[j];
            }
            atb[i] += r[i] * m;
        }
    }
    // Gaussian elimination.
    for i in 0..3 {
        let p = ata[i][i];
        for j in 0..3 {
            ata[i][j] /= p;
        }
        atb[i] /= p;
        for r in 0..3 {
            if r != i {
                let f = ata[r][i];
                for j in 0..3 {
                    ata[r][j] -= f * ata[i][j];
                }
                atb[r] -= f * atb[i];
            }
        }
    }
    atb[1]
}

/// `numerics.radius_correction`: an unknown value is refused naming the field; `hydrodynamic`
/// puts the markers at a − δ(kernel) with δ from this case's table, `none` at a.
#[test]
fn radius_correction_is_validated_and_applied() {
    use capsule_lbm::ibm::hydrodynamic::{membrane_radius, radius_offset};
    use capsule_lbm::scene::Scene;
    let scene = |c: &str| {
        Scene::from_toml(&format!(
            "[capsule]\nradius = 5.0\nmesh_level = 2\n[numerics]\nradius_correction = \"{c}\"\n"
        ))
        .unwrap()
    };
    let e = scene("hydro").validate().unwrap_err().to_string();
    assert!(
        e.contains("numerics.radius_correction") && e.contains("hydro"),
        "{e}"
    );
    for c in ["none", "hydrodynamic"] {
        scene(c).validate().unwrap();
    }
    let d = radius_offset("cosine").unwrap();
    assert_eq!(
        membrane_radius(5.0, "cosine", "hydrodynamic"),
        Some(5.0 - d)
    );
    assert_eq!(membrane_radius(5.0, "cosine", "none"), Some(5.0));
    // The paper's scenes stay byte-identical: `none` is not written to the resolved scene.
    let toml = toml::to_string(&scene("none")).unwrap();
    assert!(!toml.contains("radius_correction"), "{toml}");
}
