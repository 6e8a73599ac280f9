//! Constitutive laws of the membrane (paper §2.4, eqs. 2.11–2.15), evaluated per element on
//! the 2×2 deformation gradient `F` of the common plane.
//!
//! Neo-Hookean elasticity with g₀ = E_s/3: the paper's `E_s` is three times the small-strain
//! surface shear modulus (E_s = 3G_s, as Ramanujan & Pozrikidis 1998), so the strain energy
//! per reference area is `W = (g₀/2)(tr G + J⁻² − 3)`, `G = FᵀF`, `J = det F`, and
//! uniaxial and equibiaxial tensions are T₁ = (E_s/3)(λ³ − 1)/λ^{3/2}, T = (E_s/3)(1 − λ⁻⁶).
//!
//! Standard linear solid: a Maxwell element with g₁(t) = (2/3)E_m e^{−t/τ₁} in parallel.
//! **τ₁ = μ_s/E_m.** The paper prints τ₁ = E_m/μ_s, which is not a time (E_m is a modulus
//! per length, μ_s a viscosity times length); the Kelvin–Voigt verification case confirms the
//! reading implemented here (with E_m τ₁ fixed the SLS stress approaches Kelvin–Voigt as 1/G).
//! With G₁ = E_m/3 the first Piola tension of eqs. 2.11–2.12 is
//!
//! `P = g₀(F − J⁻²F⁻ᵀ) + G₁(F I_G − I_J F⁻ᵀ)`,
//!
//! where `I_G` and `I_J` are the history integrals (2.13) of `G` and of `J⁻²`, advanced by the
//! exact recurrence (2.15) for a history that is linear within each step.
//!
//! Kelvin–Voigt is the limit G₁ → ∞ with G₁τ₁ = μ_s/3 fixed: `P = g₀(F − J⁻²F⁻ᵀ) +
//! (μ_s/3)(F Ġ − (J⁻²)˙ F⁻ᵀ)`, with rates from the last step. Note that `μ_s` carries the same
//! factor of three as `E_s`: the small-strain viscous shear tension is (μ_s/3)γ̇.

use crate::Real;
use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};

use super::MembraneError;

/// The constitutive law, chosen once per membrane. Moduli are per unit length (lattice units
/// of force/length), `mu_s` is a surface viscosity (force·time/length).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Law {
    /// Purely elastic: no history is kept or computed.
    NeoHookean {
        /// Elastic modulus E_s (force/length).
        e_s: Real,
    },
    /// Neo-Hookean spring in parallel with a Maxwell element (modulus `e_m`, viscosity `mu_s`,
    /// relaxation time τ₁ = mu_s / e_m).
    StandardLinearSolid {
        /// Modulus E_s of the parallel spring (force/length).
        e_s: Real,
        /// Modulus E_m of the Maxwell element's spring (force/length).
        e_m: Real,
        /// Surface viscosity μ_s of the Maxwell element's dashpot (force·time/length).
        mu_s: Real,
    },
    /// Neo-Hookean spring in parallel with a dashpot of surface viscosity `mu_s`.
    KelvinVoigt {
        /// Modulus E_s of the spring (force/length).
        e_s: Real,
        /// Surface viscosity μ_s of the dashpot (force·time/length).
        mu_s: Real,
    },
}

impl Law {
    /// Every modulus and viscosity must be positive and finite.
    pub fn validate(&self) -> Result<(), MembraneError> {
        let check = |name: &'static str, v: Real| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(MembraneError::BadParameter { name, value: v })
            }
        };
        match *self {
            Law::NeoHookean { e_s } => check("E_s", e_s),
            Law::StandardLinearSolid { e_s, e_m, mu_s } => {
                check("E_s", e_s)?;
                check("E_m", e_m)?;
                check("mu_s", mu_s)
            }
            Law::KelvinVoigt { e_s, mu_s } => {
                check("E_s", e_s)?;
                check("mu_s", mu_s)
            }
        }
    }

    /// g₀ = E_s/3.
    pub fn g0(&self) -> Real {
        match *self {
            Law::NeoHookean { e_s }
            | Law::StandardLinearSolid { e_s, .. }
            | Law::KelvinVoigt { e_s, .. } => e_s / 3.0,
        }
    }

    /// τ₁ = μ_s/E_m for the SLS (see the module docs for the paper's misprint).
    pub fn tau1(&self) -> Option<Real> {
        match *self {
            Law::StandardLinearSolid { e_m, mu_s, .. } => Some(mu_s / e_m),
            _ => None,
        }
    }

    pub(crate) fn has_history(&self) -> bool {
        !matches!(self, Law::NeoHookean { .. })
    }
}

/// Per-element memory of a viscoelastic law, in the element's reference frame (G is
/// invariant to the deformed triangle's rotation, so the frame is fixed). Symmetric 2×2
/// tensors are stored as `[xx, xy, yy]`.
#[allow(non_snake_case)]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ElementHistory {
    /// SLS: `I_G` of eq. 2.13. Kelvin–Voigt: the rate Ġ of the last step.
    pub I_G: [Real; 3],
    /// SLS: the same integral of J⁻² (eq. 2.12). Kelvin–Voigt: its rate.
    pub I_J: Real,
    /// G and J⁻² at the last committed step, for the increments of eq. 2.15.
    pub G_prev: [Real; 3],
    pub(crate) Jm2_prev: Real,
}

impl Default for ElementHistory {
    /// The undeformed, relaxed state.
    fn default() -> Self {
        ElementHistory {
            I_G: [0.0; 3],
            I_J: 0.0,
            G_prev: [1.0, 0.0, 1.0],
            Jm2_prev: 1.0,
        }
    }
}

/// The coefficients of recurrence (2.15) for one step, the same for every element:
/// `I_{n+1} = decay · I_n + gain · (X_{n+1} − X_n)`, decay = e^{−dt/τ₁},
/// gain = τ₁(1 − e^{−dt/τ₁})/dt. dt = 0 is the limit of an instantaneous jump (gain = 1).
#[derive(Clone, Copy, Debug)]
pub struct Recurrence {
    pub(crate) decay: Real,
    pub(crate) gain: Real,
}

impl Recurrence {
    /// The coefficients for time step `dt` and relaxation time `tau1` (lattice units both).
    pub fn new(dt: Real, tau1: Real) -> Recurrence {
        if dt == 0.0 {
            return Recurrence {
                decay: 1.0,
                gain: 1.0,
            };
        }
        let x = dt / tau1;
        // expm1 keeps the gain accurate when dt ≪ τ₁.
        Recurrence {
            decay: (-x).exp(),
            gain: -(-x).exp_m1() / x,
        }
    }

    /// Eq. 2.15 for one scalar history integral.
    #[inline]
    pub fn step(&self, integral: Real, increment: Real) -> Real {
        let i = self.decay * integral + self.gain * increment;
        // A memory that has decayed below any physical scale is flushed to zero before it
        // turns subnormal: a membrane held still for thousands of τ₁ would otherwise run an
        // order of magnitude slower on subnormal arithmetic.
        if i.abs() < 1e-200 {
            0.0
        } else {
            i
        }
    }
}

/// The per-step state of a law: the recurrence coefficients or the inverse step.
#[allow(non_snake_case)]
#[derive(Clone, Copy, Debug)]
pub(crate) enum StepCoefficients {
    Elastic,
    Sls { rec: Recurrence, G1: Real },
    Kv { inv_dt: Real, eta: Real },
}

impl StepCoefficients {
    #[allow(non_snake_case)]
    pub(crate) fn new(law: &Law, dt: Real) -> Result<StepCoefficients, MembraneError> {
        if !(dt >= 0.0 && dt.is_finite()) {
            return Err(MembraneError::BadParameter {
                name: "dt",
                value: dt,
            });
        }
        Ok(match *law {
            Law::NeoHookean { .. } => StepCoefficients::Elastic,
            Law::StandardLinearSolid { e_m, mu_s, .. } => StepCoefficients::Sls {
                rec: Recurrence::new(dt, mu_s / e_m),
                G1: e_m / 3.0,
            },
            Law::KelvinVoigt { mu_s, .. } => {
                if dt == 0.0 {
                    return Err(MembraneError::BadParameter {
                        name: "dt (Kelvin-Voigt needs dt > 0)",
                        value: dt,
                    });
                }
                StepCoefficients::Kv {
                    inv_dt: 1.0 / dt,
                    eta: mu_s / 3.0,
                }
            }
        })
    }
}

/// First Piola tension `P = ∂W/∂F` (+ viscous part) for one element, and the element's
/// history after this step. `F_invT` is F⁻ᵀ, `J` = det F > 0.
#[allow(non_snake_case)]
#[inline]
pub(crate) fn piola(
    g0: Real,
    coeffs: &StepCoefficients,
    F: &Matrix2<Real>,
    J: Real,
    F_invT: &Matrix2<Real>,
    hist: Option<&ElementHistory>,
) -> (Matrix2<Real>, Option<ElementHistory>) {
    let Jm2 = 1.0 / (J * J);
    let elastic = g0 * (F - Jm2 * F_invT);
    match (coeffs, hist) {
        (StepCoefficients::Elastic, _) | (_, None) => (elastic, None),
        (StepCoefficients::Sls { rec, G1 }, Some(h)) => {
            let G = F.transpose() * F;
            let g = [G[(0, 0)], G[(0, 1)], G[(1, 1)]];
            let mut n = *h;
            for c in 0..3 {
                n.I_G[c] = rec.step(h.I_G[c], g[c] - h.G_prev[c]);
            }
            n.I_J = rec.step(h.I_J, Jm2 - h.Jm2_prev);
            n.G_prev = g;
            n.Jm2_prev = Jm2;
            let IG = Matrix2::new(n.I_G[0], n.I_G[1], n.I_G[1], n.I_G[2]);
            (elastic + *G1 * (F * IG - n.I_J * F_invT), Some(n))
        }
        (StepCoefficients::Kv { inv_dt, eta }, Some(h)) => {
            let G = F.transpose() * F;
            let g = [G[(0, 0)], G[(0, 1)], G[(1, 1)]];
            let mut n = *h;
            for c in 0..3 {
                n.I_G[c] = (g[c] - h.G_prev[c]) * inv_dt;
            }
            n.I_J = (Jm2 - h.Jm2_prev) * inv_dt;
            n.G_prev = g;
            n.Jm2_prev = Jm2;
            let Gdot = Matrix2::new(n.I_G[0], n.I_G[1], n.I_G[1], n.I_G[2]);
            (elastic + *eta * (F * Gdot - n.I_J * F_invT), Some(n))
        }
    }
}

/// Neo-Hookean strain energy per reference area, `(g₀/2)(tr G + J⁻² − 3)`.
#[allow(non_snake_case)]
pub(crate) fn strain_energy(g0: Real, F: &Matrix2<Real>, J: Real) -> Real {
    0.5 * g0 * (F.norm_squared() + 1.0 / (J * J) - 3.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recurrence_small_dt_limit() {
        let r = Recurrence::new(1e-12, 1.0);
        assert!((r.gain - 1.0).abs() < 1e-12 && (r.decay - 1.0).abs() < 1e-11);
        let r0 = Recurrence::new(0.0, 1.0);
        assert_eq!(r0.step(2.0, 0.5), 2.5);
    }

    #[test]
    fn non_positive_modulus_names_the_parameter() {
        let e = Law::StandardLinearSolid {
            e_s: 1.0,
            e_m: 0.0,
            mu_s: 1.0,
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("E_m"), "{e}");
        let e = Law::NeoHookean { e_s: -1.0 }.validate().unwrap_err();
        assert!(e.to_string().contains("E_s"), "{e}");
        let e = Law::KelvinVoigt {
            e_s: 1.0,
            mu_s: Real::NAN,
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("mu_s"), "{e}");
    }
}
