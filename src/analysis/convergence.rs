//! Convergence of refinement studies: the observed order of a sequence of errors, the
//! Richardson fit D(h) = D∞ + C h^p through three runs, and the error law err = C h^p on log
//! axes (a least-squares line, also fitted on linear axes by the hydrodynamic-radius study).
//! Used by the convergence report (paper Fig. 3), the speed–accuracy map and the verification
//! cases' order bands.

use crate::Real;
use serde::Serialize;

/// The Richardson fit D(h) = D∞ + C h^p through three points.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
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

/// Richardson's extrapolation from two resolutions at an order known from elsewhere: with
/// D(h) = D∞ + C h^p through (h1, d1), (h2, d2), h1 > h2 > 0, D∞ = d2 + (d2 − d1)/((h1/h2)^p − 1).
/// Used where only two resolutions are affordable (the Table 1 ensembles) and the order comes
/// from a ladder of three or more.
pub fn richardson_at_order(h: [Real; 2], d: [Real; 2], p: Real) -> Real {
    d[1] + (d[1] - d[0]) / ((h[0] / h[1]).powf(p) - 1.0)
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

/// The grid convergence index of the finest of three runs (Celik et al. 2008, J. Fluids Eng.
/// 130:078001, the ASME procedure for non-uniform refinement ratios): the apparent order p
/// from the fixed-point iteration of their eqs. 3–5, the extrapolated value, and the
/// fine-grid index GCI = F_s |(φ₁ − φ₂)/φ₁| / (r₂₁^p − 1) with the safety factor F_s = 1.25.
#[derive(Clone, Debug, Serialize, serde::Deserialize, PartialEq)]
pub struct Gci {
    /// The apparent order p.
    pub order: Real,
    /// The extrapolated value φ_ext.
    pub extrapolated: Real,
    /// GCI of the finest run, relative: the exact value lies within φ₁(1 ± gci) with the
    /// procedure's ~95 % confidence when the runs are in the asymptotic range.
    pub gci: Real,
    /// The asymptotic-range check GCI₃₂ / (r₂₁^p GCI₂₁), ≈ 1 in the asymptotic range.
    pub asymptotic_ratio: Real,
    /// Whether the two differences change sign (oscillatory convergence: p and the limit are
    /// then not to be trusted; Celik et al. report |ε₃₂/ε₂₁| in its place).
    pub oscillatory: bool,
}

/// [`Gci`] of three runs, `h` from coarse to fine (h₃ > h₂ > h₁, any ratios), values `phi` in
/// the same order. `None` when two values are equal or the iteration does not settle.
pub fn gci(h: [Real; 3], phi: [Real; 3]) -> Option<Gci> {
    const FS: Real = 1.25;
    let ([h3, h2, h1], [p3, p2, p1]) = (h, phi);
    let (r21, r32) = (h2 / h1, h3 / h2);
    let (e21, e32) = (p2 - p1, p3 - p2);
    if e21 == 0.0 || e32 == 0.0 {
        return None;
    }
    let s = (e32 / e21).signum();
    let mut p = ((e32 / e21).abs().ln() / r21.ln()).abs();
    let mut settled = false;
    for _ in 0..500 {
        let q = ((r21.powf(p) - s) / (r32.powf(p) - s)).ln();
        let next = ((e32 / e21).abs().ln() + q).abs() / r21.ln();
        if !next.is_finite() {
            return None;
        }
        if (next - p).abs() < 1e-12 {
            p = next;
            settled = true;
            break;
        }
        p = next;
    }
    if !settled || p <= 0.0 {
        return None;
    }
    let extrapolated = (r21.powf(p) * p1 - p2) / (r21.powf(p) - 1.0);
    let gci21 = FS * (e21 / p1).abs() / (r21.powf(p) - 1.0);
    let gci32 = FS * (e32 / p2).abs() / (r32.powf(p) - 1.0);
    Some(Gci {
        order: p,
        extrapolated,
        gci: gci21,
        asymptotic_ratio: gci32 / (r21.powf(p) * gci21),
        oscillatory: s < 0.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_level_extrapolation_at_the_true_order_is_exact() {
        let law = |h: Real| 0.4 + 0.9 * h * h;
        let (h1, h2) = (1.0 / 5.0, 1.0 / 8.0);
        let x = richardson_at_order([h1, h2], [law(h1), law(h2)], 2.0);
        assert!((x - 0.4).abs() < 1e-15, "{x}");
        // At a wrong order it moves toward (p too large) or past (too small) the finer value.
        let x1 = richardson_at_order([h1, h2], [law(h1), law(h2)], 1.0);
        assert!(x1 < 0.4 && x1 < law(h2));
    }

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
    #[test]
    fn gci_recovers_order_and_limit_of_an_exact_power_law() {
        // φ = 0.3 + 0.8 h^1.5 on h = 1/5, 1/6, 1/8 (the ladders' radii): p and φ_ext exact.
        let h = [1.0 / 5.0, 1.0 / 6.0, 1.0 / 8.0];
        let phi = h.map(|x: Real| 0.3 + 0.8 * x.powf(1.5));
        let g = gci(h, phi).unwrap();
        assert!((g.order - 1.5).abs() < 1e-9, "{g:?}");
        assert!((g.extrapolated - 0.3).abs() < 1e-12, "{g:?}");
        assert!(!g.oscillatory);
        // The fine-grid error is inside the index (F_s = 1.25 > 1).
        assert!((phi[2] - 0.3).abs() / phi[2] < g.gci);
        // GCI₃₂ / (r₂₁^p GCI₂₁) = φ₁/φ₂ for an exact power law.
        assert!((g.asymptotic_ratio - phi[2] / phi[1]).abs() < 1e-9);
        // Oscillating values are flagged.
        assert!(gci(h, [0.30, 0.31, 0.305]).is_none_or(|g| g.oscillatory));
    }
}
