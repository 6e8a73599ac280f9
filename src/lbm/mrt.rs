//! The multiple-relaxation-time collision of one cell (paper eq. 2.1) with the body force added
//! in moment space (eqs. 2.2–2.3), as a pure function on a 19-array.
//!
//! The passes that run it over the lattice are in [`super::stream_collide`]; here is only the
//! physics of one cell. The kernel is generic over a [`Lane`] so the same code collides one cell (`Real`)
//! or a row segment of cells at once.

use super::d3q19::{Q, W_EPS, W_EPSJ, W_XX};
use super::lanes::Lane;
use crate::Real;
use serde::{Deserialize, Serialize};

/// Relaxation rates of the non-viscous moments (d'Humières et al. 2002; the paper's values are
/// [`Rates::PAPER`]). The viscous rate s_ν = 1/τ of p_xx, p_ww, p_xy, p_yz, p_xz is per cell.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rates {
    /// energy e (sets the bulk viscosity)
    pub s_e: Real,
    /// energy square ε
    pub(crate) s_eps: Real,
    /// energy flux q
    pub(crate) s_q: Real,
    /// the fourth-order π moments
    pub(crate) s_pi: Real,
    /// the third-order m moments
    pub(crate) s_m: Real,
    /// When set, [Λ_q, Λ_m]: s_q and s_m are chosen per cell so that the products
    /// Λ_q = (1/s_ν − ½)(1/s_q − ½) and Λ_m = (1/s_ν − ½)(1/s_m − ½) keep these values at the
    /// cell's own s_ν (a departure from the paper, which fixes s_q and s_m: see
    /// [`Rates::following`]). `None` (default) is the paper's fixed rates.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) follow: Option<[Real; 2]>,
}

impl Rates {
    /// s_e = 1.19, s_ε = 1.4, s_q = 1.2, s_π = 1.4, s_m = 1.98 (paper §2.1).
    pub const PAPER: Rates = Rates {
        s_e: 1.19,
        s_eps: 1.4,
        s_q: 1.2,
        s_pi: 1.4,
        s_m: 1.98,
        follow: None,
    };

    /// These rates with s_q and s_m following the local viscous rate: Λ_q and Λ_m are fixed at
    /// their values for relaxation time `tau` (the outer fluid's), so a cell at `tau` collides
    /// with exactly these s_q, s_m and a cell of the viscosity field (eqs. 2.9–2.10) with the
    /// same Λ. With fixed s_q, s_m a cell at τ_in = V(τ − ½) + ½ has Λ V times the outer one
    /// (fivefold at V = 5); the Λ combinations set the scheme's viscosity-dependent errors
    /// (the slip of bounce-back, `analytic::poiseuille_slip_claimed`; Ginzburg's TRT analysis).
    pub fn following(self, tau: Real) -> Rates {
        let t = tau - 0.5;
        Rates {
            follow: Some([t * (1.0 / self.s_q - 0.5), t * (1.0 / self.s_m - 0.5)]),
            ..self
        }
    }

    /// The rates that make MRT collapse to BGK with relaxation rate `s` (all equal).
    #[cfg(test)]
    pub(crate) fn bgk(s: Real) -> Rates {
        Rates {
            s_e: s,
            s_eps: s,
            s_q: s,
            s_pi: s,
            s_m: s,
            follow: None,
        }
    }
}

/// s_q and s_m of a cell with viscous rate `s_nu`: the fixed ones, or, with `follow` in a
/// cell of the viscosity field (`field`), the rates that hold Λ = (1/s_ν − ½)(1/s − ½), i.e.
/// s = 1/(Λ/(1/s_ν − ½) + ½). Without a field every cell is at the outer τ, where following
/// rates equal the fixed ones, so the fixed ones are used (same bits as the paper's scheme).
#[inline(always)]
pub(crate) fn ghost_rates<T: Lane>(r: &Rates, s_nu: T, field: bool) -> [T; 2] {
    match r.follow {
        Some([lq, lm]) if field => {
            let half = T::splat(0.5);
            let inv = (s_nu.recip() - half).recip();
            [
                (T::splat(lq) * inv + half).recip(),
                (T::splat(lm) * inv + half).recip(),
            ]
        }
        _ => [T::splat(r.s_q), T::splat(r.s_m)],
    }
}

/// How the body force enters the collision.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Forcing {
    /// The paper's scheme (Lallemand & Luo): j' = j + F/2 enters the equilibria (eq. 2.2),
    /// j'' = j' + F/2 is the post-collision momentum (eq. 2.3); the other moments see the force
    /// only through their equilibria.
    #[default]
    LallemandLuo,
    /// Guo, Zheng & Shi (2002) in moment space: the same j', plus the source (I − S/2) M S_i
    /// with S_i = w_i [3(c_i − u) + 9 (c_i·u) c_i]·F.
    Guo,
}

/// Kinematic viscosity ν = (1/s_ν − 1/2)/3 of a viscous relaxation rate (lattice units).
pub fn viscosity_of_rate(s_nu: Real) -> Real {
    (1.0 / s_nu - 0.5) / 3.0
}

/// Viscous relaxation rate s_ν = 1/τ, τ = 3ν + 1/2, of a kinematic viscosity.
pub fn rate_of_viscosity(nu: Real) -> Real {
    1.0 / (3.0 * nu + 0.5)
}

/// Density and momentum j = Σ c_i f_i of one cell (no force correction).
#[inline(always)]
pub(crate) fn density_momentum<T: Lane>(f: &[T; Q]) -> (T, [T; 3]) {
    let rho = f[0]
        + f[1]
        + f[2]
        + f[3]
        + f[4]
        + f[5]
        + f[6]
        + f[7]
        + f[8]
        + f[9]
        + f[10]
        + f[11]
        + f[12]
        + f[13]
        + f[14]
        + f[15]
        + f[16]
        + f[17]
        + f[18];
    let jx = (f[1] - f[2]) + (f[7] - f[8] + f[9] - f[10]) + (f[11] - f[12] + f[13] - f[14]);
    let jy = (f[3] - f[4]) + (f[7] + f[8] - f[9] - f[10]) + (f[15] - f[16] + f[17] - f[18]);
    let jz = (f[5] - f[6]) + (f[11] + f[12] - f[13] - f[14]) + (f[15] + f[16] - f[17] - f[18]);
    (rho, [jx, jy, jz])
}

/// Collides one cell (or one lane of cells) in place: eq. 2.1 with the force of eqs. 2.2–2.3
/// (`GUO = false`) or Guo's source (`GUO = true`). `s_nu` is the viscous rate of this cell.
///
/// Moments are formed from the sparse rows of **M** and the increments mapped back with
/// M⁻¹ = Mᵀ diag(1/‖row‖²); `collide_naive` does the same with the full matrices and a test
/// holds the two together.
///
/// With `dev` the 19 values are the deviations g_i = f_i − w_i from the rest equilibrium
/// (ρ₀ = 1) and so is the result. The collision is the same map: the rest state is an
/// equilibrium, so its moments cancel from every m − m_eq except where m_eq is not linear in
/// the density, which is only through 1/ρ, taken as 1/(1 + Σg). No population is ever added
/// to its w_i, so an f32 kernel keeps its digits for what varies at low Mach (only the 1/ρ of
/// the quadratic terms sees ρ rounded at 1). `dev` is a constant of each caller (the
/// kernel's), so the branch folds.
#[inline(always)]
#[allow(non_snake_case)]
pub(crate) fn collide<T: Lane, const GUO: bool>(
    f: &mut [T; Q],
    force: [T; 3],
    s_nu: T,
    [s_q, s_m]: [T; 2],
    r: &Rates,
    dev: bool,
) {
    let s = T::splat;
    // Partial sums shared by several moments.
    let sx = f[1] + f[2];
    let sy = f[3] + f[4];
    let sz = f[5] + f[6];
    let axis = sx + sy + sz;
    let dxy = f[7] + f[8] + f[9] + f[10];
    let dxz = f[11] + f[12] + f[13] + f[14];
    let dyz = f[15] + f[16] + f[17] + f[18];
    let diag = dxy + dxz + dyz;
    let rho = f[0] + axis + diag;

    // Odd moments: j and q share the diagonal parts; m takes their differences.
    let ax = f[1] - f[2];
    let ay = f[3] - f[4];
    let az = f[5] - f[6];
    let xy_x = f[7] - f[8] + f[9] - f[10];
    let xz_x = f[11] - f[12] + f[13] - f[14];
    let xy_y = f[7] + f[8] - f[9] - f[10];
    let yz_y = f[15] - f[16] + f[17] - f[18];
    let xz_z = f[11] + f[12] - f[13] - f[14];
    let yz_z = f[15] + f[16] - f[17] - f[18];
    let jx = ax + (xy_x + xz_x);
    let jy = ay + (xy_y + yz_y);
    let jz = az + (xz_z + yz_z);
    let qx = s(-4.0) * ax + (xy_x + xz_x);
    let qy = s(-4.0) * ay + (xy_y + yz_y);
    let qz = s(-4.0) * az + (xz_z + yz_z);
    let mx = xy_x - xz_x;
    let my = yz_y - xy_y;
    let mz = xz_z - yz_z;

    // Even moments.
    let e = s(-30.0) * f[0] + s(-11.0) * axis + s(8.0) * diag;
    let eps = s(12.0) * f[0] + s(-4.0) * axis + diag;
    let syz = sy + sz;
    let pxx = s(2.0) * sx - syz + (dxy + dxz) - s(2.0) * dyz;
    let pixx = s(-4.0) * sx + s(2.0) * syz + (dxy + dxz) - s(2.0) * dyz;
    let pww = (sy - sz) + (dxy - dxz);
    let piww = s(-2.0) * (sy - sz) + (dxy - dxz);
    let pxy = f[7] - f[8] - f[9] + f[10];
    let pxz = f[11] - f[12] - f[13] + f[14];
    let pyz = f[15] - f[16] - f[17] + f[18];

    // Eq. 2.2: the equilibria use j' = j + F/2.
    let half = s(0.5);
    let [Fx, Fy, Fz] = force;
    let jpx = jx + half * Fx;
    let jpy = jy + half * Fy;
    let jpz = jz + half * Fz;
    // ρ of the 1/ρ terms (the equilibria's linear terms take Σ of what came in: with `dev`
    // that is ρ − 1, against the rest state's own e and ε).
    let inv_rho = if dev {
        (s(1.0) + rho).recip()
    } else {
        rho.recip()
    };
    let jpx2 = jpx * jpx;
    let jpy2 = jpy * jpy;
    let jpz2 = jpz * jpz;
    let jj = (jpx2 + jpy2 + jpz2) * inv_rho;
    let e_eq = s(-11.0) * rho + s(19.0) * jj;
    let eps_eq = s(W_EPS) * rho + s(W_EPSJ) * jj;
    let q2 = s(-2.0 / 3.0);
    let pxx_eq = s(3.0) * jpx2 * inv_rho - jj;
    let pww_eq = (jpy2 - jpz2) * inv_rho;
    let pxy_eq = jpx * jpy * inv_rho;
    let pyz_eq = jpy * jpz * inv_rho;
    let pxz_eq = jpx * jpz * inv_rho;

    let (s_e, s_eps, s_pi) = (s(r.s_e), s(r.s_eps), s(r.s_pi));
    let mut de = -(s_e * (e - e_eq));
    let mut deps = -(s_eps * (eps - eps_eq));
    let mut dqx = -(s_q * (qx - q2 * jpx));
    let mut dqy = -(s_q * (qy - q2 * jpy));
    let mut dqz = -(s_q * (qz - q2 * jpz));
    let mut dpxx = -(s_nu * (pxx - pxx_eq));
    let mut dpixx = -(s_pi * (pixx - s(W_XX) * pxx_eq));
    let mut dpww = -(s_nu * (pww - pww_eq));
    let mut dpiww = -(s_pi * (piww - s(W_XX) * pww_eq));
    let mut dpxy = -(s_nu * (pxy - pxy_eq));
    let mut dpyz = -(s_nu * (pyz - pyz_eq));
    let mut dpxz = -(s_nu * (pxz - pxz_eq));
    if GUO {
        // Guo's source in moment space is ∂m_eq/∂j · F at u = j'/ρ, weighted by (1 − s/2).
        let ux = jpx * inv_rho;
        let uy = jpy * inv_rho;
        let uz = jpz * inv_rho;
        let uF = ux * Fx + uy * Fy + uz * Fz;
        let one = s(1.0);
        de = de + (one - half * s_e) * s(38.0) * uF;
        deps = deps + (one - half * s_eps) * s(-11.0) * uF;
        let kq = (one - half * s_q) * q2;
        dqx = dqx + kq * Fx;
        dqy = dqy + kq * Fy;
        dqz = dqz + kq * Fz;
        let kn = one - half * s_nu;
        let kp = one - half * s_pi;
        let spxx = s(6.0) * ux * Fx - s(2.0) * uF;
        let spww = s(2.0) * (uy * Fy - uz * Fz);
        dpxx = dpxx + kn * spxx;
        dpixx = dpixx + kp * s(W_XX) * spxx;
        dpww = dpww + kn * spww;
        dpiww = dpiww + kp * s(W_XX) * spww;
        dpxy = dpxy + kn * (ux * Fy + uy * Fx);
        dpyz = dpyz + kn * (uy * Fz + uz * Fy);
        dpxz = dpxz + kn * (ux * Fz + uz * Fx);
    }
    // Eq. 2.3: j'' = j' + F/2, so the momentum increment is F.
    let dmx = -(s_m * mx);
    let dmy = -(s_m * my);
    let dmz = -(s_m * mz);

    // Back to populations: f += Mᵀ diag(1/‖row‖²) Δm.
    let de = de * s(1.0 / 2394.0);
    let deps = deps * s(1.0 / 252.0);
    let djx = Fx * s(0.1);
    let djy = Fy * s(0.1);
    let djz = Fz * s(0.1);
    let dqx = dqx * s(1.0 / 40.0);
    let dqy = dqy * s(1.0 / 40.0);
    let dqz = dqz * s(1.0 / 40.0);
    let dpxx = dpxx * s(1.0 / 36.0);
    let dpixx = dpixx * s(1.0 / 72.0);
    let dpww = dpww * s(1.0 / 12.0);
    let dpiww = dpiww * s(1.0 / 24.0);
    let dpxy = dpxy * s(0.25);
    let dpyz = dpyz * s(0.25);
    let dpxz = dpxz * s(0.25);
    let dmx = dmx * s(0.125);
    let dmy = dmy * s(0.125);
    let dmz = dmz * s(0.125);

    f[0] = f[0] + (s(-30.0) * de + s(12.0) * deps);
    // axis links: common part, then the ±x, ±y, ±z odd parts
    let a_c = s(-11.0) * de + s(-4.0) * deps;
    let a_x = a_c + (s(2.0) * dpxx + s(-4.0) * dpixx);
    let a_yz = a_c - dpxx + s(2.0) * dpixx;
    let a_y = a_yz + (dpww + s(-2.0) * dpiww);
    let a_z = a_yz - (dpww + s(-2.0) * dpiww);
    let ox = djx + s(-4.0) * dqx;
    let oy = djy + s(-4.0) * dqy;
    let oz = djz + s(-4.0) * dqz;
    f[1] = f[1] + (a_x + ox);
    f[2] = f[2] + (a_x - ox);
    f[3] = f[3] + (a_y + oy);
    f[4] = f[4] + (a_y - oy);
    f[5] = f[5] + (a_z + oz);
    f[6] = f[6] + (a_z - oz);
    // diagonals
    let d_c = s(8.0) * de + deps;
    let d_xy = d_c + (dpxx + dpixx) + (dpww + dpiww);
    let d_xz = d_c + (dpxx + dpixx) - (dpww + dpiww);
    let d_yz = d_c + s(-2.0) * (dpxx + dpixx);
    let vx = djx + dqx;
    let vy = djy + dqy;
    let vz = djz + dqz;
    // xy plane: (±1, ±1, 0); m_x enters with c_x, m_y with −c_y
    let xp = vx + dmx;
    let yp = vy - dmy;
    f[7] = f[7] + (d_xy + dpxy + (xp + yp));
    f[8] = f[8] + (d_xy - dpxy + (yp - xp));
    f[9] = f[9] + (d_xy - dpxy + (xp - yp));
    f[10] = f[10] + (d_xy + dpxy - (xp + yp));
    // xz plane: (±1, 0, ±1); m_x enters with −c_x, m_z with c_z
    let xq = vx - dmx;
    let zq = vz + dmz;
    f[11] = f[11] + (d_xz + dpxz + (xq + zq));
    f[12] = f[12] + (d_xz - dpxz + (zq - xq));
    f[13] = f[13] + (d_xz - dpxz + (xq - zq));
    f[14] = f[14] + (d_xz + dpxz - (xq + zq));
    // yz plane: (0, ±1, ±1); m_y enters with c_y, m_z with −c_z
    let yr = vy + dmy;
    let zr = vz - dmz;
    f[15] = f[15] + (d_yz + dpyz + (yr + zr));
    f[16] = f[16] + (d_yz - dpyz + (zr - yr));
    f[17] = f[17] + (d_yz - dpyz + (yr - zr));
    f[18] = f[18] + (d_yz + dpyz - (yr + zr));
}

/// The pure per-cell kernel: collides one cell of the viscosity field (following ghost rates
/// apply, [`ghost_rates`]) with the chosen forcing scheme.
#[cfg(test)]
pub(crate) fn collide_cell(
    f: &mut [Real; Q],
    force: [Real; 3],
    s_nu: Real,
    rates: &Rates,
    forcing: Forcing,
) {
    collide_cell_in(f, force, s_nu, true, rates, forcing, false)
}

/// [`collide_cell`] in a lattice with (`field`) or without a viscosity field, in f64 on f, or
/// with `dev` on the deviations f − w in the lane type `T` (f32 for `Precision::F32Math`).
pub(crate) fn collide_cell_in<T: Lane>(
    f: &mut [T; Q],
    force: [T; 3],
    s_nu: T,
    field: bool,
    rates: &Rates,
    forcing: Forcing,
    dev: bool,
) {
    let ghost = ghost_rates(rates, s_nu, field);
    match forcing {
        Forcing::LallemandLuo => collide::<T, false>(f, force, s_nu, ghost, rates, dev),
        Forcing::Guo => collide::<T, true>(f, force, s_nu, ghost, rates, dev),
    }
}

/// The same collision written with the full matrices M and M⁻¹ and, for Guo, the source built
/// in population space: the reference for the fast kernel.
#[cfg(test)]
fn collide_naive(f: &mut [Real; Q], force: [Real; 3], s_nu: Real, r: &Rates, forcing: Forcing) {
    use super::d3q19::{self, C, W};
    let m = d3q19::moments_naive(f);
    let rho = m[0];
    let jp = [
        m[3] + 0.5 * force[0],
        m[5] + 0.5 * force[1],
        m[7] + 0.5 * force[2],
    ];
    let meq = d3q19::equilibrium_moments(rho, jp);
    let [s_q, s_m] = ghost_rates(r, s_nu, true);
    let rates = [
        0.0, r.s_e, r.s_eps, 0.0, s_q, 0.0, s_q, 0.0, s_q, s_nu, r.s_pi, s_nu, r.s_pi, s_nu, s_nu,
        s_nu, s_m, s_m, s_m,
    ];
    let mut src = [0.0; Q];
    if forcing == Forcing::Guo {
        let u = [jp[0] / rho, jp[1] / rho, jp[2] / rho];
        let mut si = [0.0; Q];
        for i in 0..Q {
            let c = [C[i][0] as Real, C[i][1] as Real, C[i][2] as Real];
            let cu = c[0] * u[0] + c[1] * u[1] + c[2] * u[2];
            for d in 0..3 {
                si[i] += W[i] * (3.0 * (c[d] - u[d]) + 9.0 * cu * c[d]) * force[d];
            }
        }
        src = d3q19::moments_naive(&si);
    }
    let mut mstar = [0.0; Q];
    for k in 0..Q {
        mstar[k] = m[k] - rates[k] * (m[k] - meq[k]) + (1.0 - 0.5 * rates[k]) * src[k];
    }
    mstar[0] = rho;
    mstar[3] = m[3] + force[0];
    mstar[5] = m[5] + force[1];
    mstar[7] = m[7] + force[2];
    let mi = d3q19::m_inv();
    for i in 0..Q {
        f[i] = (0..Q).map(|k| mi[i][k] * mstar[k]).sum();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lbm::d3q19::equilibrium;

    fn random_cell(seed: u64) -> [Real; Q] {
        let mut x = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as Real / (1u64 << 53) as Real - 0.5
        };
        let mut f = equilibrium(
            1.0 + 0.1 * next(),
            [0.05 * next(), 0.05 * next(), 0.05 * next()],
        );
        for v in f.iter_mut() {
            *v += 0.002 * next();
        }
        f
    }

    #[test]
    fn fast_kernel_equals_matrix_kernel() {
        for (seed, forcing) in [
            (1, Forcing::LallemandLuo),
            (2, Forcing::Guo),
            (3, Forcing::Guo),
            (4, Forcing::LallemandLuo),
        ] {
            let f0 = random_cell(seed);
            let force = [1e-3, -2e-3, 5e-4];
            let (mut a, mut b) = (f0, f0);
            collide_cell(&mut a, force, 1.0 / 0.8, &Rates::PAPER, forcing);
            collide_naive(&mut b, force, 1.0 / 0.8, &Rates::PAPER, forcing);
            for i in 0..Q {
                assert!(
                    (a[i] - b[i]).abs() < 1e-15,
                    "{forcing:?} f{i}: {} vs {}",
                    a[i],
                    b[i]
                );
            }
        }
    }

    /// The deviation form (`dev`) is the same collision: on g = f − w it gives f* − w, to the
    /// round-off of subtracting w (measured 5.6e-17 in f64, one ulp of f ≈ 1/3; bound four ulp);
    /// in f32 on the f32-rounded g, within f32's rounding at g's size (|g| ≲ 0.02 here, f32 ulp
    /// 1.9e-9; measured 7.5e-10, bound two ulp).
    #[test]
    fn deviation_form_is_the_same_collision() {
        use super::super::d3q19::W;
        let (mut worst64, mut worst32) = (0.0_f64, 0.0_f64);
        for (seed, forcing, field) in [
            (5, Forcing::LallemandLuo, false),
            (6, Forcing::Guo, false),
            (7, Forcing::LallemandLuo, true),
            (8, Forcing::Guo, true),
        ] {
            let f0 = random_cell(seed);
            let force = [1e-3, -2e-3, 5e-4];
            let rates = Rates::PAPER.following(1.0 / 0.8);
            let s = 1.0 / 1.3;
            let mut f = f0;
            collide_cell_in(&mut f, force, s, field, &rates, forcing, false);
            let mut g: [Real; Q] = std::array::from_fn(|i| f0[i] - W[i]);
            collide_cell_in(&mut g, force, s, field, &rates, forcing, true);
            let mut g32: [f32; Q] = std::array::from_fn(|i| (f0[i] - W[i]) as f32);
            let force32 = force.map(|v| v as f32);
            collide_cell_in(&mut g32, force32, s as f32, field, &rates, forcing, true);
            for i in 0..Q {
                worst64 = worst64.max((g[i] + W[i] - f[i]).abs());
                worst32 = worst32.max((g32[i] as Real + W[i] - f[i]).abs());
            }
        }
        assert!(worst64 < 2.2e-16, "f64 deviation form off by {worst64:e}");
        assert!(worst32 < 3.8e-9, "f32 deviation form off by {worst32:e}");
    }

    #[test]
    fn following_rates_keep_lambda_and_equal_the_fixed_ones_at_the_outer_tau() {
        let tau = 2.0;
        let r = Rates::PAPER.following(tau);
        // At the outer τ the rates are the paper's (to round-off in 1/(1/x)).
        let [q, m] = ghost_rates(&r, 1.0 / tau, true);
        assert!((q - Rates::PAPER.s_q).abs() < 1e-14 && (m - Rates::PAPER.s_m).abs() < 1e-14);
        // At τ_in = 8 (V = 5) Λ is unchanged, s_q rises towards 2.
        let s_in = 1.0 / 8.0;
        let [q, m] = ghost_rates(&r, s_in, true);
        assert_eq!(
            ghost_rates(&r, s_in, false),
            [1.2, 1.98],
            "no field: the fixed rates"
        );
        let lambda = |s: Real| (1.0 / s_in - 0.5) * (1.0 / s - 0.5);
        assert!((lambda(q) - 1.5 * (1.0 / 1.2 - 0.5)).abs() < 1e-14);
        assert!((lambda(m) - 1.5 * (1.0 / 1.98 - 0.5)).abs() < 1e-14);
        assert!(q > 1.7 && q < 2.0, "{q}");
        // The fast kernel with following rates is the matrix kernel with those rates.
        for forcing in [Forcing::LallemandLuo, Forcing::Guo] {
            let f0 = random_cell(5);
            let force = [1e-3, -2e-3, 5e-4];
            let (mut a, mut b) = (f0, f0);
            collide_cell(&mut a, force, s_in, &r, forcing);
            collide_naive(&mut b, force, s_in, &r, forcing);
            for i in 0..Q {
                assert!((a[i] - b[i]).abs() < 1e-15, "{forcing:?} f{i}");
            }
        }
    }

    #[test]
    fn collision_conserves_mass_and_adds_the_force_to_momentum() {
        let f0 = random_cell(7);
        let force = [1e-3, 2e-3, -3e-3];
        for forcing in [Forcing::LallemandLuo, Forcing::Guo] {
            let mut f = f0;
            collide_cell(&mut f, force, 1.3, &Rates::PAPER, forcing);
            let (r0, j0) = density_momentum(&f0);
            let (r1, j1) = density_momentum(&f);
            assert!((r1 - r0).abs() < 1e-15);
            for d in 0..3 {
                assert!((j1[d] - j0[d] - force[d]).abs() < 1e-16);
            }
        }
    }

    #[test]
    fn equilibrium_is_a_fixed_point_without_force() {
        let f0 = equilibrium(1.02, [0.03, -0.01, 0.02]);
        let mut f = f0;
        collide_cell(&mut f, [0.0; 3], 1.7, &Rates::PAPER, Forcing::LallemandLuo);
        for i in 0..Q {
            assert!((f[i] - f0[i]).abs() < 1e-16);
        }
    }

    #[test]
    fn bgk_rates_give_bgk_collision() {
        let f0 = random_cell(11);
        let s_nu = 1.0 / 0.9;
        let mut f = f0;
        collide_cell(
            &mut f,
            [0.0; 3],
            s_nu,
            &Rates::bgk(s_nu),
            Forcing::LallemandLuo,
        );
        let (rho, j) = density_momentum(&f0);
        let feq = equilibrium(rho, [j[0] / rho, j[1] / rho, j[2] / rho]);
        for i in 0..Q {
            let bgk = f0[i] - s_nu * (f0[i] - feq[i]);
            assert!((f[i] - bgk).abs() < 1e-15, "f{i}");
        }
    }
}
