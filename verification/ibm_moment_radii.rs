//! The stresslet and rotlet radii of an immersed-boundary sphere (issue 13, items 1–2): the
//! capsule's marker shell loaded with a rigid sphere's straining traction 5μE·n or rotating
//! traction 3μΩ×n in a periodic box strains or rotates as a continuum shell of radius a_S or
//! a_R (`app::moment_radii` gives the method). A capsule in shear has no net force: these are
//! the radii its deformation and tank-treading see, beside the drag radius a_h of
//! `ibm_hydrodynamic_radius`.
//!
//! Claims, quick tier (cosine kernel, a = 4, L = 16, 24, 32, τ = 1.5, Re = 1e-3, ~5 s):
//! 1. The rotlet's periodic images are O(L⁻³) (the gradient of a rotlet array at the origin is a
//!    lattice sum of 1/r³): the coefficients c of r(L) = r∞ + c/L³ from the pairs (16, 24) and
//!    (24, 32) agree to 1 % (measured 0.4 %).
//! 2. The two moments see one radius (the single-length-scale hypothesis of Krüger, Varnik &
//!    Raabe 2011, for the force dipoles): a_S − a and a_R − a from the pair (24, 32) agree to
//!    0.02 lattice units (measured 0.004). The strain's image law is not a clean L⁻³ (the
//!    pairs' c are 91.6 and 170), so its pair (24, 32) carries an extrapolation error, measured
//!    against (32, 48) at 0.001.
//!
//! Full tier (`#[ignore]`, ~25 min on one core): the report's ladder (cosine a = 4 … 16, Peskin
//! 4 … 12, Roma 4 and 8); at a ≥ 8 the stresslet and rotlet offsets of each 4-point kernel lie
//! within 0.05 of the drag offset of `reports/hydrodynamic_radius/` (0.4825 at a = 8, 0.4871 at
//! a = 12): one length scale for the monopole and the dipoles, as the radius correction
//! assumes. `reports/moment_radii/` holds the run and its reading.

use crate::common::out_dir;
use capsule_lbm::app::hydrodynamic_radius::{level_for, KernelKind};
use capsule_lbm::app::moment_radii::{self, extrapolate, measure, Case, Load, Measurement};

fn run(a: f64, l: usize, load: Load) -> Measurement {
    let c = Case {
        a,
        mesh_level: level_for(a, 0.7),
        l,
        tau: 1.5,
        kernel: KernelKind::Cosine,
        load,
        re: 1e-3,
        viscosity_ratio: 1.0,
        follow_rates: false,
        heaviside_half_width: 2.0,
        heaviside_shift: 0.0,
    };
    let m = measure(&c).unwrap_or_else(|e| panic!("{e}"));
    eprintln!(
        "{} a = {a} L = {l}: compliance {:.6}, radius {:.5} (delta {:+.5}), {} steps",
        load.name(),
        m.compliance,
        m.radius,
        m.delta,
        m.steps
    );
    m
}

/// c of r = r∞ + c/L³ through two measurements.
fn image(m1: &Measurement, m2: &Measurement) -> f64 {
    let x = |m: &Measurement| (m.case.l as f64).powi(-3);
    (m1.compliance - m2.compliance) / (x(m1) - x(m2))
}

fn isolated(m1: &Measurement, m2: &Measurement) -> f64 {
    extrapolate(
        m1.case.a,
        m1.case.l as f64,
        m1.compliance,
        m2.case.l as f64,
        m2.compliance,
    )
    .unwrap()
    .0 - m1.case.a
}

#[test]
fn moment_radii_quick() {
    let rot: Vec<Measurement> = [16, 24, 32]
        .iter()
        .map(|&l| run(4.0, l, Load::Rotation))
        .collect();
    let strain: Vec<Measurement> = [24, 32]
        .iter()
        .map(|&l| run(4.0, l, Load::Strain))
        .collect();
    // Claim 1: the rotlet images' L^-3 law (measured 263.7 and 264.8, 0.4 %).
    let (c1, c2) = (image(&rot[0], &rot[1]), image(&rot[1], &rot[2]));
    assert!(
        ((c1 - c2) / c2).abs() < 0.01,
        "rotlet image coefficients {c1:.1} and {c2:.1} differ by more than 1 %"
    );
    // Claim 2: one radius for both moments (measured 0.5843 and 0.5805).
    let (d_s, d_r) = (isolated(&strain[0], &strain[1]), isolated(&rot[1], &rot[2]));
    eprintln!("a = 4 isolated: stresslet delta {d_s:.4}, rotlet delta {d_r:.4}");
    assert!(
        (d_s - d_r).abs() < 0.02,
        "stresslet offset {d_s:.4} and rotlet offset {d_r:.4} differ by more than 0.02"
    );
}

#[test]
#[ignore = "full tier: 58 measurements up to a = 16 in a 96^3 box, about 35 minutes of one core"]
fn moment_radii_full() {
    let out = out_dir("moment_radii_full");
    let ms = moment_radii::report(&out, true, false).unwrap();
    // The drag offsets of reports/hydrodynamic_radius/ (isolated sphere) at a = 8 and 12.
    let drag = |kernel: KernelKind, a: f64| match (kernel, a as u32) {
        (KernelKind::Cosine, 8) => Some(0.4825),
        (KernelKind::Cosine, 12) => Some(0.4871),
        (KernelKind::Peskin4, 8) => Some(0.4816),
        (KernelKind::Peskin4, 12) => Some(0.4865),
        _ => None,
    };
    let mut judged = 0;
    for e in moment_radii::extrapolated(&ms) {
        if let Some(d) = drag(e.kernel, e.a) {
            judged += 1;
            assert!(
                (e.delta - d).abs() < 0.05,
                "{} {} a = {}: offset {:.4} against the drag's {d}",
                e.kernel.name(),
                e.load.name(),
                e.a,
                e.delta
            );
        }
    }
    assert_eq!(judged, 8, "every 4-point kernel, load and a = 8, 12 judged");
}
