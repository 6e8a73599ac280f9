//! Plane Poiseuille flow between resting halfway bounce-back walls under a uniform body force
//! g: the steady profile of the scheme is the parabola plus a constant slip,
//! u(y) = g y(H − y)/(2ν) + C g/ν. The issue states C = −1/8 + Λ_q/10 + Λ_m/2 (paper forcing)
//! and C = −1/8 + Λ_q/6 + Λ_m/2 (Guo). This case measures C at every node (its spread across
//! the channel tests that the profile really is parabola + constant), compares it with the
//! claim over τ from 0.51 to 10 for both schemes, and shows the second-order convergence of
//! the u_max error with channel width.

use crate::common::{column_ux, observed_order, out_dir, sig};
use capsule_lbm::lbm::analytic::{node_y, poiseuille, poiseuille_slip_claimed};
use capsule_lbm::lbm::{
    viscosity_of_rate, Boundary, Dims, Forcing, Lattice, LatticeParams, Precision,
};
use capsule_lbm::report::plot::{Plot, Series};

struct Run {
    /// C measured at each node
    c: Vec<f64>,
    u: Vec<f64>,
    g: f64,
    nu: f64,
}

fn run(tau: f64, ny: usize, forcing: Forcing, u_max: f64, precision: Precision) -> Run {
    let nu = viscosity_of_rate(1.0 / tau);
    let h = ny as f64;
    // u_max = g H²/(8ν). The profile deviates from parabola + constant by a relative O(u_max²)
    // (the Mach-number defect also seen in the Couette case: measured spread of C across the
    // channel 1.7e-5 at u_max = 0.01, 1.7e-7 at 0.001 for τ = 3), so C is measured at 1e-4.
    let g = 8.0 * u_max * nu / (h * h);
    let mut p = LatticeParams::new(Dims::new(1, ny, 1), tau, Boundary::RESTING_WALLS);
    p.forcing = forcing;
    p.precision = precision;
    let mut lat = Lattice::new(p).unwrap();
    lat.force_mut()[0].iter_mut().for_each(|v| *v = g);
    // Start on the parabola: only the slip transient remains, which decays with the slowest
    // mode's e-folding time H²/(π²ν); 40 of them leave it below 1e-17 of u_max.
    lat.set_equilibrium(|_, y, _| (1.0, [poiseuille(node_y(y), g, nu, h, 0.0), 0.0, 0.0]));
    let efold = h * h / (std::f64::consts::PI.powi(2) * nu);
    let steps = (40.0 * efold) as usize + 100;
    for _ in 0..steps {
        lat.step();
    }
    let u = column_ux(&lat);
    let c = (0..ny)
        .map(|j| (u[j] - poiseuille(node_y(j), g, nu, h, 0.0)) * nu / g)
        .collect();
    Run { c, u, g, nu }
}

#[test]
fn poiseuille_slip_constant_against_the_claimed_formula() {
    let ny = 16;
    let taus = [0.51, 0.55, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0, 5.0, 10.0];
    let mut table = Vec::new();
    let mut plot = Plot::new("Poiseuille slip constant C(tau)", "tau", "C");
    for forcing in [Forcing::LallemandLuo, Forcing::Guo] {
        let guo = forcing == Forcing::Guo;
        let (mut meas, mut claim) = (Vec::new(), Vec::new());
        for &tau in &taus {
            let r = run(tau, ny, forcing, 1e-4, Precision::F64);
            let mean = r.c.iter().sum::<f64>() / ny as f64;
            let spread = r.c.iter().fold(0.0f64, |m, c| m.max((c - mean).abs()));
            let rates = capsule_lbm::lbm::Rates::PAPER;
            let claimed = poiseuille_slip_claimed(1.0 / tau, &rates, guo);
            eprintln!("{forcing:?} tau {tau}: C {mean:.9} claimed {claimed:.9} spread {spread:e}");
            // The profile is parabola + constant: C is the same at every node. The spread is the
            // O(u_max²) Mach defect; measured at u_max = 1e-4: at most 1.4e-7 (Guo, τ = 10).
            assert!(spread <= 2e-7, "{forcing:?} tau {tau}: spread {spread:e}");
            // The claim holds to the same O(u_max²) defect: measured |C − claim| ≤ 3e-7.
            assert!(
                (mean - claimed).abs() <= 5e-7,
                "{forcing:?} tau {tau}: C {mean} vs claimed {claimed}"
            );
            meas.push((tau, mean));
            claim.push((tau, claimed));
            table.push(serde_json::json!({
                "forcing": format!("{forcing:?}"), "tau": tau,
                "C_measured": sig(mean, 6), "C_claimed": sig(claimed, 6),
            }));
        }
        plot = plot
            .with(Series::points(format!("measured, {forcing:?}"), meas))
            .with(Series::line(format!("claimed, {forcing:?}"), claim));
    }
    plot.write_svg(&out_dir("poiseuille").join("slip_constant.svg"))
        .unwrap();
    eprintln!("{}", serde_json::to_string_pretty(&table).unwrap());
    insta::assert_json_snapshot!("poiseuille_slip", table);
}

#[test]
fn poiseuille_u_max_converges_at_second_order() {
    let tau = 0.8;
    let widths = [8usize, 16, 32, 64];
    let mut errs = Vec::new();
    let mut plot = Plot::new("Poiseuille profiles (tau = 0.8)", "y / H", "u / u_max");
    for &ny in &widths {
        let r = run(tau, ny, Forcing::LallemandLuo, 1e-3, Precision::F64);
        let h = ny as f64;
        let umax = r.g * h * h / (8.0 * r.nu);
        let err = (0..ny)
            .map(|j| (r.u[j] - poiseuille(node_y(j), r.g, r.nu, h, 0.0)).abs())
            .fold(0.0, f64::max)
            / umax;
        errs.push(err);
        plot = plot.with(Series::points(
            format!("H = {ny}"),
            (0..ny).map(|j| (node_y(j) / h, r.u[j] / umax)).collect(),
        ));
    }
    plot.write_svg(&out_dir("poiseuille").join("profiles.svg"))
        .unwrap();
    let hs: Vec<f64> = widths.iter().map(|w| 1.0 / *w as f64).collect();
    let order = observed_order(&hs, &errs);
    assert!((1.9..2.1).contains(&order), "observed order {order}");
    Plot::new(
        "Poiseuille: u_max error vs 1/H (tau = 0.8)",
        "1/H",
        "max |u - u_exact| / u_max",
    )
    .log_log()
    .with(Series::points(
        "measured",
        hs.iter().cloned().zip(errs.iter().cloned()).collect(),
    ))
    .write_svg(&out_dir("poiseuille").join("convergence.svg"))
    .unwrap();
    insta::assert_json_snapshot!(
        "poiseuille_convergence",
        serde_json::json!({"widths": widths, "error": errs.iter().map(|e| sig(*e, 3)).collect::<Vec<_>>(), "order": sig(order, 3)})
    );
}

#[test]
fn poiseuille_in_f32_storage() {
    // The slip constant and the second-order convergence with f32 population storage (f64
    // arithmetic, and `f32_math`: collided in f32).
    for precision in [Precision::F32, Precision::F32Math] {
        poiseuille_in(precision);
    }
}

fn poiseuille_in(precision: Precision) {
    let ny = 16;
    let (mut spread_max, mut claim_max): (f64, f64) = (0.0, 0.0);
    for forcing in [Forcing::LallemandLuo, Forcing::Guo] {
        for tau in [0.51, 0.55, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0, 5.0, 10.0] {
            let r = run(tau, ny, forcing, 1e-3, precision);
            let mean = r.c.iter().sum::<f64>() / ny as f64;
            let spread = r.c.iter().fold(0.0f64, |m, c| m.max((c - mean).abs()));
            let claimed = poiseuille_slip_claimed(
                1.0 / tau,
                &capsule_lbm::lbm::Rates::PAPER,
                forcing == Forcing::Guo,
            );
            eprintln!(
                "{precision:?} {forcing:?} tau {tau}: C {mean:.9} claimed {claimed:.9} spread {spread:e}"
            );
            spread_max = spread_max.max(spread);
            claim_max = claim_max.max((mean - claimed).abs());
        }
    }
    eprintln!("{precision:?} Poiseuille: spread {spread_max:e}, |C - claim| {claim_max:e}");
    // Measured at u_max = 1e-3, f32: spread ≤ 5.7e-4 and |C − claim| ≤ 6.7e-4, both at
    // τ = 0.51 (1e-5 to 3e-5 at τ ≥ 0.8): the f32 rounding of the deviations accumulates over
    // the H²/ν steps a steady state takes, so it grows as ν → 0. In velocity that is 2e-8, or
    // 2e-5 of u_max. Bounds 1e-3. f32_math (collided in f32): spread ≤ 4.5e-5 (τ = 0.55),
    // |C − claim| ≤ 5.3e-5 (τ = 0.55; 1.3e-7 to 2.2e-5 elsewhere), smaller than f32's at
    // τ = 0.51 (why was not looked into). Bounds 2x. (f64 at u_max = 1e-4: 1.4e-7 and 3e-7.)
    let (spread_bound, claim_bound) = match precision {
        Precision::F32Math => (F32_MATH_SPREAD_BOUND, F32_MATH_CLAIM_BOUND),
        _ => (F32_SPREAD_BOUND, F32_CLAIM_BOUND),
    };
    assert!(
        spread_max <= spread_bound,
        "{precision:?}: spread of C {spread_max:e}"
    );
    assert!(
        claim_max <= claim_bound,
        "{precision:?}: |C - claim| {claim_max:e}"
    );
    let widths = [8usize, 16, 32, 64];
    let errs: Vec<f64> = widths
        .iter()
        .map(|&ny| {
            let r = run(0.8, ny, Forcing::LallemandLuo, 1e-3, precision);
            let h = ny as f64;
            let umax = r.g * h * h / (8.0 * r.nu);
            (0..ny)
                .map(|j| (r.u[j] - poiseuille(node_y(j), r.g, r.nu, h, 0.0)).abs())
                .fold(0.0, f64::max)
                / umax
        })
        .collect();
    let hs: Vec<f64> = widths.iter().map(|w| 1.0 / *w as f64).collect();
    let order = observed_order(&hs, &errs);
    eprintln!("{precision:?} Poiseuille: errors {errs:?}, order {order}");
    assert!(
        (1.9..2.1).contains(&order),
        "{precision:?}: observed order {order}"
    );
}
const F32_SPREAD_BOUND: f64 = 1e-3;
const F32_CLAIM_BOUND: f64 = 1e-3;
const F32_MATH_SPREAD_BOUND: f64 = 9e-5;
const F32_MATH_CLAIM_BOUND: f64 = 1.1e-4;
