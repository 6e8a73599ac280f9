//! Mesh and geometry. Claim: the icosahedral sphere's area and enclosed volume converge to
//! 4πa² and 4πa³/3 at second order in the edge length (the mesh is inscribed; the chordal
//! error of a triangle is O(h²)); a sphere has Taylor deformation D_xy = 0 and volume-
//! equivalent radius → a; a meshed ellipsoid with semi-axes (a, b, c) has D_xy → (a − b)/(a + b)
//! and, rotated by θ₀ about z, inclination θ₀ (reference: a solid ellipsoid's second moment
//! (V/5) diag(a², b², c²), reference-data README). The ellipsoid mesh is an affine image of the
//! sphere mesh, whose second moment is exactly isotropic (icosahedral symmetry), so D_xy and θ
//! are exact to round-off on every level (measured ≤ 8e-16; bound 1e-14), while the
//! equivalent semi-axes converge at second order like the volume. Tolerances are the errors
//! measured at the finest quick-tier level (4) with a margin of about 1.3×, the order bands
//! ±0.1 about 2.

use crate::common::{observed_order, out_dir, sig};
use capsule_lbm::membrane::geometry::{area, volume};
use capsule_lbm::membrane::{Mesh, VolumeMoments};
use capsule_lbm::report::plot::{Plot, Series};
use nalgebra::{Rotation3, Vector3};
use std::f64::consts::PI;

struct Level {
    h: f64,
    area_err: f64,
    volume_err: f64,
    radius_err: f64,
    d_sphere: f64,
    d_ellipsoid_err: f64,
    axis_err: f64,
    theta_err: f64,
}

const A: f64 = 1.5;
const B: f64 = 1.0;
const C: f64 = 0.8;
const THETA0: f64 = 0.3;

fn level(l: u32) -> Level {
    let a = 2.0;
    let m = Mesh::icosphere(l, a).unwrap();
    // Mean edge length as h.
    let mut sum = 0.0;
    let mut n = 0;
    for t in &m.triangles {
        for i in 0..3 {
            sum += (m.vertices[t[i] as usize] - m.vertices[t[(i + 1) % 3] as usize]).norm();
            n += 1;
        }
    }
    let h = sum / n as f64 / a;
    let area_err = (area(&m.vertices, &m.triangles) / (4.0 * PI * a * a) - 1.0).abs();
    let volume_err = (volume(&m.vertices, &m.triangles) / (4.0 * PI * a.powi(3) / 3.0) - 1.0).abs();
    let mom = VolumeMoments::of(&m.vertices, &m.triangles);
    let radius_err = (mom.equivalent_radius() / a - 1.0).abs();
    let (d_sphere, _) = mom.taylor_xy();

    let unit = Mesh::icosphere(l, 1.0).unwrap();
    let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), THETA0);
    let shift = Vector3::new(3.0, -1.0, 0.5);
    let ell: Vec<_> = unit
        .vertices
        .iter()
        .map(|v| rot * Vector3::new(A * v.x, B * v.y, C * v.z) + shift)
        .collect();
    let em = VolumeMoments::of(&ell, &unit.triangles);
    let (d, theta) = em.taylor_xy();
    let (axes, _) = em.equivalent_ellipsoid();
    let axis_err = (0..3)
        .map(|i| (axes[i] / [A, B, C][i] - 1.0).abs())
        .fold(0.0, f64::max);
    Level {
        h,
        area_err,
        volume_err,
        radius_err,
        d_sphere,
        d_ellipsoid_err: (d - (A - B) / (A + B)).abs(),
        axis_err,
        theta_err: (theta - THETA0).abs(),
    }
}

fn run(levels: std::ops::RangeInclusive<u32>, tag: &str) -> Vec<Level> {
    let ls: Vec<Level> = levels.map(level).collect();
    let pts = |f: &dyn Fn(&Level) -> f64| ls.iter().map(|l| (l.h, f(l))).collect::<Vec<_>>();
    Plot::new(
        "icosphere: relative errors",
        "mean edge / a",
        "relative error",
    )
    .log_log()
    .with(Series::line("area", pts(&|l| l.area_err)))
    .with(Series::line("volume", pts(&|l| l.volume_err)))
    .with(Series::line("ellipsoid semi-axes", pts(&|l| l.axis_err)))
    .write_svg(&out_dir("membrane_geometry").join(format!("convergence_{tag}.svg")))
    .unwrap();
    for l in &ls {
        eprintln!(
            "h {:.4} area {:.3e} vol {:.3e} r {:.3e} Dsph {:.1e} Dell {:.3e} theta {:.3e} axes {:.3e}",
            l.h, l.area_err, l.volume_err, l.radius_err, l.d_sphere, l.d_ellipsoid_err, l.theta_err, l.axis_err
        );
    }
    ls
}

#[test]
fn sphere_and_ellipsoid_quick() {
    let ls = run(1..=4, "quick");
    let h: Vec<f64> = ls.iter().map(|l| l.h).collect();
    let order =
        |f: &dyn Fn(&Level) -> f64| observed_order(&h, &ls.iter().map(f).collect::<Vec<_>>());
    let (oa, ov, od) = (
        order(&|l| l.area_err),
        order(&|l| l.volume_err),
        order(&|l| l.axis_err),
    );
    eprintln!("orders: area {oa:.3} volume {ov:.3} axes {od:.3}");
    let fine = ls.last().unwrap();
    assert!((1.9..=2.1).contains(&oa), "area order {oa}");
    assert!((1.9..=2.1).contains(&ov), "volume order {ov}");
    assert!((1.9..=2.1).contains(&od), "ellipsoid semi-axis order {od}");
    // Measured at level 4: area 1.195e-3, volume 2.161e-3, equivalent radius 7.21e-4.
    assert!(fine.area_err < 1.6e-3, "{}", fine.area_err);
    assert!(fine.volume_err < 2.8e-3, "{}", fine.volume_err);
    assert!(fine.radius_err < 9.5e-4, "{}", fine.radius_err);
    assert!(fine.axis_err < BOUND_AXES_L4, "{}", fine.axis_err);
    for l in &ls {
        // Exact by symmetry and affine invariance (measured ≤ 8e-16 on every level).
        assert!(l.d_sphere < 1e-14, "{}", l.d_sphere);
        assert!(l.d_ellipsoid_err < 1e-14, "{}", l.d_ellipsoid_err);
        assert!(l.theta_err < 1e-14, "{}", l.theta_err);
    }
    insta::assert_json_snapshot!(
        "geometry_quick",
        serde_json::json!({
            "area_err": ls.iter().map(|l| sig(l.area_err, 3)).collect::<Vec<_>>(),
            "volume_err": ls.iter().map(|l| sig(l.volume_err, 3)).collect::<Vec<_>>(),
            "radius_err": ls.iter().map(|l| sig(l.radius_err, 3)).collect::<Vec<_>>(),
            "ellipsoid_axis_err": ls.iter().map(|l| sig(l.axis_err, 3)).collect::<Vec<_>>(),
            "order_area": sig(oa, 3), "order_volume": sig(ov, 3), "order_axes": sig(od, 3),
        })
    );
}

// Measured 7.207e-4 at level 4.
const BOUND_AXES_L4: f64 = 9.5e-4;

/// Full tier: levels 5 and 6 continue the second-order convergence.
#[test]
#[ignore]
fn sphere_and_ellipsoid_full() {
    let ls = run(3..=6, "full");
    let h: Vec<f64> = ls.iter().map(|l| l.h).collect();
    let oa = observed_order(&h, &ls.iter().map(|l| l.area_err).collect::<Vec<_>>());
    let ov = observed_order(&h, &ls.iter().map(|l| l.volume_err).collect::<Vec<_>>());
    eprintln!("full orders: area {oa:.3} volume {ov:.3}");
    assert!((1.9..=2.1).contains(&oa) && (1.9..=2.1).contains(&ov));
}
