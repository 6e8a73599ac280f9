//! The D3Q19 velocity set and d'Humières' orthogonal moment basis (d'Humières et al. 2002,
//! Phil. Trans. R. Soc. A 360:437), the matrix **M** of the paper's eq. 2.1.
//!
//! Velocity order: rest; the six axis links ±x, ±y, ±z; then the twelve face diagonals
//! xy (++, −+, +−, −−), xz (++, −+, +−, −−), yz (++, −+, +−, −−).
//! Moment order: ρ, e, ε, j_x, q_x, j_y, q_y, j_z, q_z, 3p_xx, 3π_xx, p_ww, π_ww, p_xy, p_yz,
//! p_xz, m_x, m_y, m_z.

use crate::Real;

/// Number of discrete velocities.
pub(crate) const Q: usize = 19;

/// Discrete velocities c_i.
pub const C: [[i32; 3]; Q] = [
    [0, 0, 0],
    [1, 0, 0],
    [-1, 0, 0],
    [0, 1, 0],
    [0, -1, 0],
    [0, 0, 1],
    [0, 0, -1],
    [1, 1, 0],
    [-1, 1, 0],
    [1, -1, 0],
    [-1, -1, 0],
    [1, 0, 1],
    [-1, 0, 1],
    [1, 0, -1],
    [-1, 0, -1],
    [0, 1, 1],
    [0, -1, 1],
    [0, 1, -1],
    [0, -1, -1],
];

/// Lattice weights w_i (c_s² = 1/3).
pub const W: [Real; Q] = [
    1.0 / 3.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
];

/// Index of the opposite velocity: c_OPP[i] = −c_i.
pub(crate) const OPP: [usize; Q] = [
    0, 2, 1, 4, 3, 6, 5, 10, 9, 8, 7, 14, 13, 12, 11, 18, 17, 16, 15,
];

/// Lattice speed of sound squared.
#[cfg(test)]
pub(crate) const CS2: Real = 1.0 / 3.0;

#[cfg(test)]
const fn row(k: usize, c: [i32; 3]) -> i32 {
    let [x, y, z] = c;
    let c2 = x * x + y * y + z * z;
    match k {
        0 => 1,
        1 => 19 * c2 - 30,
        2 => (21 * c2 * c2 - 53 * c2 + 24) / 2,
        3 => x,
        4 => (5 * c2 - 9) * x,
        5 => y,
        6 => (5 * c2 - 9) * y,
        7 => z,
        8 => (5 * c2 - 9) * z,
        9 => 3 * x * x - c2,
        10 => (3 * c2 - 5) * (3 * x * x - c2),
        11 => y * y - z * z,
        12 => (3 * c2 - 5) * (y * y - z * z),
        13 => x * y,
        14 => y * z,
        15 => x * z,
        16 => (y * y - z * z) * x,
        17 => (z * z - x * x) * y,
        _ => (x * x - y * y) * z,
    }
}

#[cfg(test)]
const fn build_m() -> [[i32; Q]; Q] {
    let mut m = [[0; Q]; Q];
    let mut k = 0;
    while k < Q {
        let mut i = 0;
        while i < Q {
            m[k][i] = row(k, C[i]);
            i += 1;
        }
        k += 1;
    }
    m
}

/// The moment matrix **M** (integer entries): m_k = Σ_i M[k][i] f_i.
#[cfg(test)]
pub(crate) const M: [[i32; Q]; Q] = build_m();

#[cfg(test)]
const fn build_norms() -> [i32; Q] {
    let mut n = [0; Q];
    let mut k = 0;
    while k < Q {
        let mut i = 0;
        while i < Q {
            n[k] += M[k][i] * M[k][i];
            i += 1;
        }
        k += 1;
    }
    n
}

/// Squared row norms of **M**; since the rows are orthogonal, M⁻¹ = Mᵀ diag(1/NORM2).
#[cfg(test)]
pub(crate) const NORM2: [i32; Q] = build_norms();

/// M⁻¹ as floating point: M_INV[i][k] = M[k][i] / NORM2[k].
#[cfg(test)]
pub(crate) fn m_inv() -> [[Real; Q]; Q] {
    let mut out = [[0.0; Q]; Q];
    for i in 0..Q {
        for k in 0..Q {
            out[i][k] = M[k][i] as Real / NORM2[k] as Real;
        }
    }
    out
}

/// Moment-space weights that make the MRT equilibria those of the BGK equilibrium
/// (d'Humières 2002): ε_eq = w_ε ρ + w_εj j²/ρ, π_eq = w_xx p_eq.
pub(crate) const W_EPS: Real = 3.0;
pub(crate) const W_EPSJ: Real = -11.0 / 2.0;
pub(crate) const W_XX: Real = -0.5;

/// Equilibrium moments for density ρ and momentum j (compressible form, j²/ρ), the BGK
/// equilibrium f_eq = w ρ (1 + 3 c·u + 9/2 (c·u)² − 3/2 u²) mapped by **M**.
#[cfg(test)]
#[allow(non_snake_case)]
pub(crate) fn equilibrium_moments(rho: Real, j: [Real; 3]) -> [Real; Q] {
    let [jx, jy, jz] = j;
    let inv = 1.0 / rho;
    let jj = (jx * jx + jy * jy + jz * jz) * inv;
    let pxx = (3.0 * jx * jx - (jx * jx + jy * jy + jz * jz)) * inv;
    let pww = (jy * jy - jz * jz) * inv;
    [
        rho,
        -11.0 * rho + 19.0 * jj,
        W_EPS * rho + W_EPSJ * jj,
        jx,
        -2.0 / 3.0 * jx,
        jy,
        -2.0 / 3.0 * jy,
        jz,
        -2.0 / 3.0 * jz,
        pxx,
        W_XX * pxx,
        pww,
        W_XX * pww,
        jx * jy * inv,
        jy * jz * inv,
        jx * jz * inv,
        0.0,
        0.0,
        0.0,
    ]
}

/// BGK equilibrium populations f_eq(ρ, u).
pub(crate) fn equilibrium(rho: Real, u: [Real; 3]) -> [Real; Q] {
    let uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
    let mut f = [0.0; Q];
    for i in 0..Q {
        let cu = C[i][0] as Real * u[0] + C[i][1] as Real * u[1] + C[i][2] as Real * u[2];
        f[i] = W[i] * rho * (1.0 + 3.0 * cu + 4.5 * cu * cu - 1.5 * uu);
    }
    f
}

/// m = M f with the full matrix (the reference against which the fast kernel is tested).
#[cfg(test)]
pub(crate) fn moments_naive(f: &[Real; Q]) -> [Real; Q] {
    let mut m = [0.0; Q];
    for k in 0..Q {
        for i in 0..Q {
            m[k] += M[k][i] as Real * f[i];
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_orthogonal_with_the_published_norms() {
        let published = [
            19, 2394, 252, 10, 40, 10, 40, 10, 40, 36, 72, 12, 24, 4, 4, 4, 8, 8, 8,
        ];
        assert_eq!(NORM2, published);
        for a in 0..Q {
            for b in 0..Q {
                if a != b {
                    let dot: i32 = (0..Q).map(|i| M[a][i] * M[b][i]).sum();
                    assert_eq!(dot, 0, "rows {a} and {b}");
                }
            }
        }
    }

    #[test]
    fn m_times_m_inverse_is_identity() {
        let mi = m_inv();
        for a in 0..Q {
            for b in 0..Q {
                let s: Real = (0..Q).map(|k| M[a][k] as Real * mi[k][b]).sum();
                let e = if a == b { 1.0 } else { 0.0 };
                assert!((s - e).abs() < 1e-14, "({a},{b}) = {s}");
            }
        }
    }

    #[test]
    fn opposite_and_weights() {
        for i in 0..Q {
            for d in 0..3 {
                assert_eq!(C[OPP[i]][d], -C[i][d]);
            }
        }
        assert!((W.iter().sum::<Real>() - 1.0).abs() < 1e-15);
        // Second moment isotropy: Σ w c_a c_b = c_s² δ_ab.
        for a in 0..3 {
            for b in 0..3 {
                let s: Real = (0..Q).map(|i| W[i] * (C[i][a] * C[i][b]) as Real).sum();
                let e = if a == b { CS2 } else { 0.0 };
                assert!((s - e).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn equilibrium_moments_are_those_of_the_bgk_equilibrium() {
        let rho = 1.03;
        let u = [0.03, -0.02, 0.045];
        let feq = equilibrium(rho, u);
        let m = moments_naive(&feq);
        let meq = equilibrium_moments(rho, [rho * u[0], rho * u[1], rho * u[2]]);
        // Conserved moments exactly; the rest agree up to the O(u³) terms that the
        // second-order BGK polynomial drops from the D3Q19 third-order moments: the
        // energy-square ε and the π moments take w_εj, w_xx which are exact to O(u²).
        for k in 0..Q {
            assert!(
                (m[k] - meq[k]).abs() < 1e-13,
                "moment {k}: {} vs {}",
                m[k],
                meq[k]
            );
        }
        // conserved: ρ and j
        assert!((m[0] - rho).abs() < 1e-15);
        for (d, k) in [3usize, 5, 7].iter().enumerate() {
            assert!((m[*k] - rho * u[d]).abs() < 1e-15);
        }
    }
}
