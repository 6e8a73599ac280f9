//! Convergence of refinement studies: the observed order of a sequence of errors, the
//! Richardson fit D(h) = D∞ + C h^p through three runs, and the error law err = C h^p on log
//! axes. Used by the convergence report (paper Fig. 3), the speed–accuracy map and the
//! verification cases' order bands.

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
    let (mut lo, mut hi) = (0.05, 8.0);
    if g(lo).signum() == g(hi).signum() {
        return None;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid).signum() == g(lo).signum() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let p = 0.5 * (lo + hi);
    let c = d12 / (h[0].powf(p) - h[1].powf(p));
    Some(Richardson {
        order: p,
        d_extrapolated: d[2] - c * h[2].powf(p),
    })
}

/// Least-squares line through (ln x, ln y): `(e^intercept, slope)`, i.e. y ≈ C x^slope.
pub(crate) fn log_log_fit(x: &[Real], y: &[Real]) -> (Real, Real) {
    let n = x.len() as Real;
    let lx: Vec<Real> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<Real> = y.iter().map(|v| v.ln()).collect();
    let mx = lx.iter().sum::<Real>() / n;
    let my = ly.iter().sum::<Real>() / n;
    let sxy: Real = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: Real = lx.iter().map(|x| (x - mx).powi(2)).sum();
    let slope = sxy / sxx;
    ((my - slope * mx).exp(), slope)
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
