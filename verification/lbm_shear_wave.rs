//! Shear-wave decay: in a periodic box, u_x = U sin(2πy/L) decays as e^{−ν(2π/L)² t}. The
//! measured ν matches (1/s_ν − ½)/3, and its error converges at second order in 2π/L.
//! The amplitude is the wave's Fourier coefficient; ν is fitted from its decay between
//! t₁ = 0.1 T and t₂ = t₁ + T, T = 1/(ν k²), after the non-hydrodynamic start-up transient.

use crate::common::{observed_order, out_dir, sig};
use capsule_lbm::lbm::{viscosity_of_rate, Boundary, Dims, Lattice, LatticeParams, Precision};
use capsule_lbm::report::plot::{Plot, Series};
use std::f64::consts::PI;

fn amplitude(lat: &Lattice, l: usize) -> f64 {
    let s: f64 = (0..l)
        .map(|y| lat.density_velocity(0, y, 0).1[0] * (2.0 * PI * y as f64 / l as f64).sin())
        .sum();
    2.0 * s / l as f64
}

/// Measured ν for wavelength `l` at relaxation time `tau`, and the amplitude history.
fn measure(l: usize, tau: f64, precision: Precision) -> (f64, Vec<(f64, f64)>) {
    let nu = viscosity_of_rate(1.0 / tau);
    let k = 2.0 * PI / l as f64;
    let mut p = LatticeParams::new(Dims::new(1, l, 1), tau, Boundary::Periodic);
    p.precision = precision;
    let mut lat = Lattice::new(p).unwrap();
    let u0 = 1e-4;
    lat.set_equilibrium(|_, y, _| (1.0, [u0 * (k * y as f64).sin(), 0.0, 0.0]));
    let period = 1.0 / (nu * k * k);
    let (t1, t2) = (
        (0.1 * period).round() as usize,
        (1.1 * period).round() as usize,
    );
    let mut hist = Vec::new();
    let (mut a1, mut a2) = (0.0, 0.0);
    for t in 0..=t2 {
        if t == t1 {
            a1 = amplitude(&lat, l);
        }
        if t == t2 {
            a2 = amplitude(&lat, l);
        }
        if t % (t2 / 50).max(1) == 0 {
            hist.push((t as f64 / period, amplitude(&lat, l) / u0));
        }
        lat.step();
    }
    ((a1 / a2).ln() / (k * k * (t2 - t1) as f64), hist)
}

#[test]
fn shear_wave_decays_at_the_lattice_viscosity() {
    let tau = 0.8;
    let nu = viscosity_of_rate(1.0 / tau);
    let ls = [8usize, 16, 32, 64];
    let mut errs = Vec::new();
    let mut plot = Plot::new("Shear wave amplitude (tau = 0.8)", "t nu k^2", "A / U");
    for &l in &ls {
        let (nu_m, hist) = measure(l, tau, Precision::F64);
        errs.push((nu_m - nu).abs() / nu);
        plot = plot.with(Series::points(format!("L = {l}"), hist));
    }
    plot = plot.with(Series::line(
        "exp(-t nu k^2)",
        (0..=24)
            .map(|i| i as f64 * 0.05)
            .map(|t| (t, (-t).exp()))
            .collect(),
    ));
    plot.write_svg(&out_dir("shear_wave").join("decay.svg"))
        .unwrap();
    let ks: Vec<f64> = ls.iter().map(|l| 2.0 * PI / *l as f64).collect();
    let order = observed_order(&ks, &errs);
    eprintln!("shear wave: errors {errs:?} order {order}");
    assert!((1.9..2.1).contains(&order), "order {order}");
    // Measured relative error of ν at L = 64: 9.26e-4 (7.1e-2 at L = 8); bound 1e-3.
    assert!(errs[3] < 1e-3, "L = 64: relative error of nu {}", errs[3]);
    Plot::new(
        "Shear wave: viscosity error vs 2 pi / L",
        "2 pi / L",
        "|nu_measured - nu| / nu",
    )
    .log_log()
    .with(Series::points(
        "tau = 0.8",
        ks.iter().cloned().zip(errs.iter().cloned()).collect(),
    ))
    .write_svg(&out_dir("shear_wave").join("convergence.svg"))
    .unwrap();
    insta::assert_json_snapshot!(
        "shear_wave",
        serde_json::json!({"L": ls, "relative_error_nu": errs.iter().map(|e| sig(*e, 3)).collect::<Vec<_>>(), "order": sig(order, 3)})
    );
}

#[test]
fn shear_wave_in_f32_storage() {
    let tau = 0.8;
    let nu = viscosity_of_rate(1.0 / tau);
    let ls = [8usize, 16, 32, 64];
    let nu64: Vec<f64> = ls
        .iter()
        .map(|&l| measure(l, tau, Precision::F64).0)
        .collect();
    for (precision, bound) in [
        (Precision::F32, F32_SHEAR_BOUND),
        (Precision::F32Math, F32_MATH_SHEAR_BOUND),
    ] {
        let (mut errs, mut diffs) = (Vec::new(), Vec::new());
        for (&l, &nu64) in ls.iter().zip(&nu64) {
            let nu32 = measure(l, tau, precision).0;
            errs.push((nu32 - nu).abs() / nu);
            diffs.push((nu32 - nu64).abs() / nu);
        }
        let ks: Vec<f64> = ls.iter().map(|l| 2.0 * PI / *l as f64).collect();
        let order = observed_order(&ks, &errs);
        eprintln!(
            "{precision:?} shear wave: errors {errs:?}, order {order}, |nu32 - nu64|/nu {diffs:?}"
        );
        assert!((1.9..2.1).contains(&order), "{precision:?}: order {order}");
        // Measured |ν_f32 − ν_f64|/ν: 2.2e-8, 5.1e-9, 3.6e-8, 5.2e-8 for L = 8 … 64 (f32),
        // 5.6e-9, 1.1e-8, 1.4e-9, 8.3e-9 (f32_math), far below the discretisation error
        // (9.3e-4 at L = 64); the order is 2.087 as in f64 for both. Bounds about 2x.
        let worst = diffs.iter().cloned().fold(0.0, f64::max);
        assert!(worst < bound, "{precision:?} moves nu by {worst:e}");
    }
}
const F32_SHEAR_BOUND: f64 = 1e-7;
const F32_MATH_SHEAR_BOUND: f64 = 2.5e-8;
