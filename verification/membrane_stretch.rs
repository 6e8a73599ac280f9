//! Analytic stretches of the neo-Hookean membrane (paper §2.4, g₀ = E_s/3; closed forms in the
//! reference-data README). Claims: a flat sheet of triangles in homogeneous uniaxial stretch
//! λ₁ with free lateral contraction (λ₂ = λ₁^{−1/2}, where the lateral tension of this law
//! vanishes) carries T₁ = (E_s/3)(λ₁³ − 1)/λ₁^{3/2}, and in equibiaxial stretch
//! T = (E_s/3)(1 − λ⁻⁶). Linear elements represent a homogeneous deformation exactly, so the
//! edge tensions (sum of edge-node forces over the deformed edge length) match to round-off;
//! bound 1e-13 relative, measured ≤ 5.2e-15. An icosphere held at radius λa carries the
//! equibiaxial tension in every element; its nodal forces are −T∂A/∂x, and Euler's relation
//! for the degree-2 homogeneous area makes Σ f·x̂ / A = −2T/(λa) exact on any mesh, so the
//! pressure Δp = 2T/(λa) (peak at λ = 7^{1/6}, Δp a/G_s = 1.23946) is also round-off (bound
//! 1e-12, measured 1.1e-14). The peak is located by a parabola through a sampled maximum
//! (sampling step 1e-3; measured location error 1.3e-6; bound 1e-5).

use crate::common::{out_dir, sig};
use capsule_lbm::membrane::geometry::area;
use capsule_lbm::membrane::{Law, Membrane, Mesh};
use capsule_lbm::report::plot::{Plot, Series};
use nalgebra::Vector3;

const E_S: f64 = 3.0; // so G_s = E_s/3 = 1

/// A square sheet of n×n cells of side `l` in the plane z = 0, normals +z.
fn sheet(n: usize, l: f64) -> Mesh {
    let mut v = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            v.push(Vector3::new(
                l * i as f64 / n as f64,
                l * j as f64 / n as f64,
                0.0,
            ));
        }
    }
    let id = |i: usize, j: usize| (i + (n + 1) * j) as u32;
    let mut t = Vec::new();
    for j in 0..n {
        for i in 0..n {
            // Alternate diagonals so the mesh has no preferred direction.
            if (i + j) % 2 == 0 {
                t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            } else {
                t.push([id(i, j), id(i + 1, j), id(i, j + 1)]);
                t.push([id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
    }
    Mesh::new(v, t).unwrap()
}

/// Tensions (T₁, T₂) of the sheet stretched by (l1, l2), from the forces on the x = L and
/// y = L edge nodes; and the worst interior nodal force relative to T₁.
fn sheet_tensions(mem: &mut Membrane, l1: f64, l2: f64, l: f64) -> (f64, f64, f64) {
    let x: Vec<_> = mem
        .reference()
        .vertices
        .iter()
        .map(|p| Vector3::new(l1 * p.x, l2 * p.y, 0.0))
        .collect();
    let mut f = vec![Vector3::zeros(); x.len()];
    mem.forces(&x, 0.0, &mut f).unwrap();
    let mut fx = 0.0;
    let mut fy = 0.0;
    let mut interior = 0.0f64;
    for (p, q) in mem.reference().vertices.iter().zip(&f) {
        let on_right = (p.x - l).abs() < 1e-12;
        let on_top = (p.y - l).abs() < 1e-12;
        if on_right {
            fx += q.x;
        }
        if on_top {
            fy += q.y;
        }
        if p.x > 1e-12 && p.y > 1e-12 && !on_right && !on_top {
            interior = interior.max(q.norm());
        }
    }
    // The membrane pulls the edge nodes back: tension = −force / deformed edge length.
    let t1 = -fx / (l2 * l);
    let t2 = -fy / (l1 * l);
    (t1, t2, interior / t1.abs().max(1e-300))
}

#[test]
fn flat_sheet_uniaxial_and_equibiaxial() {
    let l = 2.0;
    let mut mem = Membrane::new(sheet(6, l), Law::NeoHookean { e_s: E_S }, None).unwrap();
    let g = E_S / 3.0;
    let mut worst_uni: f64 = 0.0;
    let mut worst_lat: f64 = 0.0;
    let mut worst_bi: f64 = 0.0;
    let mut worst_int: f64 = 0.0;
    let (mut uni, mut bi, mut uni_ref, mut bi_ref) = (vec![], vec![], vec![], vec![]);
    for k in 0..=40 {
        let lam = 1.0 + 0.05 * k as f64;
        let (t1, t2, int) = sheet_tensions(&mut mem, lam, lam.powf(-0.5), l);
        let exact = g * (lam.powi(3) - 1.0) / lam.powf(1.5);
        if k > 0 {
            worst_uni = worst_uni.max((t1 / exact - 1.0).abs());
            worst_lat = worst_lat.max(t2.abs() / exact);
            worst_int = worst_int.max(int);
        }
        uni.push((lam, t1 / g));
        uni_ref.push((lam, exact / g));
        let (tb1, tb2, int) = sheet_tensions(&mut mem, lam, lam, l);
        let exact = g * (1.0 - lam.powi(-6));
        if k > 0 {
            worst_bi = worst_bi
                .max((tb1 / exact - 1.0).abs())
                .max((tb2 / exact - 1.0).abs());
            worst_int = worst_int.max(int);
        }
        bi.push((lam, tb1 / g));
        bi_ref.push((lam, exact / g));
    }
    eprintln!(
        "uni {worst_uni:.2e} lateral {worst_lat:.2e} bi {worst_bi:.2e} interior {worst_int:.2e}"
    );
    // Measured: uniaxial 4.0e-15, lateral 2.6e-15, equibiaxial 2.0e-15, interior 5.2e-15.
    assert!(worst_uni < 1e-13 && worst_lat < 1e-13 && worst_bi < 1e-13 && worst_int < 1e-13);
    Plot::new("flat neo-Hookean sheet", "stretch lambda", "tension / G_s")
        .with(Series::points("uniaxial (FE)", uni))
        .with(Series::line("(l^3-1)/l^1.5", uni_ref))
        .with(Series::points("equibiaxial (FE)", bi))
        .with(Series::line("1 - l^-6", bi_ref))
        .write_svg(&out_dir("membrane_stretch").join("flat_sheet.svg"))
        .unwrap();
    let (t1_2, _, _) = sheet_tensions(&mut mem, 2.0, 2f64.powf(-0.5), l);
    let (tb_2, _, _) = sheet_tensions(&mut mem, 2.0, 2.0, l);
    insta::assert_json_snapshot!(
        "flat_sheet",
        serde_json::json!({ "uniaxial_T1_over_Gs_at_2": sig(t1_2 / g, 10), "equibiaxial_T_over_Gs_at_2": sig(tb_2 / g, 10) })
    );
}

/// Δp·a/G_s of the icosphere held at radius λa, from the radial nodal forces.
fn sphere_pressure(mem: &mut Membrane, lam: f64, a: f64) -> f64 {
    let x: Vec<_> = mem.reference().vertices.iter().map(|p| lam * p).collect();
    let mut f = vec![Vector3::zeros(); x.len()];
    mem.forces(&x, 0.0, &mut f).unwrap();
    let inward: f64 = x.iter().zip(&f).map(|(p, q)| -q.dot(&p.normalize())).sum();
    inward / area(&x, &mem.reference().triangles) * a / (E_S / 3.0)
}

#[test]
fn inflated_sphere_pressure() {
    let a = 1.0;
    let mesh = Mesh::icosphere(3, a).unwrap();
    let mut mem = Membrane::new(mesh, Law::NeoHookean { e_s: E_S }, None).unwrap();
    let exact = |lam: f64| 2.0 * (1.0 - lam.powi(-6)) / lam;
    let mut worst: f64 = 0.0;
    let mut pts = vec![];
    let mut refs = vec![];
    for k in 1..=60 {
        let lam = 1.0 + 0.025 * k as f64;
        let dp = sphere_pressure(&mut mem, lam, a);
        worst = worst.max((dp / exact(lam) - 1.0).abs());
        pts.push((lam, dp));
        refs.push((lam, exact(lam)));
    }
    // Peak: sample finely around 7^(1/6) ≈ 1.383 and fit a parabola through the top three.
    let step = 1e-3;
    let samples: Vec<(f64, f64)> = (0..200)
        .map(|k| 1.28 + step * k as f64)
        .map(|l| (l, sphere_pressure(&mut mem, l, a)))
        .collect();
    let m = (1..samples.len() - 1)
        .max_by(|&i, &j| samples[i].1.total_cmp(&samples[j].1))
        .unwrap();
    let (y0, y1, y2) = (samples[m - 1].1, samples[m].1, samples[m + 1].1);
    let lam_peak = samples[m].0 + 0.5 * step * (y0 - y2) / (y0 - 2.0 * y1 + y2);
    let dp_peak = sphere_pressure(&mut mem, lam_peak, a);
    let lam_exact = 7f64.powf(1.0 / 6.0);
    eprintln!("sphere worst {worst:.2e} peak {lam_peak:.8} (exact {lam_exact:.8}) dp {dp_peak:.6}");
    // Measured: pressure 1.1e-14 relative; peak location error 1.3e-6 (parabola on a 1e-3
    // grid), peak value error < 1e-11 because the maximum is flat.
    assert!(worst < 1e-12, "pressure error {worst}");
    assert!((lam_peak - lam_exact).abs() < 1e-5, "peak at {lam_peak}");
    assert!(
        (dp_peak - exact(lam_exact)).abs() < 1e-9,
        "peak value {dp_peak}"
    );
    Plot::new(
        "inflated neo-Hookean sphere (level 3)",
        "lambda = R/a",
        "dp a / G_s",
    )
    .with(Series::points("FE, radial nodal force / area", pts))
    .with(Series::line("2(1 - l^-6)/l", refs))
    .write_svg(&out_dir("membrane_stretch").join("inflated_sphere.svg"))
    .unwrap();
    insta::assert_json_snapshot!(
        "inflated_sphere",
        serde_json::json!({ "lambda_peak": sig(lam_peak, 6), "dp_peak_a_over_Gs": sig(dp_peak, 6) })
    );
}
