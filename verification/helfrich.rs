//! Helfrich bending on a sphere (paper eqs. 2.17–2.21, sign convention of
//! `capsule_lbm::membrane::helfrich`: κ = 1/a, κ_g = 1/a² on a sphere of radius a with outward
//! normal, energy (E_B/2)∫(2κ − c₀)², force density E_B[(2κ − c₀)(2κ² − 2κ_g + c₀κ) + 2Δκ]n̂).
//! Claims, against closed forms from the reference-data README:
//! - the quadratic-fit curvatures converge to 1/a and 1/a² (observed order reported);
//! - the cotangent operator gives Δz = −2z/a² on the sphere (order reported);
//! - with c₀ = 0 the force vanishes up to the discretisation error (order reported);
//! - with c₀ = 2/a (the sphere of zero energy) the force vanishes likewise;
//! - with c₀ ≠ 0 the normal force density is E_B c₀ κ(2κ − c₀) (the paper's
//!   E_B|c₀||2κ + c₀|/a with its c₀ of opposite sign), checked for c₀ = ±1/a;
//! - on r = a(1 + εP₂(cos θ)) (Y₂₀ unnormalised, P₂ = (3cos²θ − 1)/2) the linear response of
//!   the normal force density is −24E_B ε P₂/a³: restoring. Measured by the central difference
//!   (f(ε) − f(−ε))/2ε, which removes the ε = 0 residual and the O(ε²) terms, then projected
//!   on P₂ with the nodal areas;
//! - the discrete energy of the sphere → 8πE_B.
//!
//! Both curvature fits are run: the paper's quadratic fit over the one ring, whose c₀ = 0
//! residual does NOT converge pointwise (it stays at 0.30 E_B/a³: a discrepancy with the
//! issue's claim, asserted as measured), and a quartic fit over the two ring, with which every
//! force check converges at second order. The pointwise P₂ response error stalls near 3 %
//! for both (the cotangent Laplacian is only weakly consistent on the icosphere); the
//! area-projected P₂ coefficient converges. Tolerances are the errors measured at level 4
//! (the quick tier's finest) with a margin of about 1.3×; order bands bracket the measured
//! order by about ±0.15.

use crate::common::{observed_order, out_dir, sig};
use capsule_lbm::membrane::helfrich::CurvatureFit;
use capsule_lbm::membrane::helfrich::{cotan_laplacian, mixed_areas};
use capsule_lbm::membrane::{Bending, Helfrich, Mesh};
use capsule_lbm::report::plot::{Plot, Series};
use nalgebra::Vector3;
use std::f64::consts::PI;

const A: f64 = 1.0;
const E_B: f64 = 1.0;

#[derive(Debug, Clone, serde::Serialize)]
struct Row {
    level: u32,
    h: f64,
    kappa_err: f64,
    kappa_g_err: f64,
    lap_err: f64,
    residual_c0_0: f64,
    err_c0_pos: f64,
    err_c0_neg: f64,
    residual_zero_energy: f64,
    p2_coefficient: f64,
    p2_rel_err: f64,
    p2_pointwise: f64,
    energy_rel_err: f64,
}

fn normal_density(h: &mut Helfrich, mesh: &Mesh, x: &[Vector3<f64>]) -> Vec<f64> {
    let mut f = vec![Vector3::zeros(); x.len()];
    h.forces(mesh, x, &mut f).unwrap();
    (0..x.len())
        .map(|i| f[i].dot(&x[i].normalize()) / h.areas()[i])
        .collect()
}

fn row(level: u32, fit: CurvatureFit) -> Row {
    let mesh = Mesh::icosphere(level, A).unwrap();
    let x = &mesh.vertices;
    let n = x.len();
    let h_edge = {
        let t = mesh.triangles[0];
        (x[t[0] as usize] - x[t[1] as usize]).norm() / A
    };
    let mut hel = Helfrich::new(
        &mesh,
        Bending {
            e_b: E_B,
            c0: 0.0,
            fit,
        },
    )
    .unwrap();
    hel.update_geometry(&mesh, x).unwrap();
    let kappa_err = hel
        .kappa()
        .iter()
        .map(|k| (k * A - 1.0).abs())
        .fold(0.0, f64::max);
    let kappa_g_err = hel
        .kappa_g()
        .iter()
        .map(|k| (k * A * A - 1.0).abs())
        .fold(0.0, f64::max);

    let mut area = vec![0.0; n];
    mixed_areas(&mesh, x, &mut area);
    let z: Vec<f64> = x.iter().map(|p| p.z).collect();
    let mut lap = vec![0.0; n];
    cotan_laplacian(&mesh, x, &z, &area, &mut lap);
    let lap_err = (0..n)
        .map(|i| (lap[i] + 2.0 * z[i] / (A * A)).abs())
        .fold(0.0, f64::max)
        / (2.0 / A);

    let scale = E_B / A.powi(3);
    let res = normal_density(&mut hel, &mesh, x);
    let residual_c0_0 = res.iter().map(|f| f.abs()).fold(0.0, f64::max) / scale;
    let c0_err = |c0: f64| {
        let mut h = Helfrich::new(&mesh, Bending { e_b: E_B, c0, fit }).unwrap();
        let k = 1.0 / A;
        let exact = E_B * c0 * k * (2.0 * k - c0);
        normal_density(&mut h, &mesh, x)
            .iter()
            .map(|f| (f - exact).abs())
            .fold(0.0, f64::max)
            / exact.abs()
    };
    let err_c0_pos = c0_err(1.0 / A);
    let err_c0_neg = c0_err(-1.0 / A);
    // c₀ = 2/a: the sphere of zero bending energy, force zero.
    let mut hz = Helfrich::new(
        &mesh,
        Bending {
            e_b: E_B,
            c0: 2.0 / A,
            fit,
        },
    )
    .unwrap();
    let residual_zero_energy = normal_density(&mut hz, &mesh, x)
        .iter()
        .map(|f| f.abs())
        .fold(0.0, f64::max)
        / scale;

    let eps = 1e-4;
    let p2: Vec<f64> = x
        .iter()
        .map(|p| 0.5 * (3.0 * (p.z / p.norm()).powi(2) - 1.0))
        .collect();
    let shape = |e: f64| -> Vec<Vector3<f64>> {
        x.iter().zip(&p2).map(|(p, q)| p * (1.0 + e * q)).collect()
    };
    let fp = normal_density(&mut hel, &mesh, &shape(eps));
    let fm = normal_density(&mut hel, &mesh, &shape(-eps));
    let slope: Vec<f64> = (0..n).map(|i| (fp[i] - fm[i]) / (2.0 * eps)).collect();
    let num: f64 = (0..n).map(|i| area[i] * slope[i] * p2[i]).sum();
    let den: f64 = (0..n).map(|i| area[i] * p2[i] * p2[i]).sum();
    let p2_coefficient = num / den / scale;
    let p2_pointwise = (0..n)
        .map(|i| (slope[i] / scale + 24.0 * p2[i]).abs())
        .fold(0.0, f64::max)
        / 24.0;

    let energy = hel.energy(&mesh, x).unwrap();
    Row {
        level,
        h: h_edge,
        kappa_err,
        kappa_g_err,
        lap_err,
        residual_c0_0,
        err_c0_pos,
        err_c0_neg,
        residual_zero_energy,
        p2_coefficient,
        p2_rel_err: (p2_coefficient / -24.0 - 1.0).abs(),
        p2_pointwise,
        energy_rel_err: (energy / (8.0 * PI * E_B) - 1.0).abs(),
    }
}

fn study(
    levels: std::ops::RangeInclusive<u32>,
    fit: CurvatureFit,
    tag: &str,
) -> (Vec<Row>, serde_json::Value) {
    let rows: Vec<Row> = levels.map(|l| row(l, fit)).collect();
    for r in &rows {
        eprintln!("{r:?}");
    }
    let h: Vec<f64> = rows.iter().map(|r| r.h).collect();
    let ord = |f: &dyn Fn(&Row) -> f64| observed_order(&h, &rows.iter().map(f).collect::<Vec<_>>());
    let orders = serde_json::json!({
        "kappa": sig(ord(&|r| r.kappa_err), 3),
        "kappa_g": sig(ord(&|r| r.kappa_g_err), 3),
        // Level 1 is exact by symmetry, so the Laplacian's order starts at level 2.
        "laplacian_z": sig(observed_order(&h[h.len() - 3..], &rows[rows.len() - 3..].iter().map(|r| r.lap_err).collect::<Vec<_>>()), 3),
        "residual_c0_0": sig(ord(&|r| r.residual_c0_0), 3),
        "p2": sig(ord(&|r| r.p2_rel_err), 3),
        "energy": sig(ord(&|r| r.energy_rel_err), 3),
    });
    eprintln!("orders {orders}");
    let pts = |f: &dyn Fn(&Row) -> f64| rows.iter().map(|r| (r.h, f(r))).collect::<Vec<_>>();
    Plot::new("Helfrich on a sphere: errors", "edge / a", "relative error")
        .log_log()
        .with(Series::line("kappa", pts(&|r| r.kappa_err)))
        .with(Series::line("kappa_g", pts(&|r| r.kappa_g_err)))
        .with(Series::line("Laplace-Beltrami z", pts(&|r| r.lap_err)))
        .with(Series::line(
            "force, c0 = 0 (/ E_B a^-3)",
            pts(&|r| r.residual_c0_0),
        ))
        .with(Series::line("force, c0 = 1/a", pts(&|r| r.err_c0_pos)))
        .with(Series::line("P2 mode coefficient", pts(&|r| r.p2_rel_err)))
        .write_svg(&out_dir("helfrich").join(format!("sphere_{tag}.svg")))
        .unwrap();
    (rows, orders)
}

#[test]
fn helfrich_sphere_quick() {
    let (rows, orders) = study(1..=4, CurvatureFit::OneRingQuadratic, "quick");
    let (rows4, orders4) = study(2..=4, CurvatureFit::TwoRingQuartic, "quick_quartic");
    let o = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    // The paper's quadratic one-ring fit (levels 1–4). Measured at level 4: κ 1.69e-3,
    // κ_g 3.39e-3, Δz 3.78e-3, P₂ coefficient 2.15e-3; orders κ 1.96, κ_g 1.98, Δz 0.96,
    // P₂ 1.89.
    let q = rows.last().unwrap();
    assert!(q.kappa_err < 2.2e-3 && q.kappa_g_err < 4.4e-3, "{q:?}");
    assert!(q.lap_err < 4.9e-3 && q.p2_rel_err < 2.8e-3, "{q:?}");
    assert!(
        (1.85..=2.1).contains(&o(&orders, "kappa"))
            && (1.85..=2.1).contains(&o(&orders, "kappa_g"))
    );
    assert!(
        (0.85..=1.1).contains(&o(&orders, "laplacian_z")),
        "{orders}"
    );
    assert!((1.75..=2.05).contains(&o(&orders, "p2")), "{orders}");
    // Known limitation, kept visible: its O(h²) curvature error is not smooth over the mesh,
    // and 2Δκ, a second difference of it, stays O(1): the c₀ = 0 residual is 0.30 E_B/a³ at
    // every level (measured 0.321, 0.304, 0.301 at levels 2–4; 0.3002 at level 6), largest
    // at the twelve valence-5 nodes. This assertion fails if that ever changes.
    assert!((0.25..=0.35).contains(&q.residual_c0_0), "{q:?}");
    // The two-ring quartic fit (levels 2–4). Measured at level 4: κ 4.06e-5, c₀ = 0 residual
    // 4.93e-3 E_B/a³, c₀ = 1/a 5.00e-3, c₀ = −1/a 1.61e-3, P₂ coefficient 1.55e-3 (−23.963
    // for −24), energy 1.26e-3; orders κ 3.91, residual 2.19, P₂ 2.49.
    let r = rows4.last().unwrap();
    assert!(r.kappa_err < 5.3e-5, "{r:?}");
    assert!(
        r.residual_c0_0 < 6.4e-3 && r.err_c0_pos < 6.5e-3 && r.err_c0_neg < 2.1e-3,
        "{r:?}"
    );
    assert!(r.p2_rel_err < 2.0e-3 && r.energy_rel_err < 1.6e-3, "{r:?}");
    // c₀ = 2/a: measured 5.02e-3 E_B/a³ at level 4 (quartic); 0.306 with the quadratic fit.
    assert!(r.residual_zero_energy < 6.5e-3, "{r:?}");
    assert!((0.25..=0.35).contains(&q.residual_zero_energy), "{q:?}");
    assert!((3.7..=4.1).contains(&o(&orders4, "kappa")), "{orders4}");
    assert!(
        (1.95..=2.4).contains(&o(&orders4, "residual_c0_0")),
        "{orders4}"
    );
    assert!((2.3..=2.7).contains(&o(&orders4, "p2")), "{orders4}");
    let snap = |rows: &[Row]| -> Vec<serde_json::Value> {
        rows.iter()
            .map(|r| {
                serde_json::json!({
                    "level": r.level,
                    "kappa_err": sig(r.kappa_err, 2),
                    "kappa_g_err": sig(r.kappa_g_err, 2),
                    "laplacian_z_err": sig(r.lap_err, 2),
                    "residual_c0_0": sig(r.residual_c0_0, 2),
                    "err_c0_pos": sig(r.err_c0_pos, 2),
                    "err_c0_neg": sig(r.err_c0_neg, 2),
                    "residual_c0_2_over_a": sig(r.residual_zero_energy, 2),
                    "p2_coefficient": sig(r.p2_coefficient, 4),
                    "p2_pointwise": sig(r.p2_pointwise, 2),
                    "energy_rel_err": sig(r.energy_rel_err, 2),
                })
            })
            .collect()
    };
    insta::assert_json_snapshot!(
        "helfrich_quick",
        serde_json::json!({
            "one_ring_quadratic": { "levels": snap(&rows), "orders": orders },
            "two_ring_quartic": { "levels": snap(&rows4), "orders": orders4 },
        })
    );
}

#[test]
#[ignore]
fn helfrich_sphere_full() {
    // Measured (levels 3–6): quadratic κ order 1.99, residual flat at 0.300; quartic κ order
    // 3.89, residual order 1.97 (3.1e-4 E_B/a³ at level 6), P₂ order 2.13.
    let (rows, orders) = study(3..=6, CurvatureFit::OneRingQuadratic, "full");
    let (_rows, orders4) = study(3..=6, CurvatureFit::TwoRingQuartic, "full_quartic");
    let o = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    assert!((1.9..=2.1).contains(&o(&orders, "kappa")));
    assert!((0.29..=0.31).contains(&rows.last().unwrap().residual_c0_0));
    assert!(
        (1.8..=2.1).contains(&o(&orders4, "residual_c0_0")),
        "{orders4}"
    );
    assert!((2.0..=2.3).contains(&o(&orders4, "p2")), "{orders4}");
}
