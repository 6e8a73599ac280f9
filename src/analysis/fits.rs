//! Least-squares fits of the paper's §4.
//!
//! - Response, eq. 4.1: D(t) = D_max [1 − e^{−t/(kτ_s)}] over the shear phase, D_max chosen
//!   in the paper's order (§4, below eq. 4.1): "if D_xy(t) has a near-constant equilibrium
//!   value after deformation, D_max is this value; otherwise, D_max is defined as the first
//!   local maximum". The plateau is the mean over the last 10 % of the phase, accepted if D
//!   varies there by less than `PLATEAU` relative (fit window: the whole phase). Otherwise the
//!   first local maximum that D falls from by more than its own sampling noise before rising
//!   above it again (fit window
//!   [0, t of the maximum]): the noise σ is the RMS scatter of the last third of the phase
//!   about a least-squares quadratic, and a fall counts when it exceeds 3√2 σ (three standard
//!   deviations of the difference of two samples), so a wiggle inside the noise is never an
//!   overshoot. `ResponseRule::OvershootFirst` keeps the rule this code used before (an
//!   overshoot of `OVERSHOOT` tested before the plateau) for comparison.
//! - Recovery, eq. 4.2: D(t) = D_stop e^{−t/(kτ_r)} from the stop, D_stop = D at the stop.
//! - Both are one-parameter least squares in the time constant (D_max and D_stop are fixed by
//!   definition): a golden-section search on ln T followed by Newton steps on the normal
//!   equation, so noise-free data recover T to round-off.
//! - Bilinear, eqs. 4.5–4.6: kτ = a η + b V + c by linear least squares, with Student-t 95 %
//!   intervals from the residual variance (n − 3 degrees of freedom) and R².

use crate::Real;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, StudentsT};

/// [`ResponseRule::OvershootFirst`] only: a drop after the first maximum larger than this
/// fraction of D marks an overshoot.
pub(crate) const OVERSHOOT: Real = 0.005;
/// A fall from a maximum counts when it exceeds this many σ of the sampling noise (3 standard
/// deviations of the difference of two samples, each with noise σ).
pub(crate) const NOISE_SIGMAS: Real = 3.0 * std::f64::consts::SQRT_2;

/// How the response fit chooses D_max.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub(crate) enum ResponseRule {
    /// The paper's order: the plateau when there is one, else the first local maximum that
    /// D falls from by more than its sampling noise.
    #[default]
    Paper,
    /// This code's earlier rule: an overshoot of more than `OVERSHOOT` first, else the plateau.
    OvershootFirst,
}
/// Largest relative variation over the last 10 % of the phase for a plateau.
pub(crate) const PLATEAU: Real = 0.01;

/// Why a fit could not be made, in words a report can print.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// Fewer samples (or runs) than the fit needs: how many there are, how many it needs.
    #[error("{0} samples: a fit needs at least {1}")]
    TooFew(usize, usize),
    /// A response phase whose D neither settles nor peaks, so eq. 4.1 has no D_max.
    #[error("D never reaches a plateau (it varies by {variation:.3} relative over the last 10 % of the phase) or a maximum")]
    NoPlateau {
        /// D's relative variation over the last 10 % of the phase.
        variation: Real,
    },
    /// A time or a deformation that is NaN or infinite.
    #[error("the data are not finite")]
    NotFinite,
    /// Eqs. 4.5–4.6 cannot be solved: the runs do not vary η and V independently.
    #[error("the design is singular: the varied parameters do not separate a, b and c")]
    Singular,
}

/// A one-parameter exponential fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExpFit {
    /// The time constant in units of the sample times (kτ when times are kt).
    pub tau: Real,
    /// D_max (response) or D_stop (recovery).
    pub amplitude: Real,
    /// Coefficient of determination of the fitted curve against D over the window.
    pub r2: Real,
    /// The fit window [t0, t1].
    pub window: (Real, Real),
    /// "plateau" or "first maximum" for a response fit in the paper's order ("overshoot" for
    /// the first maximum under `ResponseRule::OvershootFirst`), "recovery" otherwise.
    pub rule: String,
    /// Response fits: the sampling noise σ of D (see the module docs), where measured.
    #[serde(default)]
    pub noise: Option<Real>,
}

fn check(t: &[Real], d: &[Real], min: usize) -> Result<(), FitError> {
    if t.len() != d.len() || t.len() < min {
        return Err(FitError::TooFew(t.len().min(d.len()), min));
    }
    if t.iter().chain(d).any(|v| !v.is_finite()) {
        return Err(FitError::NotFinite);
    }
    Ok(())
}

/// Fits y ≈ model(t, T) = A g(t/T) for T by least squares; `g` and its derivative in s = t/T.
fn fit_tau(
    t: &[Real],
    y: &[Real],
    amp: Real,
    g: impl Fn(Real) -> Real,
    dg: impl Fn(Real) -> Real,
) -> Real {
    let sse = |tau: Real| {
        t.iter()
            .zip(y)
            .map(|(ti, yi)| (yi - amp * g(ti / tau)).powi(2))
            .sum::<Real>()
    };
    let span = t.iter().cloned().fold(0.0, Real::max).max(1e-300);
    // Golden section on ln T over [span·1e-4, span·1e3].
    let (mut lo, mut hi) = ((span * 1e-4).ln(), (span * 1e3).ln());
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (hi - phi * (hi - lo), lo + phi * (hi - lo));
    let (mut f1, mut f2) = (sse(x1.exp()), sse(x2.exp()));
    for _ in 0..120 {
        if f1 < f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - phi * (hi - lo);
            f1 = sse(x1.exp());
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + phi * (hi - lo);
            f2 = sse(x2.exp());
        }
    }
    let mut tau = (0.5 * (lo + hi)).exp();
    // Newton on dSSE/dT = 0 with a numerical second derivative, accepted only if it lowers SSE.
    let grad = |tau: Real| {
        t.iter()
            .zip(y)
            .map(|(ti, yi)| {
                let s = ti / tau;
                -2.0 * (yi - amp * g(s)) * amp * dg(s) * (-s / tau)
            })
            .sum::<Real>()
    };
    for _ in 0..8 {
        let h = tau * 1e-6;
        let curv = (grad(tau + h) - grad(tau - h)) / (2.0 * h);
        // A NaN curvature or step ends the refinement like a non-positive one.
        if curv.is_nan() || curv <= 0.0 {
            break;
        }
        let next = tau - grad(tau) / curv;
        if next.is_nan() || next <= 0.0 || sse(next) > sse(tau) {
            break;
        }
        tau = next;
    }
    tau
}

fn r_squared(y: &[Real], model: impl Fn(usize) -> Real) -> Real {
    let mean = y.iter().sum::<Real>() / y.len() as Real;
    let ss_tot: Real = y.iter().map(|v| (v - mean).powi(2)).sum();
    let ss_res: Real = y
        .iter()
        .enumerate()
        .map(|(i, v)| (v - model(i)).powi(2))
        .sum();
    if ss_tot > 0.0 {
        1.0 - ss_res / ss_tot
    } else {
        1.0
    }
}

/// The sampling noise of D: the RMS residual (n − 3 degrees of freedom) of a least-squares
/// quadratic in t over the last third of the samples (at least 6). `None` with fewer samples.
pub(crate) fn sampling_noise(t: &[Real], d: &[Real]) -> Option<Real> {
    let n = t.len().min(d.len());
    let m = (n / 3).max(6);
    if n < m || m < 6 {
        return None;
    }
    let (t, d) = (&t[n - m..n], &d[n - m..n]);
    // Centre and scale t so the normal equations are well conditioned.
    let (t0, t1) = (t[0], t[m - 1]);
    let span = (t1 - t0).max(1e-300);
    let a = DMatrix::from_fn(m, 3, |i, j| ((t[i] - t0) / span - 0.5).powi(j as i32));
    let y = DVector::from_column_slice(d);
    let coef = a.clone().svd(true, true).solve(&y, 1e-14).ok()?;
    let r = y - a * coef;
    Some((r.norm_squared() / (m - 3) as Real).sqrt())
}

/// The tail plateau: its mean if D varies by less than `PLATEAU` over the last 10 %.
fn plateau(d: &[Real]) -> Result<Real, FitError> {
    let n = d.len();
    let tail = &d[n - (n / 10).max(2)..];
    let mean = tail.iter().sum::<Real>() / tail.len() as Real;
    let (mn, mx) = tail
        .iter()
        .fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    let variation = (mx - mn) / mean.abs().max(1e-300);
    if variation > PLATEAU {
        Err(FitError::NoPlateau { variation })
    } else {
        Ok(mean)
    }
}

/// Eq. 4.1 on the shear phase: times `t` from the start (kt), deformation `d`; D_max in the
/// paper's order (`ResponseRule::Paper`).
pub fn response(t: &[Real], d: &[Real]) -> Result<ExpFit, FitError> {
    response_with(t, d, ResponseRule::Paper)
}

/// Eq. 4.1 with a chosen rule for D_max.
pub(crate) fn response_with(
    t: &[Real],
    d: &[Real],
    rule: ResponseRule,
) -> Result<ExpFit, FitError> {
    check(t, d, 5)?;
    let n = t.len();
    let noise = sampling_noise(t, d);
    let (amp, end, name) = match rule {
        ResponseRule::Paper => match plateau(d) {
            Ok(mean) => (mean, n, "plateau"),
            Err(no_plateau) => {
                // The first local maximum that D falls from by more than its noise before it
                // rises above it again (a wiggle on the rise recovers first).
                let threshold = NOISE_SIGMAS * noise.unwrap_or(0.0);
                let mut found = None;
                for i in 1..n - 1 {
                    if d[i] >= d[i - 1] && d[i] > d[i + 1] {
                        let fall = d[i + 1..]
                            .iter()
                            .take_while(|v| **v <= d[i])
                            .fold(d[i], |m, v| m.min(*v));
                        if d[i] - fall > threshold {
                            found = Some(i);
                            break;
                        }
                    }
                }
                match found {
                    Some(i) => (d[i], i + 1, "first maximum"),
                    None => return Err(no_plateau),
                }
            }
        },
        ResponseRule::OvershootFirst => {
            let mut found = None;
            for i in 1..n - 1 {
                if d[i] >= d[i - 1] && d[i] > d[i + 1] {
                    let after_min = d[i + 1..].iter().cloned().fold(Real::INFINITY, Real::min);
                    if d[i] - after_min > OVERSHOOT * d[i].abs() {
                        found = Some(i);
                    }
                    break;
                }
            }
            match found {
                Some(i) => (d[i], i + 1, "overshoot"),
                None => (plateau(d)?, n, "plateau"),
            }
        }
    };
    let (tw, dw) = (&t[..end], &d[..end]);
    let g = |s: Real| 1.0 - (-s).exp();
    let dg = |s: Real| (-s).exp();
    let tau = fit_tau(tw, dw, amp, g, dg);
    let r2 = r_squared(dw, |i| amp * g(tw[i] / tau));
    Ok(ExpFit {
        tau,
        amplitude: amp,
        r2,
        window: (tw[0], tw[end - 1]),
        rule: name.into(),
        noise,
    })
}

/// Eq. 4.2 on the recovery phase: times `t` from the stop (kt), deformation `d` (`d[0]` at the
/// stop).
pub fn recovery(t: &[Real], d: &[Real]) -> Result<ExpFit, FitError> {
    check(t, d, 3)?;
    let amp = d[0];
    let g = |s: Real| (-s).exp();
    let dg = |s: Real| -(-s).exp();
    let tau = fit_tau(t, d, amp, g, dg);
    let r2 = r_squared(d, |i| amp * g(t[i] / tau));
    Ok(ExpFit {
        tau,
        amplitude: amp,
        r2,
        window: (t[0], t[t.len() - 1]),
        rule: "recovery".into(),
        noise: None,
    })
}

/// kτ = a η + b V + c with 95 % confidence half-widths.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bilinear {
    /// Coefficient a of η.
    pub a: Real,
    /// Coefficient b of V.
    pub b: Real,
    /// The constant c.
    pub c: Real,
    /// 95 % half-widths of a, b, c (Student t, n − 3 degrees of freedom).
    pub ci95: [Real; 3],
    /// Coefficient of determination of the plane against the runs' kτ.
    pub r2: Real,
    /// Number of runs fitted.
    pub n: usize,
}

/// Eqs. 4.5–4.6: least squares over the runs (η_i, V_i, kτ_i). Needs at least four runs (one
/// degree of freedom for the intervals).
pub fn bilinear(eta: &[Real], v: &[Real], y: &[Real]) -> Result<Bilinear, FitError> {
    let n = y.len();
    if eta.len() != n || v.len() != n || n < 4 {
        return Err(FitError::TooFew(n.min(eta.len()).min(v.len()), 4));
    }
    if eta.iter().chain(v).chain(y).any(|x| !x.is_finite()) {
        return Err(FitError::NotFinite);
    }
    let x = DMatrix::from_fn(n, 3, |i, j| match j {
        0 => eta[i],
        1 => v[i],
        _ => 1.0,
    });
    let yv = DVector::from_column_slice(y);
    let xtx = x.transpose() * &x;
    let inv = xtx.try_inverse().ok_or(FitError::Singular)?;
    let beta = &inv * x.transpose() * &yv;
    let resid = &yv - &x * &beta;
    let dof = (n - 3) as Real;
    let s2 = resid.norm_squared() / dof;
    let t = StudentsT::new(0.0, 1.0, dof)
        .map_err(|_| FitError::TooFew(n, 4))?
        .inverse_cdf(0.975);
    let ci = |k: usize| t * (s2 * inv[(k, k)]).sqrt();
    let r2 = r_squared(y, |i| beta[0] * eta[i] + beta[1] * v[i] + beta[2]);
    Ok(Bilinear {
        a: beta[0],
        b: beta[1],
        c: beta[2],
        ci95: [ci(0), ci(1), ci(2)],
        r2,
        n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize, end: Real) -> Vec<Real> {
        (0..n).map(|i| end * i as Real / (n - 1) as Real).collect()
    }

    #[test]
    fn response_and_recovery_recover_known_times_to_round_off() {
        let t = grid(201, 8.0);
        let d: Vec<Real> = t.iter().map(|s| 0.26 * (1.0 - (-s / 0.45).exp())).collect();
        let f = response(&t, &d).unwrap();
        assert_eq!(f.rule, "plateau");
        // The plateau D_max is the mean of the tail, slightly below 0.26 (the curve still rises
        // by e^{−16}): measured τ error −6.8e-8; bound 1e-6.
        assert!((f.tau - 0.45).abs() < 1e-6, "tau {}", f.tau);
        let d: Vec<Real> = t.iter().map(|s| 0.28 * (-s / 0.62).exp()).collect();
        let f = recovery(&t, &d).unwrap();
        // Measured τ error 0 (round-off); bound 1e-12 relative.
        assert!((f.tau - 0.62).abs() < 1e-12 * 0.62, "tau {}", f.tau);
        assert!((f.r2 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_settled_overshoot_is_a_plateau_in_the_papers_order() {
        // An overshoot of 0.03 that has decayed to 0.3 % by the end: the paper's order takes
        // the equilibrium; the earlier rule took the first maximum.
        let t = grid(301, 6.0);
        let d: Vec<Real> = t
            .iter()
            .map(|s| 0.5 * (1.0 - (-s / 0.7).exp()) + 0.03 * (s / 1.5).sin() * (-s / 3.0).exp())
            .collect();
        let f = response(&t, &d).unwrap();
        assert_eq!(f.rule, "plateau");
        assert_eq!(f.window.1, 6.0);
        let f = response_with(&t, &d, ResponseRule::OvershootFirst).unwrap();
        assert_eq!(f.rule, "overshoot");
        assert!(f.window.1 < 6.0);
    }

    #[test]
    fn without_a_plateau_the_first_maximum_above_the_noise() {
        // A persistent oscillation (no plateau: 6 % over the tail) with a pseudo-random noise
        // of σ = 0.002: the first maximum that D falls from by more than 3√2 σ is the real
        // one (near s = 2), not one of the noise wiggles on the rise.
        let t = grid(601, 12.0);
        let mut x: u64 = 12345;
        let mut noise = || {
            // Sum of 12 uniforms minus 6: unit variance, deterministic.
            let mut acc = 0.0;
            for _ in 0..12 {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                acc += (x >> 11) as Real / (1u64 << 53) as Real;
            }
            acc - 6.0
        };
        let clean = |s: Real| 0.5 * (1.0 - (-s / 0.7).exp()) + 0.03 * (s / 1.5).sin();
        let d: Vec<Real> = t.iter().map(|&s| clean(s) + 0.002 * noise()).collect();
        let f = response(&t, &d).unwrap();
        assert_eq!(f.rule, "first maximum");
        // The clean curve's first maximum is at s = 3.1; noise moves the sampled one.
        assert!(f.window.1 > 2.6 && f.window.1 < 3.6, "{:?}", f.window);
        // The measured noise: measured 0.0025, the injected 0.002 plus the part of the
        // oscillation a quadratic over the last third leaves; bound 0.001.
        let sigma = f.noise.unwrap();
        eprintln!("first maximum at {:?}, sigma {sigma:.5}", f.window);
        assert!((sigma - 0.002).abs() < 0.001, "{sigma}");
        // The same noise on a plain rise without a plateau gives no maximum: an error.
        let d: Vec<Real> = t.iter().map(|&s| 0.05 * s + 0.002 * noise()).collect();
        assert!(matches!(response(&t, &d), Err(FitError::NoPlateau { .. })));
    }

    #[test]
    fn no_plateau_is_an_error_not_a_nan() {
        let t = grid(50, 2.0);
        let d: Vec<Real> = t.iter().map(|s| 0.1 * s).collect();
        assert!(matches!(response(&t, &d), Err(FitError::NoPlateau { .. })));
    }

    #[test]
    fn bilinear_is_exact_on_a_plane_and_refuses_three_runs() {
        let eta = [0.0, 5.0, 10.0, 0.0, 5.0, 10.0];
        let v = [0.2, 0.2, 0.2, 5.0, 5.0, 5.0];
        let y: Vec<Real> = eta
            .iter()
            .zip(&v)
            .map(|(e, v)| 0.0208 * e + 0.059 * v + 0.4158)
            .collect();
        let f = bilinear(&eta, &v, &y).unwrap();
        assert!(
            (f.a - 0.0208).abs() < 1e-14
                && (f.b - 0.059).abs() < 1e-14
                && (f.c - 0.4158).abs() < 1e-13
        );
        assert!(f.ci95.iter().all(|c| *c < 1e-12));
        assert!(matches!(
            bilinear(&eta[..3], &v[..3], &y[..3]),
            Err(FitError::TooFew(3, 4))
        ));
        // The t quantile FACTS.md gives: 10 degrees of freedom, 2.228139.
        let q = StudentsT::new(0.0, 1.0, 10.0).unwrap().inverse_cdf(0.975);
        assert!((q - 2.228139).abs() < 1e-6);
    }

    #[test]
    fn noisy_bilinear_coefficients_fall_inside_their_intervals() {
        // A deterministic pseudo-noise of amplitude 0.01 on a 3 × 3 ensemble.
        let mut eta = Vec::new();
        let mut v = Vec::new();
        let mut y = Vec::new();
        let mut k = 1u64;
        for e in [0.0, 5.0, 10.0] {
            for vv in [0.2, 1.0, 5.0] {
                k = k
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let noise = ((k >> 11) as Real / (1u64 << 53) as Real - 0.5) * 0.02;
                eta.push(e);
                v.push(vv);
                y.push(0.05 * e + 0.27 * vv + 0.4 + noise);
            }
        }
        let f = bilinear(&eta, &v, &y).unwrap();
        assert!(
            (f.a - 0.05).abs() < f.ci95[0]
                && (f.b - 0.27).abs() < f.ci95[1]
                && (f.c - 0.4).abs() < f.ci95[2]
        );
        assert!(f.r2 > 0.99);
    }
}
