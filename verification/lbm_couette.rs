//! Couette flow: walls moving at ∓kH/2 drive the simple shear u = k(y − H/2) of paper eq. 3.1.
//!
//! Claim 1 (exactness): with halfway bounce-back and Ladd's moving-wall term the linear
//! profile is the steady state at every node to round-off (≤ 1e-12 relative to the wall
//! speed), for τ from 0.51 to 10 and both forcing sweeps, **when the energy moment relaxes with
//! the viscous rate (s_e = s_ν)**; the other rates keep the paper's values.
//!
//! Claim 2 (what the paper's s_e = 1.19 costs): with s_e ≠ s_ν the steady state deviates from
//! the line by a relative amount quadratic in the wall speed, i.e. an absolute error cubic in
//! u_w: the O(u³) defect of D3Q19 (its third-order moments cannot hold ρuuu), which enters the
//! stress through the energy moment when it relaxes at its own rate, with the density varying
//! by the same relative amount. It vanishes in the Stokes limit. Measured at H = 16, τ = 1:
//! relative error 2.43e-6 at u_w = 0.032 and 6.08e-7 at u_w = 0.016 (absolute error of order
//! 3.00 in u_w). At the paper's full-resolution wall speed (u_w ≈ 3e-3) this is ~2e-8.
//! The issue expected round-off for the paper's rates too; this test records why that does not
//! hold and asserts the order instead.
//!
//! The runs carry a (zero) force field so both forcing sweeps are exercised; without a body
//! force the two schemes are the same collision.

use crate::common::{column_ux, observed_order, out_dir, run_to_steady, sig};
use capsule_lbm::lbm::analytic::{couette, node_y};
use capsule_lbm::lbm::{Boundary, Dims, Forcing, Lattice, LatticeParams, Precision};
use capsule_lbm::report::plot::{Plot, Series};

/// Steady Couette run; returns (max relative error over all nodes of u and ρ, steps, u column).
fn couette_run(
    tau: f64,
    k: f64,
    ny: usize,
    forcing: Forcing,
    s_e_viscous: bool,
    precision: Precision,
) -> (f64, usize, Vec<f64>) {
    let uw = 0.5 * k * ny as f64;
    let dims = Dims::new(12, ny, 1);
    let mut p = LatticeParams::new(dims, tau, Boundary::shear(k, ny));
    p.forcing = forcing;
    p.precision = precision;
    if s_e_viscous {
        p.rates.s_e = 1.0 / tau;
    }
    let mut lat = Lattice::new(p).unwrap();
    lat.force_mut();
    // The f64 runs start from the line at equilibrium: the problem is linear and its steady state
    // unique, so the start cannot change it, and only the non-equilibrium parts and the scheme's
    // own deviation from the line have to settle, not the diffusive start-up of the whole
    // profile (30 e-folds of its slowest mode, 2.3e5 steps at tau = 0.51). The f32 runs start
    // from rest, the harder path for the storage round-off (measured below).
    if precision == Precision::F64 {
        lat.set_equilibrium(|_, y, _| (1.0, [couette(node_y(y), k, ny as f64), 0.0, 0.0]));
    }
    // Steady: the column changes by less than 1e-14 u_w in 500 steps (about 100 ulps of u; a
    // stop at 1e-17 u_w was below round-off, so every run went to the step cap, 4e5 steps). A
    // steady state δ away from the line could not stop here: from the line the slowest mode
    // moves by about δ/16 in 500 steps at tau = 0.51, so the stop bounds δ by 2e-13 u_w.
    // Collided in f32 (`f32_math`) the column never settles to a fixed point: its last bits
    // keep moving by about 1e-7 u_w per 500 steps (measured from rest at tau = 0.51 and 1,
    // 4e4–1e5 steps: 4e-8 to 1.7e-7 u_w, and the mass wandering by 1e-8), so there the stop is
    // 3e-7 u_w per 500 steps. From rest that leaves up to about 5e-6 u_w of the slowest mode
    // at tau = 0.51 (it decays by 6 % in 500 steps); measured below.
    let tol = if precision == Precision::F32Math {
        3e-7
    } else {
        1e-14
    };
    let (steps, _) = run_to_steady(&mut lat, 500, tol * uw, 400_000);
    let (rho, uf) = lat.macroscopic();
    let d = lat.dims();
    let mut err: f64 = 0.0;
    for c in 0..d.cells() {
        let y = (c / d.nx) % d.ny;
        err = err
            .max((uf[0][c] - couette(node_y(y), k, ny as f64)).abs() / uw)
            .max(uf[1][c].abs() / uw)
            .max(uf[2][c].abs() / uw)
            .max((rho[c] - 1.0).abs());
    }
    (err, steps, column_ux(&lat))
}

#[test]
fn couette_is_exact_at_the_nodes_when_s_e_is_viscous() {
    let ny = 16;
    let k = 0.004;
    let uw = 0.5 * k * ny as f64;
    let mut plot = Plot::new(
        "Couette (s_e = s_nu): steady u_x(y)",
        "y (lattice units)",
        "u_x / (kH/2)",
    );
    let mut summary = Vec::new();
    for forcing in [Forcing::LallemandLuo, Forcing::Guo] {
        for tau in [0.51, 0.6, 1.0, 2.0, 10.0] {
            let (err, steps, u) = couette_run(tau, k, ny, forcing, true, Precision::F64);
            // Measured: at most 1.6e-14 (tau 0.51; 4e-15 elsewhere) over all τ and both schemes,
            // 500 steps from the line; the bound is the issue's.
            assert!(
                err <= 1e-12,
                "{forcing:?} tau {tau}: relative error {err:e} after {steps} steps"
            );
            if forcing == Forcing::LallemandLuo {
                plot = plot.with(Series::points(
                    format!("tau = {tau}"),
                    (0..ny).map(|j| (node_y(j), u[j] / uw)).collect(),
                ));
            }
            summary.push(format!("{forcing:?} tau={tau}: exact to 1e-12"));
        }
    }
    plot = plot.with(Series::line(
        "k (y - H/2)",
        vec![(0.0, -1.0), (ny as f64, 1.0)],
    ));
    plot.write_svg(&out_dir("couette").join("profile.svg"))
        .unwrap();
    insta::assert_snapshot!("couette_exact", summary.join("\n"));
}

#[test]
fn couette_with_paper_rates_deviates_at_order_mach_squared() {
    let ny = 16;
    let ks = [0.004, 0.002, 0.001];
    let mut errs = Vec::new();
    for &k in &ks {
        let (err, _, _) = couette_run(1.0, k, ny, Forcing::LallemandLuo, false, Precision::F64);
        errs.push(err);
    }
    let uws: Vec<f64> = ks.iter().map(|k| 0.5 * k * ny as f64).collect();
    let abs: Vec<f64> = errs.iter().zip(&uws).map(|(e, u)| e * u).collect();
    let order = observed_order(&uws, &abs);
    // Measured 3.00 (the absolute deviation is cubic in the wall speed).
    assert!((2.95..3.05).contains(&order), "order {order}");
    // Measured 2.59e-6 at u_w = 0.032 (the density deviation; u deviates by 2.43e-6); the
    // bound leaves 5 % for platform round-off.
    assert!(errs[0] < 2.73e-6, "relative error {:e}", errs[0]);
    Plot::new(
        "Couette, paper rates: deviation vs wall speed",
        "u_w",
        "max |u - k(y-H/2)| / u_w",
    )
    .log_log()
    .with(Series::points(
        "measured",
        uws.iter().cloned().zip(errs.iter().cloned()).collect(),
    ))
    .write_svg(&out_dir("couette").join("mach_deviation.svg"))
    .unwrap();
    insta::assert_json_snapshot!(
        "couette_paper_rates",
        serde_json::json!({
            "wall_speed": uws,
            "relative_error": errs.iter().map(|e| sig(*e, 3)).collect::<Vec<_>>(),
            "order_in_wall_speed": sig(order, 3),
        })
    );
}

#[test]
fn couette_in_f32_storage() {
    // The same exact steady state with populations stored as f32 deviations (f64 arithmetic,
    // and `f32_math`: collided in f32): what remains is the rounding, not a discretisation
    // error.
    let (ny, k) = (16, 0.004);
    for (precision, bound) in [
        (Precision::F32, F32_COUETTE_BOUND),
        (Precision::F32Math, F32_MATH_COUETTE_BOUND),
    ] {
        let mut worst: f64 = 0.0;
        for forcing in [Forcing::LallemandLuo, Forcing::Guo] {
            for tau in [0.51, 0.6, 1.0, 2.0, 10.0] {
                let (err, steps, _) = couette_run(tau, k, ny, forcing, true, precision);
                eprintln!(
                    "{precision:?} {forcing:?} tau {tau}: relative error {err:e} ({steps} steps)"
                );
                worst = worst.max(err);
            }
        }
        // f32: measured 4.8e-7 at τ = 0.6, 3.5e-7 at 0.51, 8.2e-8 at 1, 2.3e-8 at 10, the same
        // for both schemes (the f32 rounding of the stored deviations, larger where ν is
        // small). f32_math: 7.8e-7 at τ = 0.51 (26 500 steps), 1.1e-7 at 0.6, 3.7e-8 at 1,
        // 4.6e-8 at 2, 1.3e-7 at 10, both schemes (its rounding jitter and the transient its
        // looser stop leaves; run to 4e5 steps it was 5.3e-7 at 0.51, 3.2e-7 at 10). Bounds 2x.
        assert!(
            worst <= bound,
            "{precision:?} Couette: relative error {worst:e}"
        );
    }
}
const F32_COUETTE_BOUND: f64 = 1e-6;
const F32_MATH_COUETTE_BOUND: f64 = 1.6e-6;
