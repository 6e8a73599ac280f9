//! Exact solutions of the Navier–Stokes equations that the lattice cases are held to
//! (lattice units: h = dt = 1, walls at y = 0 and y = H = ny, node j at y = j + ½).

use super::mrt::Rates;
use crate::Real;

/// Node j's distance from the bottom wall with halfway bounce-back.
pub fn node_y(j: usize) -> Real {
    j as Real + 0.5
}

/// Simple shear between walls moving at ∓kH/2 (paper eq. 3.1): u_x = k (y − H/2).
pub fn couette(y: Real, k: Real, h: Real) -> Real {
    k * (y - 0.5 * h)
}

/// Plane Poiseuille flow under body force density g between resting walls, plus the constant
/// slip `c` of the scheme: u_x = g y (H − y)/(2ν) + c g/ν.
pub fn poiseuille(y: Real, g: Real, nu: Real, h: Real, c: Real) -> Real {
    g * y * (h - y) / (2.0 * nu) + c * g / nu
}

/// The slip constant C of halfway bounce-back Poiseuille flow stated in the issue for each
/// forcing scheme: C = −1/8 + Λ_q/a + Λ_m/2 with a = 10 (Lallemand–Luo) or 6 (Guo), where
/// Λ_q = (1/s_ν − ½)(1/s_q − ½), Λ_m = (1/s_ν − ½)(1/s_m − ½). The Poiseuille case measures C
/// and compares; see its report for what it finds.
pub fn poiseuille_slip_claimed(s_nu: Real, r: &Rates, guo: bool) -> Real {
    let lq = (1.0 / s_nu - 0.5) * (1.0 / r.s_q - 0.5);
    let lm = (1.0 / s_nu - 0.5) * (1.0 / r.s_m - 0.5);
    -0.125 + lq / if guo { 6.0 } else { 10.0 } + lm / 2.0
}

/// Velocity u(y) between walls moving at `u_bottom` and `u_top` for a viscosity profile
/// μ(y) in steady shear: the shear stress σ is uniform, u = u_b + σ ∫₀^y dy'/μ. Integrated with
/// `n` midpoint intervals per unit length (exact for a piecewise-constant μ whose jumps lie
/// on interval edges).
pub fn layered_couette(
    y: Real,
    h: Real,
    u_bottom: Real,
    u_top: Real,
    mu: impl Fn(Real) -> Real,
    n: usize,
) -> Real {
    let integral = |a: Real, b: Real| {
        let m = ((b - a) * n as Real).ceil().max(1.0) as usize;
        let dy = (b - a) / m as Real;
        (0..m)
            .map(|k| dy / mu(a + (k as Real + 0.5) * dy))
            .sum::<Real>()
    };
    let total = integral(0.0, h);
    u_bottom + (u_top - u_bottom) * integral(0.0, y) / total
}
