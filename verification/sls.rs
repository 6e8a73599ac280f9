//! Standard linear solid (paper eqs. 2.11–2.15, τ₁ = μ_s/E_m) on a flat two-triangle sheet in
//! simple shear x' = x + γy, where J = 1 and the shear tension is σ₁₂ = P₁₂ = −Σ f_x(top)/L.
//! Closed forms (reference-data README; G∞ = E_s/3, G₁ = E_m/3): step strain
//! σ = γ₀(G∞ + G₁e^{−t/τ₁}); constant rate σ = G∞γ̇t + G₁τ₁γ̇(1 − e^{−t/τ₁}); creep under σ₀,
//! γ = (σ₀/G∞)[1 − G₁/(G∞ + G₁) e^{−t/τ_c}], τ_c = τ₁(G∞ + G₁)/G∞. Those are small-strain
//! forms; at finite strain the law gives σ₁₂ = G∞γ + G₁(I₁₂ + γI₂₂), whose closed forms are
//! also used so that discretisation and nonlinearity are measured separately. Claims and
//! tolerances:
//! - step strain: the finite-strain closed form γ + γ³ e^{−t/τ₁}… is met to round-off for any
//!   dt (the strain is constant after the jump; measured 2.0e-15, bound 1e-13); the linear
//!   closed form differs by the O(γ²) nonlinearity (measured 1.7e-3 at γ₀ = 0.05; bound 1.2γ₀²).
//! - constant rate: G₁₂ = γ is linear in t, so I₁₂ is exact; G₂₂ = 1 + γ² is not, so the
//!   error is O(dt²) through γI₂₂ (measured 9.5e-7, 2.4e-7, 5.9e-8 at dt/τ₁ = 0.2, 0.1, 0.05:
//!   order 2.00, band 1.9..2.1; bound 3e-7 at 0.1); the linear closed form deviates by 1.15e-3
//!   at γ ≤ 0.05 (bound 1.5e-3).
//! - the recurrence (2.15) reproduces the history integral of any piecewise-linear signal to
//!   round-off for dt/τ₁ from 0.01 to 10 (measured 6.8e-16 relative, bound 1e-14).
//! - creep, solved for γ each step at constant load: O(dt²) error (the strain is exponential,
//!   not linear, within a step) plus O(γ²) nonlinearity (σ₀ = 1e-4 G∞): measured 7.3e-6,
//!   1.8e-6, 4.6e-7 of σ₀/G∞ at dt/τ₁ = 0.04, 0.02, 0.01, order 2.00 (band 1.8..2.2; bound 6e-7).
//! - Kelvin–Voigt limit: with μ_s fixed, the SLS stress approaches Kelvin–Voigt as 1/G, G =
//!   E_m/E_s (log-log slope over G = 10..1000 measured −0.973, −1.00 between the last two;
//!   band −1.05..−0.95). With τ₁ = E_m/μ_s as printed in the paper there is no such limit.

use crate::common::{observed_order, out_dir, sig};
use capsule_lbm::membrane::{Law, Membrane, Mesh, Recurrence};
use capsule_lbm::report::plot::{Plot, Series};
use nalgebra::Vector3;

const E_S: f64 = 3.0; // G_inf = 1
const E_M: f64 = 6.0; // G_1 = 2
const TAU1: f64 = 1.0;
const G_INF: f64 = E_S / 3.0;
const G_1: f64 = E_M / 3.0;

fn square() -> Mesh {
    let v = vec![
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(1.0, 1.0, 0.0),
        Vector3::new(0.0, 1.0, 0.0),
    ];
    Mesh::new(v, vec![[0, 1, 2], [0, 2, 3]]).unwrap()
}

fn sls() -> Membrane {
    Membrane::new(
        square(),
        Law::StandardLinearSolid {
            e_s: E_S,
            e_m: E_M,
            mu_s: E_M * TAU1,
        },
        None,
    )
    .unwrap()
}

/// σ₁₂ of the unit square sheared by γ, advancing (or only trying) one step of length dt.
fn shear_stress(mem: &mut Membrane, gamma: f64, dt: f64, commit: bool) -> f64 {
    let x: Vec<_> = mem
        .reference()
        .vertices
        .iter()
        .map(|p| Vector3::new(p.x + gamma * p.y, p.y, 0.0))
        .collect();
    let mut f = [Vector3::zeros(); 4];
    if commit {
        mem.forces(&x, dt, &mut f).unwrap();
    } else {
        mem.forces_no_update(&x, dt, &mut f).unwrap();
    }
    -(f[2].x + f[3].x)
}

#[test]
fn step_strain() {
    let g0 = 0.05;
    let mut worst: f64 = 0.0;
    let mut worst_linear: f64 = 0.0;
    let mut curve = vec![];
    let mut exact_curve = vec![];
    for dt in [0.01, 0.1, 0.5, 2.0] {
        let mut mem = sls();
        shear_stress(&mut mem, g0, 0.0, true);
        let steps = (6.0 / dt) as usize;
        for n in 1..=steps {
            let t = n as f64 * dt;
            let s = shear_stress(&mut mem, g0, dt, true);
            let exact = G_INF * g0 + G_1 * (-t / TAU1).exp() * (g0 + g0.powi(3));
            let linear = g0 * (G_INF + G_1 * (-t / TAU1).exp());
            worst = worst.max((s - exact).abs() / exact);
            worst_linear = worst_linear.max((s - linear).abs() / linear);
            if dt == 0.1 {
                curve.push((t, s / (G_INF * g0)));
                exact_curve.push((t, linear / (G_INF * g0)));
            }
        }
    }
    eprintln!("step: finite-strain {worst:.2e}, linear closed form {worst_linear:.3e}");
    // Measured 2.0e-15 against the finite-strain form; 1.7e-3 (≈ 0.66γ₀²) against the linear one.
    assert!(worst < 1e-13, "{worst}");
    assert!(worst_linear < 1.2 * g0 * g0, "{worst_linear}");
    Plot::new(
        "SLS step strain, gamma0 = 0.05",
        "t / tau1",
        "sigma_xy / (G_inf gamma0)",
    )
    .with(Series::points("membrane FE, dt = 0.1 tau1", curve))
    .with(Series::line("1 + (G1/G_inf) exp(-t/tau1)", exact_curve))
    .write_svg(&out_dir("sls").join("step_strain.svg"))
    .unwrap();
    insta::assert_json_snapshot!(
        "step_strain",
        serde_json::json!({ "linear_closed_form_rel_dev": sig(worst_linear, 3) })
    );
}

/// Worst relative error of the constant-rate response against the finite-strain closed form.
fn constant_rate(
    dt: f64,
    rate: f64,
    t_end: f64,
    curve: Option<&mut Vec<(f64, f64)>>,
) -> (f64, f64) {
    let mut mem = sls();
    let mut worst: f64 = 0.0;
    let mut worst_lin: f64 = 0.0;
    let mut pts = vec![];
    let steps = (t_end / dt).round() as usize;
    for n in 1..=steps {
        let t = n as f64 * dt;
        let g = rate * t;
        let s = shear_stress(&mut mem, g, dt, true);
        let e = (-t / TAU1).exp();
        let i12 = TAU1 * rate * (1.0 - e);
        let i22 = 2.0 * rate * rate * TAU1 * (t - TAU1 * (1.0 - e));
        let exact = G_INF * g + G_1 * (i12 + g * i22);
        let linear = G_INF * rate * t + G_1 * TAU1 * rate * (1.0 - e);
        worst = worst.max((s - exact).abs() / exact);
        worst_lin = worst_lin.max((s - linear).abs() / linear);
        pts.push((t, s / (G_INF * rate * TAU1)));
    }
    if let Some(c) = curve {
        *c = pts;
    }
    (worst, worst_lin)
}

#[test]
fn constant_strain_rate() {
    let rate = 0.01;
    let dts = [0.2, 0.1, 0.05];
    let mut errs = vec![];
    let mut lin = 0.0;
    let mut curve = vec![];
    for &dt in &dts {
        let (e, l) = constant_rate(
            dt,
            rate,
            5.0,
            if dt == 0.1 { Some(&mut curve) } else { None },
        );
        errs.push(e);
        lin = l;
    }
    let order = observed_order(&dts, &errs);
    eprintln!("constant rate errors {errs:?} order {order:.3} linear dev {lin:.3e}");
    assert!((1.9..=2.1).contains(&order), "order {order}");
    assert!(errs[1] < BOUND_RATE_DT01, "{}", errs[1]);
    assert!(lin < 1.5e-3, "{lin}");
    let exact: Vec<_> = (1..=50)
        .map(|k| {
            let t = 0.1 * k as f64;
            (
                t,
                (G_INF * rate * t + G_1 * TAU1 * rate * (1.0 - (-t / TAU1).exp()))
                    / (G_INF * rate * TAU1),
            )
        })
        .collect();
    Plot::new(
        "SLS at constant shear rate",
        "t / tau1",
        "sigma_xy / (G_inf rate tau1)",
    )
    .with(Series::points("membrane FE, dt = 0.1 tau1", curve))
    .with(Series::line(
        "G_inf g t + G1 tau1 g (1 - exp(-t/tau1))",
        exact,
    ))
    .write_svg(&out_dir("sls").join("constant_rate.svg"))
    .unwrap();
    insta::assert_json_snapshot!(
        "constant_rate",
        serde_json::json!({
            "err_vs_finite_strain": errs.iter().map(|e| sig(*e, 2)).collect::<Vec<_>>(),
            "order": sig(order, 3),
            "linear_closed_form_rel_dev": sig(lin, 2),
        })
    );
}
// Measured 2.37e-7 at dt = 0.1 τ₁.
const BOUND_RATE_DT01: f64 = 3e-7;

#[test]
fn recurrence_exact_for_piecewise_linear() {
    let mut worst: f64 = 0.0;
    for ratio in [0.01, 0.1, 1.0, 10.0] {
        let dt = ratio * TAU1;
        let rec = Recurrence::new(dt, TAU1);
        let slopes: Vec<f64> = (0..60).map(|n| ((n * 7919) % 13) as f64 - 6.0).collect();
        let mut integral = 0.0;
        for n in 0..slopes.len() {
            integral = rec.step(integral, slopes[n] * dt);
            // Direct sum of ∫ e^{−(t−s)/τ} slope_m ds over the completed steps.
            let t = (n + 1) as f64 * dt;
            let direct: f64 = (0..=n)
                .map(|m| {
                    let (a, b) = (m as f64 * dt, (m + 1) as f64 * dt);
                    slopes[m] * TAU1 * ((-(t - b) / TAU1).exp() - (-(t - a) / TAU1).exp())
                })
                .sum();
            let scale: f64 = slopes.iter().map(|s| s.abs()).fold(0.0, f64::max) * TAU1;
            worst = worst.max((integral - direct).abs() / scale);
        }
    }
    eprintln!("recurrence worst {worst:.2e}");
    // Measured 6.8e-16: round-off of the direct sum and of the recurrence.
    assert!(worst < 1e-14, "{worst}");
}

#[test]
fn creep() {
    let s0 = 1e-4 * G_INF;
    let tau_c = TAU1 * (G_INF + G_1) / G_INF;
    let closed = |t: f64| s0 / G_INF * (1.0 - G_1 / (G_INF + G_1) * (-t / tau_c).exp());
    let run = |dt: f64, pts: Option<&mut Vec<(f64, f64)>>| -> f64 {
        let mut mem = sls();
        let mut g = 0.0;
        let mut worst: f64 = 0.0;
        let mut out = vec![];
        let steps = (8.0 / dt).round() as usize;
        for n in 0..=steps {
            let step = if n == 0 { 0.0 } else { dt };
            // σ₁₂(γ) is affine to O(γ²): secant iterations converge in a few steps.
            let mut g1 = g + 1e-6;
            let mut r0 = shear_stress(&mut mem, g, step, false) - s0;
            for _ in 0..20 {
                let r1 = shear_stress(&mut mem, g1, step, false) - s0;
                if r1.abs() < 1e-17 || r1 == r0 {
                    break;
                }
                let g2 = g1 - r1 * (g1 - g) / (r1 - r0);
                g = g1;
                r0 = r1;
                g1 = g2;
            }
            g = g1;
            shear_stress(&mut mem, g, step, true);
            let t = n as f64 * dt;
            worst = worst.max((g - closed(t)).abs() / (s0 / G_INF));
            out.push((t, g * G_INF / s0));
        }
        if let Some(p) = pts {
            *p = out;
        }
        worst
    };
    let mut curve = vec![];
    let dts = [0.04, 0.02, 0.01];
    let errs: Vec<f64> = dts
        .iter()
        .map(|&dt| run(dt, if dt == 0.02 { Some(&mut curve) } else { None }))
        .collect();
    let order = observed_order(&dts, &errs);
    eprintln!("creep errors {errs:?} order {order:.3}");
    assert!((1.8..=2.2).contains(&order), "creep order {order}");
    assert!(errs[2] < BOUND_CREEP_DT001, "{}", errs[2]);
    let exact: Vec<_> = (0..=80)
        .map(|k| 0.1 * k as f64)
        .map(|t| (t, closed(t) * G_INF / s0))
        .collect();
    Plot::new(
        "SLS creep under constant shear tension",
        "t / tau1",
        "gamma G_inf / sigma0",
    )
    .with(Series::points("membrane FE, dt = 0.02 tau1", curve))
    .with(Series::line("closed form", exact))
    .write_svg(&out_dir("sls").join("creep.svg"))
    .unwrap();
    insta::assert_json_snapshot!(
        "creep",
        serde_json::json!({ "err": errs.iter().map(|e| sig(*e, 2)).collect::<Vec<_>>(), "order": sig(order, 3) })
    );
}
// Measured 4.56e-7 at dt = 0.01 τ₁.
const BOUND_CREEP_DT001: f64 = 6e-7;

#[test]
fn kelvin_voigt_limit() {
    let mu_s = 3.0;
    let gamma0 = 0.05;
    let dt = 1e-5;
    let steps = 100_000;
    let gamma = |t: f64| 0.5 * gamma0 * (1.0 - (2.0 * std::f64::consts::PI * t).cos());
    let mut kv = Membrane::new(square(), Law::KelvinVoigt { e_s: E_S, mu_s }, None).unwrap();
    let mut elastic = Membrane::new(square(), Law::NeoHookean { e_s: E_S }, None).unwrap();
    let mut kv_stress = Vec::with_capacity(steps);
    let mut visc_scale: f64 = 0.0;
    for n in 1..=steps {
        let g = gamma(n as f64 * dt);
        let s = shear_stress(&mut kv, g, dt, true);
        visc_scale = visc_scale.max((s - shear_stress(&mut elastic, g, dt, true)).abs());
        kv_stress.push(s);
    }
    let ratios = [10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0];
    let mut errs = vec![];
    for &ratio in &ratios {
        let e_m = ratio * E_S;
        let mut m = Membrane::new(
            square(),
            Law::StandardLinearSolid {
                e_s: E_S,
                e_m,
                mu_s,
            },
            None,
        )
        .unwrap();
        let mut worst: f64 = 0.0;
        for n in 1..=steps {
            let s = shear_stress(&mut m, gamma(n as f64 * dt), dt, true);
            worst = worst.max((s - kv_stress[n - 1]).abs());
        }
        errs.push(worst / visc_scale);
    }
    let slope = observed_order(&ratios, &errs);
    eprintln!("KV errors {errs:?} slope {slope:.4}");
    assert!((-1.05..=-0.95).contains(&slope), "slope {slope}");
    Plot::new(
        "SLS -> Kelvin-Voigt as G = E_m/E_s grows (mu_s fixed)",
        "G",
        "max |sigma_SLS - sigma_KV| / max viscous",
    )
    .log_log()
    .with(Series::points(
        "SLS",
        ratios.iter().copied().zip(errs.iter().copied()).collect(),
    ))
    .write_svg(&out_dir("sls").join("kelvin_voigt_limit.svg"))
    .unwrap();
    insta::assert_json_snapshot!(
        "kelvin_voigt",
        serde_json::json!({ "err": errs.iter().map(|e| sig(*e, 3)).collect::<Vec<_>>(), "slope": sig(slope, 3) })
    );
}
