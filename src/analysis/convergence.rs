//! Convergence of refinement studies: the observed order of a sequence of errors, the
//! Richardson fit D(h) = D∞ + C h^p through three runs, and the error law err = C h^p on log
//! axes (a least-squares line, also fitted on linear axes by the hydrodynamic-radius study).
//! Used by the convergence report (paper Fig. 3), the speed–accuracy map and the verification
//! cases' order bands.

use crate::Real;
use serde::Serialize;

/// The Richardson fit D(h) = D∞ + C h^p through three points.
#[derive(Clone, Debug, Serialize)]
pub struct Richardson {
    /// The order p.
    pub order: Real,
    /// The extrapolated value D∞.
    pub d_extrapolated: Real,
}

/// Fits D = D∞ + C h^p through three points with h1 > h2 > h3 (any ratios) by bisection on p
/// in [0.05, 8]. `None` where the differences are not monotone, or no order in that range
/// fits (not in the asymptotic range).
pub fn richardson(h: [Real; 3], d: [Real; 3]) -> Option<Richardson> {
    let (d12, d23) = (d[0] - d[1], d[1] - d[2]);
    if d12 == 0.0 || d23 == 0.0 || d12.signum() != d23.signum() {
        return None;
    }
    let target = d12 / d23;
    let g = |p: Real| (h[0].powf(p) - h[1].powf(p)) / (h[1].powf(p) - h[2].powf(p)) - target;
    let p = bisect(g, 0.05, 8.0)?;
    let c = d12 / (h[0].powf(p) - h[1].powf(p));
    Some(Richardson {
        order: p,
        d_extrapolated: d[2] - c * h[2].powf(p),
    })
}

/// A root of `f` in [lo, hi] by 200 bisections (to the last bit of any bracket this code
/// uses): the midpoint of the final bracket. `None` where f has the same sign at both ends.
pub(crate) fn bisect(f: impl Fn(Real) -> Real, lo: Real, hi: Real) -> Option<Real> {
    let (mut lo, mut hi) = (lo, hi);
    if f(lo).signum() == f(hi).signum() {
        return None;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid).signum() == f(lo).signum() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// Least-squares line y ≈ s·x + y₀ through `pts`: `Some((s, y₀))`; `None` with fewer than
/// two points or with every x equal.
pub fn fit_line(pts: &[(Real, Real)]) -> Option<(Real, Real)> {
    let n = pts.len() as Real;
    if pts.len() < 2 {
        return None;
    }
    let mx = pts.iter().map(|p| p.0).sum::<Real>() / n;
    let my = pts.iter().map(|p| p.1).sum::<Real>() / n;
    let sxx: Real = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx == 0.0 {
        return None;
    }
    let sxy: Real = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let s = sxy / sxx;
    Some((s, my - s * mx))
}

/// Least-squares line through (ln x, ln y): `(e^intercept, slope)`, i.e. y ≈ C x^slope (NaN
/// for both with fewer than two points or every x equal).
pub(crate) fn log_log_fit(x: &[Real], y: &[Real]) -> (Real, Real) {
    let logs: Vec<(Real, Real)> = x.iter().zip(y).map(|(x, y)| (x.ln(), y.ln())).collect();
    fit_line(&logs).map_or((Real::NAN, Real::NAN), |(slope, y0)| (y0.exp(), slope))
}

/// Least-squares slope of log(err) against log(h): the observed order of convergence.
pub fn observed_order(h: &[Real], err: &[Real]) -> Real {
    log_log_fit(h, err).1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn richardson_recovers_a_known_law() {
        let law = |h: Real| 0.3 + 0.7 * h.powf(1.7);
        let h = [0.4, 0.23, 0.1];
        let r = richardson(h, [law(h[0]), law(h[1]), law(h[2])]).unwrap();
        assert!((r.order - 1.7).abs() < 1e-9 && (r.d_extrapolated - 0.3).abs() < 1e-12);
        assert!(richardson(h, [0.3, 0.5, 0.4]).is_none());
    }

    #[test]
    fn log_log_fit_of_an_exact_law() {
        let h = [0.5, 0.25, 0.125];
        let e: Vec<Real> = h.iter().map(|h| 3.0 * h * h).collect();
        let (c, p) = log_log_fit(&h, &e);
        assert!((p - 2.0).abs() < 1e-12 && (c - 3.0).abs() < 1e-12);
        assert!((observed_order(&h, &e) - 2.0).abs() < 1e-12);
    }
}
