//! The hydrodynamic radius of an immersed-boundary sphere: the discrete delta function makes a
//! marker sphere of radius a move as a rigid sphere of radius a + δ (Krüger, Varnik & Raabe
//! 2011). δ is measured, with no capsule answer, by `capsule report hydrodynamic_radius`
//! (`reports/hydrodynamic_radius/`: a uniformly loaded marker shell in periodic boxes, the
//! Hasimoto / Sangani & Acrivos array drag, the isolated sphere extrapolated from two boxes;
//! τ = 1.5). Over a = 4 … 16 it is a length, not a fraction of a (the slope of a_h against a
//! is 1 within the table's scatter), so one number per kernel is kept here: the mean of the
//! table's extrapolated δ, with the spread over radii as its uncertainty.

use crate::Real;

/// δ = a_h − a of a kernel, by its scene name (`cosine`, `peskin4`, `roma3`), in lattice units.
pub fn radius_offset(kernel: &str) -> Option<Real> {
    match kernel {
        "cosine" => Some(COSINE_OFFSET),
        "peskin4" => Some(PESKIN4_OFFSET),
        "roma3" => Some(ROMA3_OFFSET),
        _ => None,
    }
}

/// Cosine kernel (eq. 2.5): the table's δ at a = 4, 6, 8, 12, 16 is 0.512, 0.4925, 0.4825,
/// 0.4871, 0.4867 (mean 0.492, spread ±0.015).
pub(crate) const COSINE_OFFSET: Real = 0.492;
/// Peskin's 4-point kernel: 0.510, 0.491, 0.4816, 0.4865 at a = 4, 6, 8, 12 (mean 0.492).
pub(crate) const PESKIN4_OFFSET: Real = 0.492;
/// Roma, Peskin & Berger's 3-point kernel: 0.3993, 0.3882, 0.3823 at a = 4, 6, 8 (mean 0.390,
/// spread ±0.009): the narrower kernel's sphere is hydrodynamically larger by less.
pub(crate) const ROMA3_OFFSET: Real = 0.390;

/// The marker radius whose hydrodynamic radius is `a` under `correction` (`none`:
/// the paper's, the markers at a; `hydrodynamic`: at a − δ(kernel)).
pub fn membrane_radius(a: Real, kernel: &str, correction: &str) -> Option<Real> {
    match correction {
        "none" => Some(a),
        "hydrodynamic" => radius_offset(kernel).map(|d| a - d),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_kernel_has_its_own_offset_and_unknown_names_are_refused() {
        // The measured offsets (reports/hydrodynamic_radius/): the 3-point kernel's sphere is
        // hydrodynamically larger by less than the 4-point kernels'.
        assert_eq!(
            membrane_radius(8.0, "cosine", "hydrodynamic"),
            Some(8.0 - 0.492)
        );
        assert_eq!(
            membrane_radius(8.0, "roma3", "hydrodynamic"),
            Some(8.0 - 0.390)
        );
        assert_eq!(membrane_radius(8.0, "roma3", "none"), Some(8.0));
        assert_eq!(membrane_radius(8.0, "hat2", "hydrodynamic"), None);
        assert_eq!(membrane_radius(8.0, "cosine", "stresslet"), None);
    }
}
