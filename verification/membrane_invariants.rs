//! Membrane invariants of the Charrier finite elements (paper eq. 2.16) with the neo-Hookean
//! and SLS laws. Claims: (1) the reference shape carries no force; (2) a rigid translation
//! and rotation of any deformed shape rotates the forces and changes nothing else (the
//! history lives in each element's reference frame); (3) total force and total torque vanish
//! for any deformation (each element's forces are an equilibrated set); (4) every elastic
//! nodal force is minus the gradient of the elastic energy Σ A₀ W(F) (central finite
//! differences, step 1e-6 relative to a, truncation O(step²)); (5) an inverted element is an
//! error naming it. Round-off tolerances are the errors measured on a level-2 (320-triangle)
//! mesh at unit modulus, times about 10 (round-off varies with the random shape); the
//! finite-difference bound is 10× the measured worst relative error.

use crate::common::{out_dir, sig};
use capsule_lbm::membrane::{Law, Membrane, MembraneError, Mesh};
use capsule_lbm::report::plot::{Plot, Series};
use nalgebra::{Rotation3, Unit, Vector3};
use proptest::prelude::*;

/// splitmix64: a seeded generator so the snapshot numbers are reproducible.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    fn vec(&mut self) -> Vector3<f64> {
        Vector3::new(self.next(), self.next(), self.next())
    }
}

fn deformed(m: &Mesh, rng: &mut Rng, amp: f64) -> Vec<Vector3<f64>> {
    // A smooth large deformation (stretch + shear) plus nodal noise.
    m.vertices
        .iter()
        .map(|v| {
            Vector3::new(
                1.3 * v.x + 0.2 * v.y,
                0.9 * v.y,
                0.8 * v.z + 0.1 * v.x * v.x,
            ) + amp * rng.vec()
        })
        .collect()
}

const LAWS: [Law; 2] = [
    Law::NeoHookean { e_s: 1.0 },
    Law::StandardLinearSolid {
        e_s: 1.0,
        e_m: 2.0,
        mu_s: 0.5,
    },
];

fn max_norm(v: &[Vector3<f64>]) -> f64 {
    v.iter().map(|x| x.norm()).fold(0.0, f64::max)
}

#[test]
fn invariants_quick() {
    let mesh = Mesh::icosphere(2, 1.0).unwrap();
    let n = mesh.n_vertices();
    let mut rng = Rng(42);
    let mut out = vec![Vector3::zeros(); n];
    let mut out2 = vec![Vector3::zeros(); n];
    let mut worst_ref = 0.0f64;
    let mut worst_rigid = 0.0f64;
    let mut worst_sum = 0.0f64;
    let mut worst_torque = 0.0f64;
    for law in LAWS {
        let mut mem = Membrane::new(mesh.clone(), law, None).unwrap();
        mem.forces_no_update(&mesh.vertices, 0.1, &mut out).unwrap();
        worst_ref = worst_ref.max(max_norm(&out));
        for _ in 0..8 {
            let x = deformed(&mesh, &mut rng, 0.05);
            let rot = Rotation3::from_axis_angle(&Unit::new_normalize(rng.vec()), 3.0 * rng.next());
            let shift = 10.0 * rng.vec();
            let y: Vec<_> = x.iter().map(|p| rot * p + shift).collect();
            // Two membranes walk the same history, one rigidly moved.
            let mut a = Membrane::new(mesh.clone(), law, None).unwrap();
            let mut b = Membrane::new(mesh.clone(), law, None).unwrap();
            a.forces(&x, 0.1, &mut out).unwrap();
            b.forces(&y, 0.1, &mut out2).unwrap();
            let scale = max_norm(&out);
            let rigid: f64 = out
                .iter()
                .zip(&out2)
                .map(|(f, g)| (rot * f - g).norm())
                .fold(0.0, f64::max)
                / scale;
            worst_rigid = worst_rigid.max(rigid);
            let total: Vector3<f64> = out.iter().sum();
            let torque: Vector3<f64> = x.iter().zip(&out).map(|(p, f)| p.cross(f)).sum();
            worst_sum = worst_sum.max(total.norm() / scale);
            worst_torque = worst_torque.max(torque.norm() / scale);
        }
    }
    eprintln!(
        "ref {worst_ref:.2e} rigid {worst_rigid:.2e} sum {worst_sum:.2e} torque {worst_torque:.2e}"
    );
    assert!(worst_ref < BOUND_REF, "reference force {worst_ref}");
    assert!(worst_rigid < BOUND_RIGID, "rigid motion {worst_rigid}");
    assert!(worst_sum < BOUND_SUM, "total force {worst_sum}");
    assert!(worst_torque < BOUND_SUM, "total torque {worst_torque}");

    // Energy against force on one seeded deformation, every coordinate of every node.
    let mut mem = Membrane::new(mesh.clone(), LAWS[0], None).unwrap();
    let x = deformed(&mesh, &mut rng, 0.05);
    mem.forces_no_update(&x, 0.0, &mut out).unwrap();
    let (fd_err, pts) = fd_error(&mut mem, &x, &out, 1e-6);
    eprintln!("fd rel err {fd_err:.2e}");
    assert!(fd_err < BOUND_FD, "finite-difference gradient {fd_err}");
    Plot::new(
        "elastic force against -dE/dx (central differences)",
        "-dE/dx",
        "nodal force",
    )
    .with(Series::points("components", pts))
    .write_svg(&out_dir("membrane_invariants").join("energy_gradient.svg"))
    .unwrap();
    // Round-off quantities are asserted above, not snapshotted; the snapshot pins the
    // physics of the seeded deformation.
    let energy = mem.elastic_energy(&x).unwrap();
    insta::assert_json_snapshot!(
        "invariants",
        serde_json::json!({
            "seeded_deformation_energy": sig(energy, 8),
            "seeded_deformation_max_force": sig(max_norm(&out), 8),
        })
    );
}

// Measured (level 2, seed 42): reference force 8.2e-17, rigid motion 1.8e-14, total force
// 2.2e-15, total torque 2.1e-15 (relative to the largest nodal force), finite-difference
// gradient 2.9e-10 (cancellation in E(x ± 1e-6)). Bounds about 10× those.
const BOUND_REF: f64 = 1e-15;
const BOUND_RIGID: f64 = 2e-13;
const BOUND_SUM: f64 = 3e-14;
const BOUND_FD: f64 = 3e-9;

/// Worst |f + ∇E| over all coordinates, relative to the largest force; and the plotted pairs.
fn fd_error(
    mem: &mut Membrane,
    x: &[Vector3<f64>],
    f: &[Vector3<f64>],
    step: f64,
) -> (f64, Vec<(f64, f64)>) {
    let mut y = x.to_vec();
    let scale = max_norm(f);
    let mut worst = 0.0f64;
    let mut pts = Vec::new();
    for i in 0..x.len() {
        for c in 0..3 {
            y[i][c] = x[i][c] + step;
            let ep = mem.elastic_energy(&y).unwrap();
            y[i][c] = x[i][c] - step;
            let em = mem.elastic_energy(&y).unwrap();
            y[i][c] = x[i][c];
            let g = (ep - em) / (2.0 * step);
            worst = worst.max((f[i][c] + g).abs() / scale);
            pts.push((-g, f[i][c]));
        }
    }
    (worst, pts)
}

#[test]
fn inverted_element_is_named() {
    let mesh = Mesh::icosphere(1, 1.0).unwrap();
    let mut mem = Membrane::new(mesh.clone(), LAWS[0], None).unwrap();
    let mut x = mesh.vertices.clone();
    // Drag vertex v across the opposite edge (a, b) of one of its triangles, staying near the
    // surface: that triangle turns over relative to its neighbours.
    let t = mesh.triangles[0];
    let (v, a, b) = (t[0] as usize, t[1] as usize, t[2] as usize);
    x[v] = x[a] + x[b] - x[v];
    let mut out = vec![Vector3::zeros(); mesh.n_vertices()];
    let err = mem.forces(&x, 0.0, &mut out).unwrap_err();
    match err {
        MembraneError::InvertedElement {
            element,
            area_ratio,
        } => {
            assert!(
                mesh.triangles[element].contains(&(v as u32)),
                "element {element} does not touch vertex {v}"
            );
            assert!(area_ratio < 0.0);
        }
        e => panic!("unexpected error {e}"),
    }
    // A collapsed triangle is degenerate.
    let mut x = mesh.vertices.clone();
    let t = mesh.triangles[3];
    x[t[1] as usize] = x[t[0] as usize];
    let err = mem.forces(&x, 0.0, &mut out).unwrap_err();
    assert!(err.to_string().contains("element"), "{err}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, .. ProptestConfig::default() })]
    /// Random deformations: force = −∇E (neo-Hookean), and the total force and torque vanish.
    #[test]
    fn prop_energy_gradient_and_balance(seed in 0u64..1_000_000, amp in 0.0f64..0.08) {
        let mesh = Mesh::icosphere(1, 1.0).unwrap();
        let mut rng = Rng(seed);
        let x = deformed(&mesh, &mut rng, amp);
        let mut mem = Membrane::new(mesh.clone(), LAWS[0], None).unwrap();
        let mut f = vec![Vector3::zeros(); mesh.n_vertices()];
        mem.forces_no_update(&x, 0.0, &mut f).unwrap();
        let (err, _) = fd_error(&mut mem, &x, &f, 1e-6);
        prop_assert!(err < BOUND_FD, "fd {}", err);
        let total: Vector3<f64> = f.iter().sum();
        let torque: Vector3<f64> = x.iter().zip(&f).map(|(p, q)| p.cross(q)).sum();
        prop_assert!(total.norm() / max_norm(&f) < BOUND_SUM);
        prop_assert!(torque.norm() / max_norm(&f) < BOUND_SUM);
    }
}

/// Bending forces (both curvature fits) rotate with a rigid motion of the shape: the fits
/// work in local tangent frames, and trace and determinant of the fitted shape operator do
/// not depend on the frame. On a level-3 mesh with nodal noise, measured 6.0e-14 (quadratic)
/// and 2.7e-13 (quartic: its normal equations amplify round-off by their condition number);
/// bound 1e-12. The discrete Helfrich force is not momentum conserving: its net force is
/// printed (not asserted) for the smooth and the noisy shape.
#[test]
fn bending_rigid_motion() {
    use capsule_lbm::membrane::helfrich::CurvatureFit;
    use capsule_lbm::membrane::Bending;
    let mesh = Mesh::icosphere(3, 1.0).unwrap();
    let n = mesh.n_vertices();
    let mut rng = Rng(3);
    let smooth = deformed(&mesh, &mut rng, 0.0);
    let x = deformed(&mesh, &mut rng, 0.01);
    let rot = Rotation3::from_axis_angle(&Unit::new_normalize(Vector3::new(0.3, -1.0, 0.5)), 2.1);
    let y: Vec<_> = x
        .iter()
        .map(|p| rot * p + Vector3::new(4.0, -2.0, 7.0))
        .collect();
    let mut worst = 0.0f64;
    for fit in [CurvatureFit::OneRingQuadratic, CurvatureFit::TwoRingQuartic] {
        let bending = Some(Bending {
            e_b: 1.0,
            c0: 0.5,
            fit,
        });
        let mut m = Membrane::new(mesh.clone(), LAWS[0], bending).unwrap();
        let (mut f, mut g) = (vec![Vector3::zeros(); n], vec![Vector3::zeros(); n]);
        m.bending_forces(&x, &mut f).unwrap();
        m.bending_forces(&y, &mut g).unwrap();
        let e = f
            .iter()
            .zip(&g)
            .map(|(a, b)| (rot * a - b).norm())
            .fold(0.0, f64::max)
            / max_norm(&f);
        let total: Vector3<f64> = f.iter().sum();
        let mut h = vec![Vector3::zeros(); n];
        m.bending_forces(&smooth, &mut h).unwrap();
        let total_smooth: Vector3<f64> = h.iter().sum();
        eprintln!(
            "{fit:?}: rigid {e:.2e}, net bending force / max: noisy {:.2e}, smooth {:.2e}",
            total.norm() / max_norm(&f),
            total_smooth.norm() / max_norm(&h)
        );
        worst = worst.max(e);
    }
    assert!(worst < 1e-12, "{worst}");
}
