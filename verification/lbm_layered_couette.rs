//! Layered Couette flow: two fluids, viscosities μ₁ (y < H/2) and μ₂ (y > H/2), between walls
//! moving at ∓U/2. The exact solution has a uniform shear stress σ, so u is piecewise linear
//! with slopes σ/μ₁ and σ/μ₂. The lattice carries the viscosity as a per-node relaxation rate.
//! Two ways to put μ on the nodes: a sharp jump (μ₁ below the interface, μ₂ above), and the
//! paper's smoothed Heaviside transition (eqs. 2.9–2.10, half-width 2h), with d = y − H/2 the
//! signed distance. Each is compared with the sharp analytic profile (the error the smoothing
//! costs) and the smoothed one also with the exact solution of its own smoothed μ(y).
//! Ratios μ₂/μ₁ = 0.2, 5, 10, H = 32, τ₁ = 0.8, wall speed 0.032, the paper's other rates.
//!
//! Measured (relative to the wall-speed difference): the sharp jump midway between nodes is
//! reproduced to 1.8e-6 (ratio 0.2), 1.6e-6 (5), 6.5e-6 (10; τ₂ = 3.5) — the O(u³) Mach
//! defect of the Couette case, which grows with τ, not a discretisation error of the
//! interface. The smoothed transition is 1.9e-2 (0.2, 5) and 3.5e-2 (10) from the sharp
//! solution (what the ±2h smoothing costs at H = 32), and 1.7e-3 / 1.7e-3 / 3.1e-3 from the
//! exact solution of its own smoothed μ(y) (the lattice samples μ at the nodes only).

use crate::common::{column_ux, out_dir, run_to_steady, sig};
use capsule_lbm::lbm::analytic::{layered_couette, node_y};
use capsule_lbm::lbm::{
    rate_of_viscosity, viscosity_of_rate, Boundary, Dims, Lattice, LatticeParams, Precision,
};
use capsule_lbm::report::plot::{Plot, Series};
use capsule_lbm::viscosity::heaviside;

/// The Couette column of `ny` nodes between walls at ∓k·ny/2, τ = `tau1` outside the field,
/// with the viscosity μ(y) of the nodes' centres as its relaxation-rate field.
fn layered_lattice(
    ny: usize,
    k: f64,
    tau1: f64,
    precision: Precision,
    mu: &dyn Fn(f64) -> f64,
) -> Lattice {
    let dims = Dims::new(1, ny, 1);
    let mut p = LatticeParams::new(dims, tau1, Boundary::shear(k, ny));
    p.precision = precision;
    let mut lat = Lattice::new(p).unwrap();
    let field = lat.s_nu_field_mut();
    for y in 0..ny {
        field[dims.cell(0, y, 0)] = rate_of_viscosity(mu(node_y(y)));
    }
    lat.check_rate_field().unwrap();
    lat
}

#[test]
fn layered_couette_sharp_and_smoothed() {
    let ny = 32;
    let h = ny as f64;
    let k = 0.002;
    let (ub, ut) = (-0.5 * k * h, 0.5 * k * h);
    let tau1 = 0.8;
    let mu1 = viscosity_of_rate(1.0 / tau1);
    let mut results = Vec::new();
    for ratio in [0.2, 5.0, 10.0] {
        let mu2 = ratio * mu1;
        let mu_sharp = |y: f64| if y < 0.5 * h { mu1 } else { mu2 };
        let mu_smooth = |y: f64| mu1 + (mu2 - mu1) * heaviside(y - 0.5 * h);
        let mut plot = Plot::new(
            format!("Layered Couette, mu2/mu1 = {ratio}"),
            "y",
            "u_x / U",
        );
        let mut row = serde_json::Map::new();
        row.insert("ratio".into(), ratio.into());
        for (name, mu) in [
            ("sharp", &mu_sharp as &dyn Fn(f64) -> f64),
            ("smoothed", &mu_smooth),
        ] {
            let mut lat = layered_lattice(ny, k, tau1, Precision::F64, mu);
            let (steps, change) = run_to_steady(&mut lat, 1000, 1e-15, 1_000_000);
            assert!(
                change < 1e-15,
                "{name} {ratio}: not steady after {steps} steps"
            );
            let u = column_ux(&lat);
            let uu = ut - ub;
            let exact_sharp: Vec<f64> = (0..ny)
                .map(|j| layered_couette(node_y(j), h, ub, ut, mu_sharp, 64))
                .collect();
            let exact_own: Vec<f64> = (0..ny)
                .map(|j| layered_couette(node_y(j), h, ub, ut, mu, 4096))
                .collect();
            let e_sharp = (0..ny)
                .map(|j| (u[j] - exact_sharp[j]).abs())
                .fold(0.0, f64::max)
                / uu;
            let e_own = (0..ny)
                .map(|j| (u[j] - exact_own[j]).abs())
                .fold(0.0, f64::max)
                / uu;
            eprintln!(
                "layered {ratio} {name}: vs sharp {e_sharp:e}, vs own {e_own:e} ({steps} steps)"
            );
            row.insert(
                format!("{name}_error_vs_sharp_analytic"),
                sig(e_sharp, 3).into(),
            );
            row.insert(
                format!("{name}_error_vs_own_analytic"),
                sig(e_own, 3).into(),
            );
            plot = plot.with(Series::points(
                format!("lattice, {name}"),
                (0..ny).map(|j| (node_y(j), u[j] / uu)).collect(),
            ));
            results.push((ratio, name, e_sharp, e_own));
        }
        plot = plot.with(Series::line(
            "exact, sharp",
            (0..=320)
                .map(|i| i as f64 * h / 320.0)
                .map(|y| (y, layered_couette(y, h, ub, ut, mu_sharp, 64) / (ut - ub)))
                .collect(),
        ));
        plot.write_svg(&out_dir("layered_couette").join(format!("ratio_{ratio}.svg")))
            .unwrap();
        insta::assert_json_snapshot!(format!("layered_couette_ratio_{ratio}"), row);
    }
    for (ratio, name, e_sharp, e_own) in results {
        match name {
            "sharp" => assert!(e_sharp < SHARP_BOUND, "sharp, ratio {ratio}: {e_sharp:e}"),
            _ => {
                assert!(
                    e_own < SMOOTH_OWN_BOUND,
                    "smoothed, ratio {ratio}: vs own exact {e_own:e}"
                );
                assert!(
                    e_sharp > e_own,
                    "smoothing must cost accuracy against the sharp interface"
                );
            }
        }
    }
}

/// The Heaviside's half width w (`numerics.heaviside_half_width`; the paper's 2h = 2) against
/// the sharp interface, ratios 5 and 0.2, w = 2, 1, 0.5, the interface midway between nodes
/// and a quarter and a half spacing from there (a capsule's membrane sits anywhere). In
/// Couette flow the shear stress is uniform, so a smoothed μ(y) moves the profile by
/// ∫(1/μ − 1/μ_sharp) dy over the band: w times a number of the ratio alone, first order in
/// w. The lattice samples μ at the nodes, which adds a staircase error of its own that does
/// not fall with w (a node on the interface takes the middle value). Claims, from the mean over
/// the three offsets of the largest error against the sharp exact profile: from w = 2 to 1 it
/// falls at an observed order in w of about 1 (band 0.7–1.3: measured 1.06 at ratio 5, 0.81 at
/// 0.2, where the staircase part is larger), and w = 0.5 is below w = 1 (measured 0.0062
/// against 0.0095 at ratio 5, 0.0051 against 0.0113 at 0.2).
#[test]
fn layered_couette_smoothing_costs_first_order_in_the_half_width() {
    use capsule_lbm::viscosity::heaviside_of_width;
    let (ny, k, tau1) = (32usize, 0.002, 0.8);
    let h = ny as f64;
    let (ub, ut) = (-0.5 * k * h, 0.5 * k * h);
    let mu1 = viscosity_of_rate(1.0 / tau1);
    let offsets = [0.0, 0.25, 0.5];
    for ratio in [5.0, 0.2] {
        let mu2 = ratio * mu1;
        let mut means = Vec::new();
        for w in [2.0, 1.0, 0.5] {
            let mut sum = 0.0;
            for phi in offsets {
                let y0 = 0.5 * h + phi;
                let mu_sharp = |y: f64| if y < y0 { mu1 } else { mu2 };
                let mu = |y: f64| mu1 + (mu2 - mu1) * heaviside_of_width(y - y0, w);
                let mut lat = layered_lattice(ny, k, tau1, Precision::F64, &mu);
                let (steps, change) = run_to_steady(&mut lat, 1000, 1e-15, 1_000_000);
                assert!(
                    change < 1e-15,
                    "ratio {ratio}, w {w}: not steady after {steps} steps"
                );
                let u = column_ux(&lat);
                let e_sharp = (0..ny)
                    .map(|j| (u[j] - layered_couette(node_y(j), h, ub, ut, mu_sharp, 64)).abs())
                    .fold(0.0, f64::max)
                    / (ut - ub);
                sum += e_sharp;
            }
            let mean = sum / offsets.len() as f64;
            eprintln!(
                "layered {ratio}, half width {w}: mean error against the sharp profile {mean:e}"
            );
            means.push(mean);
        }
        let order = (means[0] / means[1]).log2();
        assert!(
            (0.7..=1.3).contains(&order),
            "ratio {ratio}: from w = 2 to 1 the smoothing error falls at order {order}, not 1 ({means:?})"
        );
        assert!(
            means[2] < means[1],
            "ratio {ratio}: w = 0.5 not below w = 1 ({means:?})"
        );
    }
}

/// Measured at most 6.5e-6 (ratio 10).
const SHARP_BOUND: f64 = 8e-6;
/// Measured at most 3.15e-3 (ratio 10).
const SMOOTH_OWN_BOUND: f64 = 3.5e-3;

#[test]
fn layered_couette_in_f32_storage() {
    // Ratio 10 (the largest τ₂ = 3.5) and 0.2, sharp jump: the f32 profile against the f64
    // one and against the sharp exact solution.
    let (ny, k, tau1) = (32usize, 0.002, 0.8);
    let h = ny as f64;
    let (ub, ut) = (-0.5 * k * h, 0.5 * k * h);
    let mu1 = viscosity_of_rate(1.0 / tau1);
    let (mut worst_diff, mut worst_exact): (f64, f64) = (0.0, 0.0);
    let (mut math_diff, mut math_exact): (f64, f64) = (0.0, 0.0);
    for ratio in [0.2, 10.0] {
        let mu = |y: f64| if y < 0.5 * h { mu1 } else { ratio * mu1 };
        let profile = |precision| {
            let mut lat = layered_lattice(ny, k, tau1, precision, &mu);
            // The f64 run reaches 1e-15 (above); f32 stalls at its rounding: fixed step count,
            // 3x what the f64 run needs at ratio 10.
            for _ in 0..300_000 {
                lat.step();
            }
            column_ux(&lat)
        };
        let u64_ = profile(Precision::F64);
        let (u32_, um_) = (profile(Precision::F32), profile(Precision::F32Math));
        let uu = ut - ub;
        for j in 0..ny {
            let exact = layered_couette(node_y(j), h, ub, ut, mu, 64);
            worst_diff = worst_diff.max((u32_[j] - u64_[j]).abs() / uu);
            worst_exact = worst_exact.max((u32_[j] - exact).abs() / uu);
            math_diff = math_diff.max((um_[j] - u64_[j]).abs() / uu);
            math_exact = math_exact.max((um_[j] - exact).abs() / uu);
        }
    }
    eprintln!("f32 layered Couette: |u32 - u64| {worst_diff:e}, vs sharp exact {worst_exact:e}");
    eprintln!("f32_math layered Couette: |u - u64| {math_diff:e}, vs sharp exact {math_exact:e}");
    // Measured: |u_f32 − u_f64| ≤ 2.1e-6 of the wall-speed difference, 6.3e-6 from the sharp
    // exact solution (f64: 6.5e-6, the Mach defect). Bound 2x for the difference.
    assert!(
        worst_diff < F32_LAYERED_DIFF_BOUND,
        "f32 vs f64 {worst_diff:e}"
    );
    assert!(worst_exact < SHARP_BOUND, "f32 vs exact {worst_exact:e}");
    // f32_math (collided in f32): |u − u_f64| ≤ 3.8e-7, 6.8e-6 from the sharp exact solution.
    // Bound 2x.
    assert!(
        math_diff < F32_MATH_LAYERED_DIFF_BOUND,
        "f32_math vs f64 {math_diff:e}"
    );
    assert!(math_exact < SHARP_BOUND, "f32_math vs exact {math_exact:e}");
}
const F32_LAYERED_DIFF_BOUND: f64 = 4e-6;
const F32_MATH_LAYERED_DIFF_BOUND: f64 = 7.6e-7;
