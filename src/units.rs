//! Dimensionless inputs → lattice units, in one place. Lattice units: h = dt = 1, ρ = 1, so a
//! dynamic viscosity equals its kinematic viscosity ν = (τ − ½)/3.
//!
//! Definitions (paper §3): Ca = μ_a k a / E_s, Re = ρ a² k / μ_a, V = μ_c/μ_a,
//! η = μ_s/(a μ_c) (the paper's definition: membrane viscosity over radius × **inner** fluid
//! viscosity), Eb = E_B/(a² E_s), G = E_m/E_s, c₀ in units of 1/a. E_s is the paper's
//! modulus, three times the small-strain surface shear modulus (G_s = E_s/3).
//!
//! Given the radius a (nodes) and the outer relaxation time τ_a, the outer viscosity is fixed,
//! Re fixes the shear rate k = Re ν_a / a², and Ca, Eb, G, η the moduli and μ_s. The SLS
//! relaxation time is τ₁ = μ_s/E_m (the paper prints E_m/μ_s, which is not a time).

use crate::lbm::lattice::{checked_rate, MAX_WALL_SPEED};
use crate::Real;
use serde::{Deserialize, Serialize};

/// The dimensionless parameters of a capsule in shear flow.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dimensionless {
    pub(crate) ca: Real,
    pub(crate) re: Real,
    pub(crate) v: Real,
    pub(crate) eta: Real,
    pub(crate) eb: Real,
    /// E_m/E_s; infinite means the Kelvin–Voigt limit.
    pub g: Real,
    /// Spontaneous curvature in units of 1/a.
    pub c0: Real,
}

/// Everything the lattice and the membrane need, derived from [`Dimensionless`]; printed by
/// `capsule check` and saved with every run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatticeUnits {
    /// Capsule radius (nodes).
    pub a: Real,
    pub(crate) nx: usize,
    pub(crate) ny: usize,
    pub(crate) nz: usize,
    /// Relaxation time τ of the outer fluid (`numerics.tau`).
    pub tau_outer: Real,
    pub(crate) tau_inner: Real,
    pub(crate) nu_outer: Real,
    /// Kinematic viscosity of the inner fluid, V times the outer one (lattice units).
    pub nu_inner: Real,
    /// Shear rate k (1/step) and the wall speed kH/2 with H = ny.
    pub k: Real,
    pub(crate) wall_speed: Real,
    /// Wall speed over the lattice sound speed 1/√3.
    pub(crate) wall_mach: Real,
    /// The paper's elastic modulus E_s (= 3 G_s) and the bending modulus E_B.
    pub e_s: Real,
    pub(crate) e_b: Real,
    /// Membrane viscosity μ_s (lattice units; 0 for an elastic membrane).
    pub mu_s: Real,
    /// Maxwell modulus E_m = G E_s; `None` where there is no membrane viscosity or in the
    /// Kelvin–Voigt limit.
    pub(crate) e_m: Option<Real>,
    /// SLS relaxation time τ₁ = μ_s/E_m (steps); `None` where there is no membrane viscosity
    /// or in the Kelvin–Voigt limit.
    pub tau1: Option<Real>,
    /// Spontaneous curvature (1/node).
    pub c0: Real,
    /// Mean edge length of the undeformed mesh (nodes), from the equilateral estimate.
    pub edge: Real,
    /// Triangles of the mesh (20·4^level); printed, not saved (the scene has the level).
    #[serde(skip)]
    pub triangles: usize,
    /// The explicit membrane step's stiffness number (see [`membrane_stiffness`]) and its
    /// three parts: elastic E_s, viscous (SLS or Kelvin–Voigt) and bending.
    pub(crate) membrane_stiffness: Real,
    pub(crate) stiffness_parts: [Real; 3],
    /// The limit of `membrane_stiffness` for the scene's kernel ([`max_membrane_stiffness`]);
    /// printed, not saved.
    #[serde(skip)]
    pub(crate) stiffness_limit: Real,
    /// Steps of the shear and recovery phases.
    pub(crate) steps_shear: u64,
    pub(crate) steps_recovery: u64,
}

impl LatticeUnits {
    /// Steps between two events of a cadence given in kt (0 = never): kt/k rounded, at least
    /// one step. The run loop's sampling, checkpoints and VTK frames, and the resource
    /// estimate of them, all use it.
    pub(crate) fn steps_every(&self, kt: Real) -> u64 {
        if kt <= 0.0 {
            0
        } else {
            ((kt / self.k).round() as u64).max(1)
        }
    }
}

/// What `capsule check` prints (OpenLB's `UnitConverter::print`): the lattice, the fluid, the
/// membrane moduli and its explicit-step stiffness, the steps.
impl std::fmt::Display for LatticeUnits {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let u = self;
        let cells = (u.nx * u.ny * u.nz) as f64;
        let steps = u.steps_shear + u.steps_recovery;
        writeln!(
            f,
            "lattice            {} x {} x {} = {:.3e} cells",
            u.nx, u.ny, u.nz, cells
        )?;
        writeln!(
            f,
            "capsule            a = {} nodes, {} triangles",
            u.a, u.triangles
        )?;
        writeln!(
            f,
            "tau outer / inner  {:.6} / {:.6}   (nu {:.6} / {:.6})",
            u.tau_outer, u.tau_inner, u.nu_outer, u.nu_inner
        )?;
        writeln!(
            f,
            "shear rate k       {:.6e} per step; wall speed {:.6e} (Mach {:.4})",
            u.k, u.wall_speed, u.wall_mach
        )?;
        writeln!(
            f,
            "E_s                {:.6e}   (G_s = E_s/3 = {:.6e})",
            u.e_s,
            u.e_s / 3.0
        )?;
        writeln!(f, "E_B                {:.6e}", u.e_b)?;
        writeln!(f, "mu_s               {:.6e}", u.mu_s)?;
        writeln!(
            f,
            "membrane stiffness {:.4} of {} (elastic {:.4}, viscous {:.4}, bending {:.4}; explicit-step limit, lattice units; mesh edge {:.3} nodes)",
            u.membrane_stiffness,
            u.stiffness_limit,
            u.stiffness_parts[0],
            u.stiffness_parts[1],
            u.stiffness_parts[2],
            u.edge
        )?;
        match (u.e_m, u.tau1) {
            (Some(e_m), Some(t1)) => writeln!(
                f,
                "E_m, tau_1         {e_m:.6e}, {t1:.3} steps (tau_1 = mu_s/E_m)"
            )?,
            // μ_s = η a ν_c is positive exactly when η is.
            _ if u.mu_s > 0.0 => writeln!(f, "membrane viscosity Kelvin-Voigt (G = inf)")?,
            _ => writeln!(f, "membrane viscosity none (eta = 0: no history kept)")?,
        }
        writeln!(f, "c0                 {:.6e} per node", u.c0)?;
        writeln!(
            f,
            "steps              {} shear + {} recovery = {}",
            u.steps_shear, u.steps_recovery, steps
        )?;
        write!(f, "cell updates       {:.3e}", cells * steps as f64)
    }
}

/// A dimensionless input that cannot be turned into a valid lattice, naming it.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[error("{name} = {value}: {bound}")]
pub struct UnitsError {
    pub(crate) name: String,
    pub(crate) value: String,
    pub(crate) bound: String,
}

fn err(name: &str, value: impl std::fmt::Display, bound: impl Into<String>) -> UnitsError {
    UnitsError {
        name: name.into(),
        value: value.to_string(),
        bound: bound.into(),
    }
}

/// Largest stiffness number of the explicit membrane step (lattice units: ρ = h = dt = 1).
///
/// The nodes move by forward Euler with the fluid velocity (eq. 2.7), so a membrane force that
/// is too stiff for the fluid mass inside the delta kernel overshoots from step to step. The
/// limit was measured (`capsule report extremes`, and the runs quoted here) at a = 4–6,
/// mesh levels 2–3, τ = 1–3, on the first 300–1000 steps: purely elastic capsules are stable at
/// E_s = 8 and unstable from E_s = 11 at every τ (the limit does not depend on the viscosity;
/// E_s = 7.9 stays stable over 11 520 steps at a = 4, level 3, τ = 1); bending from E_B/ℓ =
/// 4.4–4.6 (ℓ the mesh edge; E_B/ℓ = 3.69 stable over 5760 steps, level 3, τ = 1.5). The
/// viscous parts were first measured on those short runs too (SLS unstable from E_s + μ_s(1 −
/// e^{−1/τ₁}) = 6.8–7.5, Kelvin–Voigt from μ_s = 4.0–5.3), and those limits were too high: an
/// instability of the membrane viscosity can grow for thousands of steps before it shows
/// (session 27), see [`viscous_weight`]. `membrane_stiffness` weights the parts by the ratio
/// of their limits to the elastic one, and a scene above this bound is refused by `check`.
/// That is for the two 4-point kernels (Σφ² = 3/8); see [`max_membrane_stiffness`] for others.
pub const MAX_MEMBRANE_STIFFNESS: Real = 8.0;

/// The stiffness limit for a kernel of square sum `square_sum` (Σ_j φ(r − j)² per axis,
/// [`crate::ibm::kernel::square_sum`]): [`MAX_MEMBRANE_STIFFNESS`] × (3/8 / Σφ²)³. The limit
/// is the fluid mass a marker's force is spread over, and the kernel's self-weight (Σφ²)³ is
/// its inverse. For Roma's 3-point kernel (Σφ² = 1/2) that is 3.375; measured (session 26,
/// elastic, kt = 1: 600–4320 steps): stable at E_s = 4.0 at a = 4 level 3 τ = 1.5, a = 6 level 2
/// τ = 1, a = 5 level 3 τ = 3; unstable at 4.5 in the first and third (node Mach > 0.1 by
/// step 350) and at 5 and 7.9 (a = 4), where the cosine kernel is stable at 7.9. The 4-point
/// limit sits at the lowest measured instability over 1.375 (8 against 11); the 3-point one
/// at 4.5 over 1.33.
pub fn max_membrane_stiffness(square_sum: Real) -> Real {
    MAX_MEMBRANE_STIFFNESS * (0.375 / square_sum).powi(3)
}
/// Weight of the bending part E_B/ℓ in [`membrane_stiffness`]: the elastic limit over
/// bending's (8 / 3.8).
pub(crate) const BENDING_WEIGHT: Real = 2.1;
/// Weight of the SLS Maxwell branch when its relaxation time τ₁ is many steps (there it acts
/// as a spring E_m = μ_s/τ₁ ≈ μ_s(1 − e^{−1/τ₁})): stable at 7.80 weighted (μ_s(1 − e^{−1/τ₁})
/// = 6.0) over 11 520 steps at τ₁ = 20 steps (a = 4, level 3, τ = 1).
pub(crate) const SLS_WEIGHT_SLOW: Real = 1.3;
/// Weight of the Kelvin–Voigt dashpot μ_s (the rate of the last step, a delayed force), and of
/// the SLS as τ₁ → 0, where it becomes Kelvin–Voigt. Measured over 2880–11 520 steps
/// (session 27): at a = 4, level 3 (edge 0.60) stable at μ_s = 3.0 (τ = 1 and 1.5), unstable
/// at 3.33 (τ = 1.5, step 1450), 3.5 (τ = 1, step 2907) and 3.87 (τ = 1.5, step 610); at edge
/// 1.2 (a = 4 level 2, a = 8 level 3, τ = 1.5) stable at 3.33 and unstable at 3.87 (step
/// 1320 at a = 4; within 1440 steps, so the old corner's 960 steps of shear missed it). The
/// limit is 8 / 2.6 = 3.08, at the finer mesh's highest stable point.
pub(crate) const KELVIN_VOIGT_WEIGHT: Real = 2.6;
/// The τ₁ (steps) over which the SLS weight falls from Kelvin–Voigt's to the slow branch's.
const SLS_WEIGHT_STEPS: Real = 1.5;

/// The weight of the viscous part of [`membrane_stiffness`]: for the SLS (τ₁ in steps)
/// w(τ₁) = 1.3 + (2.6 − 1.3) e^{−τ₁/1.5}, from the slow branch's weight at large τ₁ to
/// Kelvin–Voigt's as τ₁ → 0 (the rate fitted to the measured points below); for Kelvin–Voigt
/// (`None`) 2.6. Until session 27 the SLS weight was 1.3 at every τ₁ and `check` accepted SLS
/// capsules with τ₁ near one step that went unstable after 3000–6000 steps. Measured at a = 4,
/// level 3, τ = 1, Ca = 0.1, over 11 520 steps unless said (weighted stiffness with this w;
/// raw μ_s(1 − e^{−1/τ₁}) in brackets): τ₁ = 0.96: unstable 8.57 [4.31] (step 3363), stable
/// 6.43 [3.24] (3840 steps); τ₁ = 1.04: unstable 8.05 [4.12] (step 4370); τ₁ = 1.13: stable
/// 7.49 [3.92], unstable 8.99 [4.70] (step 3135); τ₁ = 1.28, 1.6: stable 6.70, 5.42;
/// τ₁ = 2: stable 6.94 [4.22], unstable 8.23 [5.01] (step 6327) and 9.48 [5.77]; τ₁ = 4:
/// stable 7.65 [5.50] and 8.41 [6.05] (this one refused: the rule is conservative there);
/// τ₁ = 20: stable 7.80 [6.00]. Each unstable point is refused and each stable one but the
/// τ₁ = 4 one accepted (unit test `viscous_weight_refuses_the_measured_instabilities`).
pub(crate) fn viscous_weight(tau1: Option<Real>) -> Real {
    match tau1 {
        Some(t1) => {
            SLS_WEIGHT_SLOW
                + (KELVIN_VOIGT_WEIGHT - SLS_WEIGHT_SLOW) * (-t1 / SLS_WEIGHT_STEPS).exp()
        }
        None => KELVIN_VOIGT_WEIGHT,
    }
}

/// Mean edge of an icosphere of `level` on a sphere of radius `a`: 20·4^level equilateral
/// triangles of total area 4πa².
pub(crate) fn mesh_edge(a: Real, level: u32) -> Real {
    let n = 20.0 * 4f64.powi(level as i32);
    a * (16.0 * std::f64::consts::PI / (3f64.sqrt() * n)).sqrt()
}

/// The stiffness number S = E_s + w·(viscous part) + w_b E_B/ℓ of the explicit membrane step,
/// in lattice units, and its three parts. The viscous part is μ_s(1 − e^{−1/τ₁}) for the SLS
/// (the Maxwell branch's stiffness over one step, E_m·gain of recurrence 2.15), or μ_s for
/// Kelvin–Voigt, weighted by [`viscous_weight`]. See [`MAX_MEMBRANE_STIFFNESS`].
pub(crate) fn membrane_stiffness(
    e_s: Real,
    e_b: Real,
    mu_s: Real,
    tau1: Option<Real>,
    edge: Real,
) -> (Real, [Real; 3]) {
    let visc = viscous_weight(tau1)
        * match tau1 {
            Some(t1) => mu_s * -(-1.0 / t1).exp_m1(),
            None => mu_s,
        };
    let bend = BENDING_WEIGHT * e_b / edge;
    (e_s + visc + bend, [e_s, visc, bend])
}

/// What [`derive()`] needs besides the dimensionless groups: the capsule's radius a in nodes,
/// the icosphere's level, the domain in units of a (the paper: 10 × 10 × 8), the outer
/// relaxation time and the protocol's shear and recovery strains kt.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Discretisation {
    /// Capsule radius a (nodes).
    pub radius: Real,
    /// Icosphere refinement level.
    pub mesh_level: u32,
    /// Box size in units of a.
    pub(crate) box_radii: [Real; 3],
    /// Outer relaxation time.
    pub tau_outer: Real,
    /// Strain of the shear phase.
    pub shear_kt: Real,
    /// Strain of the recovery phase.
    pub recovery_kt: Real,
    /// The delta kernel's Σφ² per axis ([`crate::ibm::kernel::square_sum`]; 3/8 for the
    /// paper's cosine kernel): sets the explicit membrane step's limit.
    pub kernel_square_sum: Real,
}

/// Derives the lattice parameters.
pub fn derive(g: &Discretisation, d: &Dimensionless) -> Result<LatticeUnits, UnitsError> {
    let Discretisation {
        radius: a,
        mesh_level,
        box_radii,
        tau_outer,
        shear_kt,
        recovery_kt,
        kernel_square_sum,
    } = *g;
    checked_rate("numerics.tau", tau_outer)
        .map_err(|e| err("numerics.tau", tau_outer, e.to_string()))?;
    let nu_a = (tau_outer - 0.5) / 3.0;
    let n = |r: Real| (r * a).round() as usize;
    let (nx, ny, nz) = (n(box_radii[0]), n(box_radii[1]), n(box_radii[2]));
    let k = d.re * nu_a / (a * a);
    let e_s = nu_a * k * a / d.ca;
    let nu_c = d.v * nu_a;
    let tau_inner = 3.0 * nu_c + 0.5;
    checked_rate("tau_inner", tau_inner).map_err(|e| {
        err(
            "physics.V",
            d.v,
            format!("gives an inner relaxation time tau_inner = {tau_inner}: {e}"),
        )
    })?;
    let wall_speed = 0.5 * k * ny as Real;
    if wall_speed > MAX_WALL_SPEED {
        return Err(err(
            "physics.Re",
            d.re,
            format!("wall speed kH/2 = {wall_speed:.4} exceeds Mach 0.1 ({MAX_WALL_SPEED:.4}); lower Re or tau, or the radius"),
        ));
    }
    let mu_s = d.eta * a * nu_c;
    let (e_m, tau1) = if d.eta > 0.0 && d.g.is_finite() {
        let e_m = d.g * e_s;
        (Some(e_m), Some(mu_s / e_m))
    } else {
        (None, None)
    };
    let e_b = d.eb * a * a * e_s;
    let edge = mesh_edge(a, mesh_level);
    let (stiff, parts) = membrane_stiffness(e_s, e_b, mu_s, tau1, edge);
    let limit = max_membrane_stiffness(kernel_square_sum);
    if !(stiff <= limit) {
        let names = [
            "elastic (E_s: raise Ca, or lower tau or the radius)",
            "membrane viscosity (lower eta or G, or the radius)",
            "bending (lower Eb, or raise Ca)",
        ];
        let worst = (0..3)
            .max_by(|&i, &j| parts[i].total_cmp(&parts[j]))
            .unwrap();
        let field = ["physics.Ca", "physics.eta", "physics.Eb"][worst];
        let value = [d.ca, d.eta, d.eb][worst];
        return Err(err(
            field,
            value,
            format!(
                "explicit membrane step unstable: stiffness number {stiff:.3} (elastic {:.3} + viscous {:.3} + bending {:.3}, lattice units) exceeds {limit} (this kernel's limit); the largest part is {}",
                parts[0], parts[1], parts[2], names[worst]
            ),
        ));
    }
    Ok(LatticeUnits {
        a,
        nx,
        ny,
        nz,
        tau_outer,
        tau_inner,
        nu_outer: nu_a,
        nu_inner: nu_c,
        k,
        wall_speed,
        wall_mach: wall_speed * 3f64.sqrt(),
        e_s,
        e_b,
        mu_s,
        e_m,
        tau1,
        c0: d.c0 / a,
        edge,
        triangles: 20 * 4usize.pow(mesh_level),
        membrane_stiffness: stiff,
        stiffness_parts: parts,
        stiffness_limit: limit,
        steps_shear: (shear_kt / k).round() as u64,
        steps_recovery: (recovery_kt / k).round() as u64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's a = 12.5, level 4 capsule in a 10 × 10 × 8 radii box.
    fn grid(tau_outer: Real, shear_kt: Real, recovery_kt: Real) -> Discretisation {
        Discretisation {
            radius: 12.5,
            mesh_level: 4,
            box_radii: [10.0, 10.0, 8.0],
            tau_outer,
            shear_kt,
            recovery_kt,
            kernel_square_sum: 0.375,
        }
    }

    fn paper() -> Dimensionless {
        Dimensionless {
            ca: 0.05,
            re: 0.05,
            v: 5.0,
            eta: 10.0,
            eb: 0.025,
            g: 50.0,
            c0: 0.0,
        }
    }

    /// The runs of [`viscous_weight`]'s doc (session 27; a = 4, level 3, edge 0.60, the
    /// `check` output of each scene): every one that went unstable is refused, every stable
    /// one accepted, but the τ₁ = 4 point at 8.41 (stable, refused: the rule's caution there).
    #[test]
    fn viscous_weight_refuses_the_measured_instabilities() {
        let edge = mesh_edge(4.0, 3);
        // SLS at τ = 1, Ca = 0.1: μ_s = η a ν = 2η/3, τ₁ = μ_s/E_m = 192 η/G steps.
        let sls = |eta: Real, g: Real| {
            let tau1 = 192.0 * eta / g;
            membrane_stiffness(0.0035, 0.0, 2.0 * eta / 3.0, Some(tau1), edge).0
        };
        let stable = [
            (7.5, 1500.0),
            (10.0, 1700.0),
            (10.0, 1500.0),
            (10.0, 1200.0),
            (16.1, 1545.6),
            (30.5, 1464.0),
            (37.3, 1790.4),
            (184.5, 1771.2),
        ];
        let unstable = [
            (10.0, 2000.0),
            (10.0, 1850.0),
            (12.0, 2040.0),
            (19.1, 1833.6),
            (22.0, 2112.0),
        ];
        for (eta, g) in stable {
            assert!(
                sls(eta, g) < MAX_MEMBRANE_STIFFNESS,
                "η {eta} G {g}: {}",
                sls(eta, g)
            );
        }
        for (eta, g) in unstable {
            assert!(
                sls(eta, g) > MAX_MEMBRANE_STIFFNESS,
                "η {eta} G {g}: {}",
                sls(eta, g)
            );
        }
        assert!(sls(41.0, 1968.0) > MAX_MEMBRANE_STIFFNESS);
        // Kelvin–Voigt μ_s: stable 3.0, unstable 3.33 (at this edge), 3.5, 3.87.
        let kv = |mu_s: Real| membrane_stiffness(0.0278, 0.0, mu_s, None, edge).0;
        assert!(kv(3.0) < MAX_MEMBRANE_STIFFNESS);
        for mu_s in [3.33, 3.5, 3.87] {
            assert!(kv(mu_s) > MAX_MEMBRANE_STIFFNESS, "{mu_s}");
        }
        // The SLS becomes Kelvin–Voigt as τ₁ → 0, and its slow-branch weight at large τ₁.
        assert!((viscous_weight(Some(0.0)) - KELVIN_VOIGT_WEIGHT).abs() < 1e-15);
        assert!((viscous_weight(Some(100.0)) - SLS_WEIGHT_SLOW).abs() < 1e-15);
    }

    #[test]
    fn round_trip_of_the_dimensionless_groups() {
        let d = paper();
        let u = derive(&grid(1.0, 10.0, 5.0), &d).unwrap();
        assert_eq!((u.nx, u.ny, u.nz), (125, 125, 100));
        let mu_a = u.nu_outer;
        let close = |a: Real, b: Real| (a - b).abs() <= 1e-12 * b.abs();
        assert!(close(mu_a * u.k * u.a / u.e_s, d.ca));
        assert!(close(u.a * u.a * u.k / mu_a, d.re));
        assert!(close(u.nu_inner / mu_a, d.v));
        assert!(close(u.mu_s / (u.a * u.nu_inner), d.eta));
        assert!(close(u.e_b / (u.a * u.a * u.e_s), d.eb));
        assert!(close(u.e_m.unwrap() / u.e_s, d.g));
        // τ₁ = μ_s/E_m has the unit of time: E_m τ₁ = μ_s.
        assert!(close(u.e_m.unwrap() * u.tau1.unwrap(), u.mu_s));
        assert!(
            close(u.steps_shear as Real * u.k, 10.0)
                || (u.steps_shear as Real * u.k - 10.0).abs() < u.k
        );
    }

    #[test]
    fn bad_inputs_name_the_field() {
        let mut d = paper();
        d.v = 0.001;
        let e = derive(&grid(0.51, 1.0, 1.0), &d).unwrap_err();
        assert_eq!(e.name, "physics.V");
        let e = derive(&grid(0.5, 1.0, 1.0), &paper()).unwrap_err();
        assert_eq!(e.name, "numerics.tau");
        let mut d = paper();
        d.re = 500.0;
        let e = derive(&grid(1.0, 1.0, 1.0), &d).unwrap_err();
        assert_eq!(e.name, "physics.Re");
    }
}
