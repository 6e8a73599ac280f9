//! Delta-kernel, spreading and Heaviside identities (paper eqs. 2.4–2.10; reference-data
//! README). Claims:
//! - the cosine kernel's weights sum to 1 for any offset, even and odd nodes each sum to ½,
//!   the squared weights sum to 3/8 (trigonometric identities: round-off, bound 1e-15,
//!   measured 2.2e-16); its first moment Σ(x − i)φ is NOT zero: its maximum over offsets is
//!   measured and snapshotted (0.021088h at offset 0.2133h); Peskin's 4-point kernel, beside it, has first
//!   moment zero to round-off;
//! - spreading conserves the total force exactly, also across periodic faces, and
//!   interpolation is the adjoint of spreading, ⟨u, S F⟩ = ⟨J u, F⟩, also next to a
//!   non-periodic face where weights are dropped (round-off: bound 1e-14 relative, measured
//!   2.8e-16 and 1.7e-16);
//! - H(−2h) = 0, H(0) = ½, H(2h) = 1 exactly, and H′ = φ (central differences, step 1e-5:
//!   truncation 1e-10·φ‴ plus cancellation, measured 1.9e-11; bound 1e-10);
//! - the viscosity field of a sphere (a = 12.5, level-4 mesh, V = 5) is μ_c inside, μ_a outside,
//!   and in the band it is eq. 2.10 of the signed distance to the mesh, which differs from the
//!   analytic distance |x − c| − a by at most the mesh's chordal sag s = max(a − |centroid|)
//!   (0.0142 at this resolution): the bound on the distance error is s and on μ it is
//!   (μ_c − μ_a) s max|H′| = (μ_c − μ_a) s/2 (measured 0.0141 and 0.00698, i.e. at the bound:
//!   the sag is attained near face centroids). The sphere is placed once inside and once across
//!   the periodic x face (minimum-image analytic distance);
//! - the band rebuild of the viscosity field (`viscosity::BandTracker`, the default) gives the
//!   full rebuild's field bit for bit, step after step of a deforming V = 5 capsule, and the
//!   same final state (exact: no tolerance).

use crate::common::{out_dir, sig};
use capsule_lbm::ibm::{for_each_weight, interpolate, spread, Cosine4, DeltaKernel, Grid, Peskin4};
use capsule_lbm::membrane::Mesh;
use capsule_lbm::report::plot::{Plot, Series};
use capsule_lbm::viscosity::{heaviside, viscosity, ViscosityField, BAND};
use nalgebra::Vector3;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// (Σφ, Σ_even φ, Σ_odd φ, Σφ², Σ(x − i)φ) at offset x ∈ [0, 1).
fn sums<K: DeltaKernel>(x: f64) -> [f64; 5] {
    let mut s = [0.0; 5];
    for i in -3i64..=4 {
        let r = x - i as f64;
        let w = K::phi(r);
        s[0] += w;
        if i.rem_euclid(2) == 0 {
            s[1] += w;
        } else {
            s[2] += w;
        }
        s[3] += w * w;
        s[4] += r * w;
    }
    s
}

#[test]
fn kernel_identities() {
    let mut worst = 0.0f64;
    let mut first_max = 0.0f64;
    let mut first_at = 0.0;
    let mut peskin_first = 0.0f64;
    let mut peskin_sq = 0.0f64;
    let mut curve = vec![];
    let mut pcurve = vec![];
    let n = 10_000;
    for k in 0..n {
        let x = k as f64 / n as f64;
        let s = sums::<Cosine4>(x);
        worst = worst
            .max((s[0] - 1.0).abs())
            .max((s[1] - 0.5).abs())
            .max((s[2] - 0.5).abs())
            .max((s[3] - 0.375).abs());
        if s[4].abs() > first_max {
            first_max = s[4].abs();
            first_at = x;
        }
        let p = sums::<Peskin4>(x);
        peskin_first = peskin_first.max(p[4].abs()).max((p[0] - 1.0).abs());
        peskin_sq = peskin_sq.max((p[3] - 0.375).abs());
        if k % 50 == 0 {
            curve.push((x, s[4]));
            pcurve.push((x, p[4]));
        }
    }
    eprintln!("cosine identities {worst:.2e}; first moment max {first_max:.6} at {first_at:.4}; peskin {peskin_first:.2e} sq {peskin_sq:.2e}");
    assert!(worst < 1e-15, "{worst}");
    // Measured 0.021088 h at offset 0.2133 (and 0.7867 by symmetry): far from round-off; the
    // band is the sampling resolution (1e-4 in offset) around the README's 0.0211.
    assert!((0.0210..0.0212).contains(&first_max), "{first_max}");
    assert!(
        peskin_first < 1e-14 && peskin_sq < 1e-14,
        "{peskin_first} {peskin_sq}"
    );
    Plot::new(
        "first moment of the 4-point kernels",
        "offset x/h",
        "sum (x - i) phi(x - i)",
    )
    .with(Series::line("cosine (eq. 2.5)", curve))
    .with(Series::line("Peskin 4-point", pcurve))
    .write_svg(&out_dir("ibm_identities").join("first_moment.svg"))
    .unwrap();
    insta::assert_json_snapshot!(
        "kernel",
        serde_json::json!({ "cosine_first_moment_max": sig(first_max, 4), "at_offset": sig(first_at, 3) })
    );
}

#[test]
fn spreading_conserves_and_is_adjoint() {
    let mut rng = Rng(7);
    let mut worst_sum = 0.0f64;
    let mut worst_adj = 0.0f64;
    for periodic in [[true, true, true], [true, false, true]] {
        let g = Grid::new(12, 10, 9, periodic);
        let m = 40;
        // Points anywhere (also across periodic faces); for the walled grid keep 2h from the
        // walls for the conservation check, the adjoint holds everywhere.
        let pts: Vec<Vector3<f64>> = (0..m)
            .map(|_| {
                let y = if periodic[1] {
                    10.0 * rng.next()
                } else {
                    2.0 + 5.0 * rng.next()
                };
                Vector3::new(12.0 * rng.next() - 0.5, y, 9.0 * rng.next() + 8.7)
            })
            .collect();
        let forces: Vec<Vector3<f64>> = (0..m)
            .map(|_| Vector3::new(rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5))
            .collect();
        let (mut fx, mut fy, mut fz) = (vec![0.0; g.len()], vec![0.0; g.len()], vec![0.0; g.len()]);
        spread::<Cosine4>(&g, &pts, &forces, [&mut fx, &mut fy, &mut fz]);
        let total: Vector3<f64> = forces.iter().sum();
        let field = Vector3::new(fx.iter().sum(), fy.iter().sum(), fz.iter().sum());
        let scale: f64 = forces.iter().map(|f| f.norm()).sum();
        worst_sum = worst_sum.max((field - total).norm() / scale);

        let u: Vec<Vec<f64>> = (0..3)
            .map(|_| (0..g.len()).map(|_| rng.next() - 0.5).collect())
            .collect();
        let near_wall: Vec<Vector3<f64>> = pts
            .iter()
            .map(|p| Vector3::new(p.x, if periodic[1] { p.y } else { 0.4 * p.y - 0.5 }, p.z))
            .collect();
        for set in [&pts, &near_wall] {
            let (mut fx, mut fy, mut fz) =
                (vec![0.0; g.len()], vec![0.0; g.len()], vec![0.0; g.len()]);
            spread::<Cosine4>(&g, set, &forces, [&mut fx, &mut fy, &mut fz]);
            let lhs: f64 = (0..g.len())
                .map(|n| u[0][n] * fx[n] + u[1][n] * fy[n] + u[2][n] * fz[n])
                .sum();
            let mut ju = vec![Vector3::zeros(); m];
            interpolate::<Cosine4>(&g, [&u[0], &u[1], &u[2]], set, &mut ju);
            let rhs: f64 = ju.iter().zip(&forces).map(|(a, b)| a.dot(b)).sum();
            let s: f64 = ju
                .iter()
                .zip(&forces)
                .map(|(a, b)| a.norm() * b.norm())
                .sum();
            worst_adj = worst_adj.max((lhs - rhs).abs() / s);
        }
    }
    eprintln!("spread sum {worst_sum:.2e} adjoint {worst_adj:.2e}");
    assert!(
        worst_sum < 1e-14 && worst_adj < 1e-14,
        "{worst_sum} {worst_adj}"
    );
    // Weights dropped at a wall: a point on the wall keeps the weights of its grid half.
    let g = Grid::new(8, 8, 8, [true, false, true]);
    let mut s = 0.0;
    for_each_weight::<Cosine4>(&g, &Vector3::new(3.3, 0.0, 4.1), |_, w| s += w);
    assert!(
        (s - (Cosine4::phi(0.0) + Cosine4::phi(1.0) + Cosine4::phi(2.0))).abs() < 1e-15,
        "{s}"
    );
}

#[test]
fn heaviside_identities() {
    assert_eq!(heaviside(-2.0), 0.0);
    assert_eq!(heaviside(0.0), 0.5);
    assert_eq!(heaviside(2.0), 1.0);
    let step = 1e-5;
    let mut worst = 0.0f64;
    let mut pts = vec![];
    for k in -250..=250 {
        let d = k as f64 * 0.01 + 0.003;
        let dh = (heaviside(d + step) - heaviside(d - step)) / (2.0 * step);
        worst = worst.max((dh - Cosine4::phi(d)).abs());
        if k % 10 == 0 {
            pts.push((d, heaviside(d)));
        }
    }
    eprintln!("H' - phi {worst:.2e}");
    // Measured 1.9e-11 (truncation and cancellation of the central difference).
    assert!(worst < 1e-10, "{worst}");
    Plot::new("smoothed Heaviside (eq. 2.9)", "d / h", "H")
        .with(Series::line("H", pts))
        .write_svg(&out_dir("ibm_identities").join("heaviside.svg"))
        .unwrap();
}

#[test]
fn viscosity_field_of_a_sphere() {
    let a = 12.5;
    let g = Grid::new(40, 40, 40, [true, false, true]);
    let mesh = Mesh::icosphere(4, a).unwrap();
    let (mu_c, mu_a) = (5.0, 1.0);
    let mut field = ViscosityField::new(g, &mesh);
    let mut mu = vec![0.0; g.len()];
    let mut worst_d = 0.0f64;
    let mut worst_mu = 0.0f64;
    let mut wrong_phase = 0usize;
    let mut prof = vec![];
    let mut prof_exact = vec![];
    let mut sag = 0.0f64;
    for c in [
        Vector3::new(19.3, 20.1, 19.7),
        Vector3::new(2.3, 20.1, 19.7),
    ] {
        let x: Vec<_> = mesh.vertices.iter().map(|v| v + c).collect();
        field.update(&x, mu_c, mu_a, &mut mu);
        let d = field.distance();
        let image = |v: f64, n: usize| v - (v / n as f64).round() * n as f64;
        for k in 0..g.nz {
            for j in 0..g.ny {
                for i in 0..g.nx {
                    let n = g.index(i, j, k);
                    let r = Vector3::new(i as f64, j as f64, k as f64) - c;
                    let da = Vector3::new(image(r.x, g.nx), r.y, image(r.z, g.nz)).norm() - a;
                    // Exact distances are promised inside the band (minus the sag).
                    if da.abs() < BAND - 0.1 {
                        worst_d = worst_d.max((d[n] - da).abs());
                        worst_mu =
                            worst_mu.max((mu[n] - viscosity(mu_c, mu_a, da)).abs() / (mu_c - mu_a));
                    } else if (da < 0.0 && mu[n] != mu_c) || (da > 0.0 && mu[n] != mu_a) {
                        wrong_phase += 1;
                    }
                    if j == 20 && k == 20 && c.x > 10.0 {
                        prof.push((i as f64, mu[n]));
                        prof_exact.push((i as f64, viscosity(mu_c, mu_a, da)));
                    }
                }
            }
        }
        sag = sag.max(chordal_sag(&mesh, &x, c, a));
    }
    // The inscribed level-4 mesh lies inside the sphere by at most its chordal sag.
    eprintln!("distance err {worst_d:.3e} mu err {worst_mu:.3e} wrong {wrong_phase} sag {sag:.3e}");
    assert_eq!(
        wrong_phase, 0,
        "nodes beyond the band with the wrong viscosity"
    );
    assert!(worst_d <= sag * (1.0 + 1e-9), "{worst_d} > sag {sag}");
    assert!(worst_mu <= 0.5 * sag * (1.0 + 1e-9), "{worst_mu}");
    Plot::new("viscosity across the sphere (y = z = 20)", "x", "mu")
        .with(Series::points("field (banded signed distance)", prof))
        .with(Series::line(
            "eq. 2.10 of the analytic distance",
            prof_exact,
        ))
        .write_svg(&out_dir("ibm_identities").join("viscosity_profile.svg"))
        .unwrap();
    insta::assert_json_snapshot!(
        "viscosity_sphere",
        serde_json::json!({ "max_distance_err": sig(worst_d, 3), "max_mu_err_rel": sig(worst_mu, 3), "sag": sig(sag, 3) })
    );
}

/// How far the inscribed mesh at `x` lies inside the sphere of radius `a` about `c`: the
/// largest gap at a triangle's centroid.
fn chordal_sag(mesh: &Mesh, x: &[Vector3<f64>], c: Vector3<f64>, a: f64) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| a - ((x[t[0] as usize] + x[t[1] as usize] + x[t[2] as usize]) / 3.0 - c).norm())
        .fold(0.0, f64::max)
}

/// The Heaviside's half width w and shift s (`numerics.heaviside_half_width`,
/// `numerics.viscosity_interface`): μ = μ_c + (μ_a − μ_c) H_w(d − s) about a level-4 sphere of
/// radius 12.5, against the same formula of the analytic distance. Claim, as for the paper's
/// field above: at every node μ is within sag · max H′ =
/// sag/w of it (the inscribed mesh's distance error is at most its chordal sag), and clear of
/// the band each node has its side's viscosity. Measured: 0.92–0.98 of sag/w over the four (w, s).
#[test]
fn viscosity_field_with_a_half_width_and_a_shift() {
    use capsule_lbm::viscosity::heaviside_of_width;
    let a = 12.5;
    let g = Grid::new(40, 40, 40, [true, false, true]);
    let mesh = Mesh::icosphere(4, a).unwrap();
    let (mu_c, mu_a) = (5.0, 1.0);
    let c = Vector3::new(19.3, 20.1, 19.7);
    let x: Vec<_> = mesh.vertices.iter().map(|v| v + c).collect();
    let sag = chordal_sag(&mesh, &x, c, a);
    for (w, shift) in [(1.0, 0.0), (2.0, 0.492), (1.0, 0.492), (0.5, -0.3)] {
        let mut field = ViscosityField::new(g, &mesh)
            .with_half_width(w)
            .with_shift(shift);
        let mut mu = vec![0.0; g.len()];
        field.update(&x, mu_c, mu_a, &mut mu);
        let (mut worst, mut wrong_phase) = (0.0f64, 0usize);
        for k in 0..g.nz {
            for j in 0..g.ny {
                for i in 0..g.nx {
                    let n = g.index(i, j, k);
                    let da = (Vector3::new(i as f64, j as f64, k as f64) - c).norm() - a;
                    let exact = mu_c + (mu_a - mu_c) * heaviside_of_width(da - shift, w);
                    worst = worst.max((mu[n] - exact).abs() / (mu_c - mu_a));
                    let side = if da < 0.0 { mu_c } else { mu_a };
                    if da.abs() > BAND + 0.1 && mu[n] != side {
                        wrong_phase += 1;
                    }
                }
            }
        }
        eprintln!(
            "w {w} shift {shift}: mu err {worst:.3e} = {:.3} sag/w",
            worst * w / sag
        );
        assert_eq!(
            wrong_phase, 0,
            "w {w}, shift {shift}: nodes beyond the band"
        );
        assert!(
            worst <= sag / w * (1.0 + 1e-9),
            "w {w}, shift {shift}: {worst}"
        );
    }
}

/// The bound behind `numerics.viscosity_rebuild`: the signed distance to a triangulated
/// surface moves by at most the largest node displacement (every surface point is a convex
/// combination of its triangle's nodes, so it moves by at most that much). A level-4 sphere of
/// radius 12.5 is given pseudo-random node displacements of length up to δ (a deformation,
/// not a translation), and at every node exact in both fields (|d| < BAND − δ) the distance
/// must change by no more than δ; μ then by no more than (μ_c − μ_a) δ max H′ = (μ_c − μ_a) δ/2.
#[test]
fn viscosity_field_moves_by_at_most_the_largest_node_displacement() {
    let a = 12.5;
    let g = Grid::new(40, 40, 40, [true, false, true]);
    let mesh = Mesh::icosphere(4, a).unwrap();
    let c = Vector3::new(19.3, 20.1, 19.7);
    let x0: Vec<_> = mesh.vertices.iter().map(|v| v + c).collect();
    let (mu_c, mu_a) = (5.0, 1.0);
    let mut field = ViscosityField::new(g, &mesh);
    let (mut mu0, mut mu1) = (vec![0.0; g.len()], vec![0.0; g.len()]);
    field.update(&x0, mu_c, mu_a, &mut mu0);
    let d0 = field.distance().to_vec();
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut unit = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for delta in [0.02, 0.1, 0.5] {
        let x1: Vec<_> = x0
            .iter()
            .map(|p| {
                let v = Vector3::new(unit() - 0.5, unit() - 0.5, unit() - 0.5);
                p + v.normalize() * delta * unit()
            })
            .collect();
        let moved = x0
            .iter()
            .zip(&x1)
            .map(|(p, q)| (p - q).norm())
            .fold(0.0, f64::max);
        field.update(&x1, mu_c, mu_a, &mut mu1);
        let d1 = field.distance();
        let (mut worst_d, mut worst_mu, mut n) = (0.0f64, 0.0f64, 0usize);
        for i in 0..g.len() {
            if d0[i].abs() < BAND - delta && d1[i].abs() < BAND - delta {
                worst_d = worst_d.max((d1[i] - d0[i]).abs());
                n += 1;
            }
            worst_mu = worst_mu.max((mu1[i] - mu0[i]).abs() / (mu_c - mu_a));
        }
        eprintln!(
            "delta {delta}: largest move {moved:.4}, |d change| {worst_d:.4} on {n} nodes, mu change {worst_mu:.4} of the contrast"
        );
        // Exact bounds (plus round-off): the claim is an inequality, not a fit.
        assert!(worst_d <= moved + 1e-12, "{worst_d} > {moved}");
        assert!(
            worst_mu <= 0.5 * moved + 1e-12,
            "{worst_mu} > {}",
            0.5 * moved
        );
        // The bound is reached within a factor 3: the nodes move in random directions.
        assert!(worst_d > moved / 3.0, "{worst_d} much below {moved}");
    }
}

/// The band rebuild of the viscosity field (the default: `viscosity::BandTracker`, the
/// signed distance recomputed each step only on the band and only from the triangles that
/// can be closest to each node) against the full rebuild (every triangle near the membrane
/// each step), in a coupled run: a V = 5 capsule at a = 4 (1280 triangles) sheared from rest
/// for 600 steps, so the membrane moves and deforms and the tracker makes several full
/// passes and hundreds of incremental updates. Claim: the lattice's rate field after every
/// step and the final populations and membrane are the same bit for bit (no tolerance: the
/// two compute the same minimum with the same arithmetic; `BandTracker` gives the argument).
#[test]
fn viscosity_band_rebuild_equals_full_rebuild_in_a_run() {
    use capsule_lbm::scene::Scene;
    use capsule_lbm::sim::Simulation;
    let text = "[capsule]\nradius = 4.0\nmesh_level = 3\n[physics]\nCa = 0.1\nV = 5.0\n";
    let scene = Scene::from_toml(text).unwrap();
    let (mut band, mut full) = (
        Simulation::new(&scene).unwrap(),
        Simulation::new(&scene).unwrap(),
    );
    full.parts_mut().2.set_incremental_viscosity(false);
    for step in 0..600 {
        band.advance().unwrap();
        full.advance().unwrap();
        let (a, b) = (
            band.lattice().s_nu_field().unwrap(),
            full.lattice().s_nu_field().unwrap(),
        );
        if let Some(c) = (0..a.len()).find(|&c| a[c].to_bits() != b[c].to_bits()) {
            panic!("step {step}, cell {c}: rate {} vs {}", a[c], b[c]);
        }
    }
    let (passes, none) = (
        band.parts_mut().2.viscosity_passes(),
        full.parts_mut().2.viscosity_passes(),
    );
    eprintln!(
        "band tracker: {} full passes, {} incremental updates",
        passes.0, passes.1
    );
    assert!(passes.0 >= 2 && passes.1 >= 400, "{passes:?}");
    assert_eq!(none, (0, 0));
    assert!(band.lattice().populations() == full.lattice().populations());
    assert!(band.capsule().positions == full.capsule().positions);
}
