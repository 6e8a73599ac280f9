//! Convergence (paper Fig. 3): `capsule report convergence` on the paper's convergence capsule
//! (Ca = 0.05, η = 10, G = 50). Quick tier: mesh levels 1–3 at a = 4 and a = 4, 5, 6 at level
//! 2, kt = 1 (about 20 s). Measured: mesh study D = 0.17748, 0.18313, 0.18503, observed order
//! 1.57, Richardson D = 0.18599; the lattice study at this coarse a is not monotone (0.18313,
//! 0.18375, 0.18275: the level-2 mesh is coarser than the lattice at a = 6), which the report
//! says instead of giving an order. Full tier (`#[ignore]`): the paper's levels 3–5 at
//! a = 12.5 and a = 7.5–15 at level 4, kt = 5 — many hours here.

use crate::common::sig;
use capsule_lbm::app::convergence::{replot, report, Tier};
use std::path::PathBuf;

fn out(tier: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("target/verification/capsule_convergence")
        .join(tier)
}

#[test]
fn convergence_report_quick() {
    let dir = out("quick");
    let _ = std::fs::remove_dir_all(&dir);
    let studies = crate::common::one_thread(|| report(Tier::Quick, &dir, true)).unwrap();
    let mesh = &studies[0];
    let r = mesh
        .richardson
        .as_ref()
        .expect("the mesh study converges monotonically");
    // Measured order 1.57 from levels 1-3; band for a first-to-second-order membrane scheme.
    assert!((1.2..2.2).contains(&r.order), "mesh order {}", r.order);
    // The differences shrink with refinement (measured 5.7e-3 then 1.9e-3).
    let d: Vec<f64> = mesh.points.iter().map(|p| p.d_stop).collect();
    assert!((d[2] - d[1]).abs() < (d[1] - d[0]).abs());
    assert!(dir.join("convergence.md").exists() && dir.join("error_vs_cost.svg").exists());
    // `capsule report convergence --replot`: the figures again from `convergence.json` alone
    // are the report's own, byte for byte (the runs are here, so the D(kt) figures too).
    let figures = [
        "convergence_mesh.svg",
        "convergence_lattice.svg",
        "d_xy_mesh.svg",
        "d_xy_lattice.svg",
        "error_vs_cost.svg",
    ];
    let before: Vec<Vec<u8>> = figures
        .iter()
        .map(|f| std::fs::read(dir.join(f)).unwrap())
        .collect();
    let mut redrawn = replot(&dir).unwrap();
    redrawn.sort();
    let mut expected: Vec<String> = figures.iter().map(|f| f.to_string()).collect();
    expected.sort();
    assert_eq!(redrawn, expected);
    for (f, b) in figures.iter().zip(&before) {
        assert!(
            &std::fs::read(dir.join(f)).unwrap() == b,
            "{f} redrawn differently"
        );
    }
    insta::assert_json_snapshot!(
        "convergence_quick",
        studies
            .iter()
            .map(|s| serde_json::json!({
                "study": s.name,
                "D": s.points.iter().map(|p| sig(p.d_stop, 4)).collect::<Vec<_>>(),
                "order": s.richardson.as_ref().map(|r| sig(r.order, 3)),
                "D_richardson": s.richardson.as_ref().map(|r| sig(r.d_extrapolated, 4)),
            }))
            .collect::<Vec<_>>()
    );
}

/// Full tier, rewritten to what its committed report (`reports/convergence_full/`) shows. The
/// lattice study converges: D = 0.25751, 0.25314, 0.25018, 0.24840 at a = 7.5, 10, 12.5, 15,
/// observed order 1.53 through the three finest (an immersed boundary with a smooth kernel is
/// first order at the interface and second order away from it: the band is [1, 2]). The mesh
/// study at a = 12.5 has no asymptotic order (differences +6.5e-4 then +8.3e-4: below one
/// lattice spacing the kernel, not the mesh, resolves the membrane), so it asserts what the
/// paper claims of it, that the levels agree: measured spread 0.59 % of D over levels 3–5,
/// bound 1 %. (It used to assert a mesh order, which the report says does not exist.)
#[test]
#[ignore = "full tier: the paper's convergence study, many hours; `capsule report convergence --tier full`"]
fn convergence_report_full() {
    let studies = report(Tier::Full, &out("full"), false).unwrap();
    let lattice = studies
        .iter()
        .find(|s| s.name.starts_with("lattice"))
        .unwrap();
    let r = lattice
        .richardson
        .as_ref()
        .unwrap_or_else(|| panic!("lattice: {}", lattice.note));
    assert!((1.0..=2.0).contains(&r.order), "lattice order {}", r.order);
    let mesh = studies.iter().find(|s| s.name.starts_with("mesh")).unwrap();
    let d: Vec<f64> = mesh.points.iter().map(|p| p.d_stop).collect();
    let (lo, hi) = d
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(
        (hi - lo) / hi < 0.01,
        "mesh levels spread {:.4} of D",
        (hi - lo) / hi
    );
}
