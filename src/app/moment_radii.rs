//! `capsule report moment_radii`: the radii an immersed-boundary sphere shows to a straining
//! and to a rotating load: its stresslet radius a_S and its rotlet radius a_R, measured, like
//! [`super::hydrodynamic_radius`]'s drag radius, without any capsule answer (issue 13, items
//! 1–2).
//!
//! Why a second radius: the drag radius a_h = a + δ (δ = 0.49 h for the 4-point kernels) is the
//! radius a force *monopole* sees. A capsule in shear has no net force: it deforms through the
//! strain of the flow, i.e. through its stresslet, and tank-treads through its rotlet. How far
//! the kernel's smearing moves a force *dipole* is a separate question; `reports/bias/` left a
//! remainder of +0.0095 in D at a = 8 after the drag-radius correction and named this as the
//! untested candidate.
//!
//! Method (the mobility problem, as for the drag): the capsule's icosphere (marker radius a) in
//! a fully periodic box of side L, each marker loaded with its area times the surface traction
//! of a rigid sphere in Stokes flow, spread with the kernel (eq. 2.8), the markers held in place.
//! For a shell of radius R with the same fluid inside and out:
//! - **strain**: the traction f = 5μ E·n makes the shell, and the fluid inside it, strain at
//!   exactly the rate E (inside u = E·x; outside the disturbance of a rigid sphere in a
//!   straining flow, reversed). Its stresslet is S = (20/3)πμ R³ E.
//! - **rotation**: f = 3μ Ω × n makes it rotate rigidly at Ω (inside a rigid rotation, outside
//!   the rotlet); its torque is T = 8πμ R³ Ω.
//!
//! The markers at radius a carry the moments S₀ = (20/3)πμ a³ E₀ and T₀ = 8πμ a³ Ω₀ of the
//! imposed E₀ = ε (e_x e_y + e_y e_x) (the strain of a shear flow in the xy plane) and
//! Ω₀ = ω e_z. The lattice answers with the velocities interpolated at the markers (eq. 2.6,
//! u = (j + F/2)/ρ: the velocity a membrane moves with), fitted by least squares (vertex-area
//! weights) to u = u₀ + G (x − c); the response is E′ = sym G, Ω′ = skew G. A continuum shell
//! with the same moment and the response measured has the radius
//!
//!   a_S = a (E₀/E′_xy)^{1/3},   a_R = a (Ω₀/Ω′_z)^{1/3}.
//!
//! Periodic images: the gradient of an array of stresslets or rotlets at the origin is a
//! lattice sum of 1/r³, O(a³/L³) relative to the shell's own answer (conditionally convergent,
//! fixed by the box's zero mean gradient), so the isolated sphere comes from two boxes with
//! r(L) = r∞ + c/L³ for the compliance r = E′/E₀ (or Ω′/Ω₀). The rotation follows the law from
//! L = 4a on; the strain does not (see [`boxes`]), so its radius is taken from boxes of 8a and
//! 12a where they were run, and the smaller pair's error is stated beside it.
//!
//! The strain load split into its normal part 5μ(n·E₀·n)n and its tangential rest
//! ([`Load::Normal`], [`Load::Tangential`]) is measured by [`super::normal_mobility`], by the
//! markers' normal velocities rather than a linear field ([`normal_response`]).

use super::hydrodynamic_radius::{level_for, KernelKind};
use super::shell::{run_until_steady, Shell};
use crate::ibm::Grid;
use crate::ibm::{Cosine4, DeltaKernel, Peskin4, Roma3};
use crate::lbm::{rate_of_viscosity, viscosity_of_rate, Boundary, Dims, Lattice, LatticeParams};
use crate::viscosity::{Contrast, ViscosityField, HEAVISIDE_HALF_WIDTH};
use crate::Real;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// The two loads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Load {
    /// f = 5μ E₀·n, E₀ the strain of a shear in the xy plane: the stresslet radius.
    Strain,
    /// f = 3μ Ω₀ × n, Ω₀ along z: the rotlet radius.
    Rotation,
    /// f = 5μ (n·E₀·n) n, the strain's normal part alone (a pure l = 2 normal load, as an
    /// elastic membrane's restoring traction mostly is): the radius the shape mode's mobility
    /// sees. Not in [`Load::ALL`]: [`super::normal_mobility`] measures it.
    Normal,
    /// f = 5μ (E₀·n − (n·E₀·n) n), the strain's tangential part alone. With [`Load::Normal`]
    /// it adds up to [`Load::Strain`].
    Tangential,
}

impl Load {
    /// Both loads, in report order.
    pub const ALL: [Load; 2] = [Load::Strain, Load::Rotation];
    /// The load's name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Load::Strain => "strain",
            Load::Rotation => "rotation",
            Load::Normal => "normal",
            Load::Tangential => "tangential",
        }
    }
}

/// One measurement's set-up.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Case {
    /// Marker radius a (lattice units).
    pub a: Real,
    /// Icosphere level of the marker mesh.
    pub mesh_level: u32,
    /// Box side L (nodes; periodic in x, y, z).
    pub l: usize,
    /// Relaxation time τ of the fluid.
    pub tau: Real,
    /// The delta kernel.
    pub kernel: KernelKind,
    /// The load.
    pub load: Load,
    /// Target Reynolds number U a/ν with U the imposed surface speed (ε a or ω a).
    pub re: Real,
    /// Viscosity ratio λ = μ_inside/μ_outside, set on the lattice by the viscosity field of
    /// eqs. 2.9–2.10 about the markers as a capsule run sets it (1: no field, τ everywhere).
    /// Only the split loads have a continuum reference at λ ≠ 1 ([`drop_mobility_l2`],
    /// [`drop_tangential_l2`]).
    #[serde(default = "unit_ratio", skip_serializing_if = "is_unit_ratio")]
    pub viscosity_ratio: Real,
    /// The MRT's s_q, s_m follow the local viscosity (Λ held at the fluid's τ,
    /// `Rates::following`) as a capsule run's `numerics.ghost_rates = "follow"`; false: the
    /// paper's fixed rates.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub follow_rates: bool,
    /// Half width of the viscosity field's Heaviside (lattice spacings; the paper's 2), as a
    /// capsule run's `numerics.heaviside_half_width`.
    #[serde(
        default = "paper_half_width",
        skip_serializing_if = "crate::scene::is_paper_half_width"
    )]
    pub heaviside_half_width: Real,
    /// Where the viscosity jump sits, as a capsule run's resolved
    /// `numerics.viscosity_interface` (signed distance from the markers; the paper's 0).
    #[serde(default, skip_serializing_if = "crate::scene::is_zero")]
    pub heaviside_shift: Real,
}

pub(crate) fn paper_half_width() -> Real {
    HEAVISIDE_HALF_WIDTH
}

fn unit_ratio() -> Real {
    1.0
}

fn is_unit_ratio(r: &Real) -> bool {
    *r == 1.0
}

/// One measured moment radius.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Measurement {
    /// The set-up measured.
    pub case: Case,
    /// Mean edge of the marker mesh (lattice units).
    pub mean_edge: Real,
    /// Lattice steps run until the response converged.
    pub steps: u64,
    /// The imposed rate (ε of E₀ or ω of Ω₀).
    pub imposed: Real,
    /// The measured response (E′_xy or Ω′_z).
    pub response: Real,
    /// The compliance r = response / imposed (1 for a continuum shell at the marker radius in
    /// an unbounded fluid).
    pub compliance: Real,
    /// Largest residual of a marker velocity from the fitted linear field, relative to the
    /// imposed surface speed (how far the response is from a linear field).
    pub nonlinear: Real,
    /// Relative change of the response over the last check interval.
    pub last_change: Real,
    /// The radius in this box, a r^{-1/3} (images not removed).
    pub radius: Real,
    /// radius − a.
    pub delta: Real,
    /// Wall seconds of the measurement.
    pub wall_seconds: Real,
}

/// Measures one case (see the module docs).
pub fn measure(case: &Case) -> Result<Measurement, String> {
    match case.kernel {
        KernelKind::Cosine => measure_with::<Cosine4>(case),
        KernelKind::Peskin4 => measure_with::<Peskin4>(case),
        KernelKind::Roma3 => measure_with::<Roma3>(case),
    }
}

/// The traction of a rigid sphere per unit viscosity and rate on the outward normal `n`:
/// 5 E₀·n (strain, E₀ = e_x e_y + e_y e_x) or 3 Ω₀ × n (rotation, Ω₀ = e_z).
pub(crate) fn unit_traction(load: Load, n: &Vector3<Real>) -> Vector3<Real> {
    match load {
        Load::Strain => 5.0 * Vector3::new(n.y, n.x, 0.0),
        Load::Rotation => 3.0 * Vector3::new(-n.y, n.x, 0.0),
        Load::Normal => 5.0 * (2.0 * n.x * n.y) * n,
        Load::Tangential => 5.0 * (Vector3::new(n.y, n.x, 0.0) - (2.0 * n.x * n.y) * n),
    }
}

/// The l = 2 normal mobility of a spherical interface with viscosity ratio λ = μ_in/μ_out
/// and continuous tangential stress (a clean drop's interface, loaded only normally):
/// u·n = m_2(λ) σ R/μ_out Y_2 under σ Y_2 n, m_2(λ) = 10(λ+1)/((2λ+3)(19λ+16)). It is
/// Rallison's (1980) relaxation rate of a drop's l = 2 shape mode, 40(λ+1)/((2λ+3)(19λ+16))
/// γ/(μR), divided by the mode's restoring traction (l−1)(l+2) γ/R² = 4γ/R², and
/// `reports/normal_mobility/lamb.py` derives it from Lamb's solution. At λ = 1 it is 4/35, the
/// l = 2 member of the equal-viscosity shell's m_l = 2l(l+1)/((2l−1)(2l+1)(2l+3)), whose l = 1
/// member 4/15 is the Hadamard–Rybczynski drop (U = F/(5πμR) with F = 4πR²σ/3).
pub fn drop_mobility_l2(lambda: Real) -> Real {
    10.0 * (lambda + 1.0) / ((2.0 * lambda + 3.0) * (19.0 * lambda + 16.0))
}

/// The normal velocity u·n = t(λ) · a Y (per unit rate, Y = n·E₀·n) of a spherical interface
/// with viscosity ratio λ under the tangential part 5μ(E₀·n − (n·E₀·n)n) of the strain
/// traction: t(λ) = 15(3λ+2)/((2λ+3)(19λ+16)), 3/7 at λ = 1. With the normal part's
/// 5 m_2(λ) it adds up to the whole strain load's 5/(2λ+3). From Lamb's l = 2 solution inside
/// and out with continuous velocity and the traction's jump (`reports/normal_mobility/lamb.py`
/// derives all three with sympy).
pub fn drop_tangential_l2(lambda: Real) -> Real {
    15.0 * (3.0 * lambda + 2.0) / ((2.0 * lambda + 3.0) * (19.0 * lambda + 16.0))
}

/// The share of the strain load's normal velocity u·n = rate · a Y (Y = n·E₀·n = 2 n_x n_y)
/// that a continuum shell gives to each of its parts: 5 m_2 = 4/7 to the normal traction,
/// the rest, 3/7, to the tangential one. At a viscosity ratio λ ≠ 1 they are 5 m_2(λ)
/// ([`drop_mobility_l2`]) and t(λ) ([`drop_tangential_l2`]).
pub(crate) fn normal_share(load: Load, lambda: Real) -> Real {
    match load {
        Load::Normal => 5.0 * drop_mobility_l2(lambda),
        Load::Tangential => drop_tangential_l2(lambda),
        _ => 1.0,
    }
}

/// A split load's response: the weighted projection α of the markers' normal velocities on
/// Y = 2 n_x n_y, as a rate α/(a · share) ([`normal_share`] at viscosity ratio `lambda`), so
/// that a continuum shell at the marker radius has response = rate.
pub(crate) fn normal_response(
    load: Load,
    lambda: Real,
    offsets: &[Vector3<Real>],
    u: &[Vector3<Real>],
    w: &[Real],
    a: Real,
) -> Real {
    let (mut uy, mut yy) = (0.0, 0.0);
    for ((r, u), w) in offsets.iter().zip(u).zip(w) {
        let n = r / r.norm();
        let y = 2.0 * n.x * n.y;
        uy += w * u.dot(&n) * y;
        yy += w * y * y;
    }
    uy / yy / (a * normal_share(load, lambda))
}

/// The weighted least-squares linear field u = u₀ + G r through velocities `u` at offsets `r`
/// (weights `w`): returns (u₀, G).
pub(crate) fn fit_linear(
    r: &[Vector3<Real>],
    u: &[Vector3<Real>],
    w: &[Real],
) -> Option<(Vector3<Real>, Matrix3<Real>)> {
    let wt: Real = w.iter().sum();
    let rm: Vector3<Real> = r.iter().zip(w).map(|(r, w)| r * *w).sum::<Vector3<Real>>() / wt;
    let um: Vector3<Real> = u.iter().zip(w).map(|(u, w)| u * *w).sum::<Vector3<Real>>() / wt;
    let mut rr = Matrix3::zeros();
    let mut ur = Matrix3::zeros();
    for ((r, u), w) in r.iter().zip(u).zip(w) {
        let (dr, du) = (r - rm, u - um);
        rr += *w * dr * dr.transpose();
        ur += *w * du * dr.transpose();
    }
    let g = ur * rr.try_inverse()?;
    Some((um - g * rm, g))
}

/// The response a linear field `g` gives to `load`: E′_xy = (G_xy + G_yx)/2 or
/// Ω′_z = (G_yx − G_xy)/2 (NaN for the split loads, whose response is [`normal_response`]).
pub(crate) fn response_of(load: Load, g: &Matrix3<Real>) -> Real {
    match load {
        Load::Strain => 0.5 * (g[(0, 1)] + g[(1, 0)]),
        Load::Rotation => 0.5 * (g[(1, 0)] - g[(0, 1)]),
        Load::Normal | Load::Tangential => Real::NAN,
    }
}

fn measure_with<K: DeltaKernel>(case: &Case) -> Result<Measurement, String> {
    let start = Instant::now();
    let l = case.l;
    let mut shell = Shell::new(case.mesh_level, case.a, l, [0.0; 3])?;
    let mut params = LatticeParams::new(Dims::new(l, l, l), case.tau, Boundary::Periodic);
    if case.follow_rates {
        params.rates = params.rates.following(case.tau);
    }
    let mut lat = Lattice::new(params).map_err(|e| e.to_string())?;
    let mu = viscosity_of_rate(1.0 / case.tau); // ρ = 1
    if case.viscosity_ratio != 1.0 {
        if !matches!(case.load, Load::Normal | Load::Tangential) {
            return Err(format!(
                "viscosity ratio {}: only the split loads have a continuum reference there",
                case.viscosity_ratio
            ));
        }
        set_viscosity_field(
            &mut lat,
            &shell,
            Contrast {
                mu_c: case.viscosity_ratio * mu,
                mu_a: mu,
                half_width: case.heaviside_half_width,
                shift: case.heaviside_shift,
            },
        )?;
    }
    // The imposed rate for the target Re: surface speed U = rate · a, Re = U a/ν.
    let rate = case.re * mu / (case.a * case.a);
    let offsets: Vec<Vector3<Real>> = shell.mesh.vertices.clone();
    let mut forces: Vec<Vector3<Real>> = offsets
        .iter()
        .zip(&shell.areas)
        .map(|(v, ac)| unit_traction(case.load, &(v / v.norm())) * (mu * rate * ac))
        .collect();
    // The icosphere's vertices come in antipodal pairs, so the net force is zero up to
    // round-off; it is removed exactly (spread as a uniform share per marker area).
    let net: Vector3<Real> = forces.iter().sum();
    for (f, ac) in forces.iter_mut().zip(&shell.areas) {
        *f -= net * (ac / shell.total_area);
    }
    shell.add_forces::<K>(&mut lat, &forces);
    let mut vel = vec![Vector3::zeros(); offsets.len()];
    let (mut u0, mut g) = (Vector3::zeros(), Matrix3::zeros());
    let mut response = 0.0;
    let (steps, last_change) = run_until_steady(&mut lat, |lat, _| {
        shell.velocities::<K>(lat, &mut vel);
        (u0, g) = fit_linear(&offsets, &vel, &shell.areas).ok_or("singular marker moments")?;
        response = match case.load {
            Load::Normal | Load::Tangential => normal_response(
                case.load,
                case.viscosity_ratio,
                &offsets,
                &vel,
                &shell.areas,
                case.a,
            ),
            load => response_of(load, &g),
        };
        Ok(response)
    })
    .map_err(|e| {
        format!(
            "a = {}, L = {l}, {} {}: {e}",
            case.a,
            case.kernel.name(),
            case.load.name()
        )
    })?;
    let nonlinear = offsets
        .iter()
        .zip(&vel)
        .map(|(r, v)| (v - u0 - g * r).norm())
        .fold(0.0, Real::max)
        / (rate * case.a);
    let compliance = response / rate;
    let radius = case.a / compliance.cbrt();
    Ok(Measurement {
        case: case.clone(),
        mean_edge: shell.mean_edge,
        steps,
        imposed: rate,
        response,
        compliance,
        nonlinear,
        last_change,
        radius,
        delta: radius - case.a,
        wall_seconds: start.elapsed().as_secs_f64(),
    })
}

/// Eq. 2.10 about the held shell on the whole periodic box (μ_c inside, μ_a outside, the
/// smoothed Heaviside of eq. 2.9 between), set as the lattice's relaxation-rate field, as
/// the coupling sets it about a capsule.
fn set_viscosity_field(lat: &mut Lattice, shell: &Shell, c: Contrast) -> Result<(), String> {
    let d = lat.dims();
    let grid = Grid::new(d.nx, d.ny, d.nz, [true; 3]);
    let mut field = ViscosityField::new(grid, &shell.mesh).with_contrast(&c);
    let mut mu = vec![0.0; grid.len()];
    field.update(&shell.markers(), c.mu_c, c.mu_a, &mut mu);
    let s = lat.try_s_nu_field_mut().map_err(|e| e.to_string())?;
    for (s, m) in s.iter_mut().zip(&mu) {
        *s = rate_of_viscosity(*m);
    }
    lat.check_rate_field().map_err(|e| e.to_string())
}

/// The isolated shell's radius from two boxes: r(L) = r∞ + c/L³ through (L₁, r₁), (L₂, r₂);
/// returns (a r∞^{-1/3}, c).
pub fn extrapolate(a: Real, l1: Real, r1: Real, l2: Real, r2: Real) -> Option<(Real, Real)> {
    let (x1, x2) = (l1.powi(-3), l2.powi(-3));
    if x1 == x2 {
        return None;
    }
    let c = (r1 - r2) / (x1 - x2);
    let r_inf = r1 - c * x1;
    (r_inf > 0.0).then(|| (a / r_inf.cbrt(), c))
}

/// Box sides of a radius: 4a and 6a; for the strain also 8a and 12a at a = 4 and, with the
/// cosine kernel, at a = 8. The rotlet's images follow c/L³ from 4a on (c/a³ = −4.15 … −4.19
/// at every a); the stresslet's do not (at a = 4 the pairs (4a, 6a) and (8a, 12a) give
/// c/a³ = 1.6 and 3.1, and the first pair's radius is 0.015 lower), so its isolated radius
/// is taken from the larger boxes where they were run.
pub fn boxes(a: Real, kernel: KernelKind, load: Load) -> Vec<usize> {
    let large = a <= 4.0 || (a == 8.0 && kernel == KernelKind::Cosine);
    let ratios: &[Real] = match load {
        Load::Strain if large => &[4.0, 6.0, 8.0, 12.0],
        Load::Rotation if a <= 4.0 => &[4.0, 6.0, 8.0, 12.0],
        _ => &[4.0, 6.0],
    };
    ratios.iter().map(|r| (r * a).round() as usize).collect()
}

/// The cases of the report, cheapest first: `quick` is a = 4 with the cosine kernel.
pub fn ladder(full: bool) -> Vec<Case> {
    let mut cases = Vec::new();
    let kernels: &[KernelKind] = if full {
        &KernelKind::ALL
    } else {
        &[KernelKind::Cosine]
    };
    for &kernel in kernels {
        let radii: &[Real] = match (full, kernel) {
            (false, _) => &[4.0],
            (true, KernelKind::Roma3) => &[4.0, 8.0],
            (true, KernelKind::Cosine) => &[4.0, 6.0, 8.0, 12.0, 16.0],
            (true, _) => &[4.0, 6.0, 8.0, 12.0],
        };
        for &a in radii {
            for load in Load::ALL {
                for l in boxes(a, kernel, load) {
                    cases.push(Case {
                        a,
                        mesh_level: level_for(a, 0.7),
                        l,
                        tau: 1.5,
                        kernel,
                        load,
                        re: 1e-3,
                        viscosity_ratio: 1.0,
                        follow_rates: false,
                        heaviside_half_width: HEAVISIDE_HALF_WIDTH,
                        heaviside_shift: 0.0,
                    });
                }
            }
        }
    }
    cases.sort_by_key(|c| c.l);
    cases
}

/// The isolated shell's moment radius of one (kernel, load, a), from its two largest boxes.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Extrapolated {
    /// The kernel.
    pub kernel: KernelKind,
    /// The load.
    pub load: Load,
    /// Marker radius a.
    pub a: Real,
    /// The two boxes used.
    pub l: [usize; 2],
    /// The isolated shell's radius.
    pub radius: Real,
    /// radius − a.
    pub delta: Real,
    /// The image coefficient c of r(L) = r∞ + c/L³, per a³.
    pub image: Real,
}

/// Every (kernel, load, a) with two or more boxes.
pub fn extrapolated(ms: &[Measurement]) -> Vec<Extrapolated> {
    let mut out = Vec::new();
    for kernel in KernelKind::ALL {
        for load in Load::ALL {
            let mine: Vec<&Measurement> = ms
                .iter()
                .filter(|m| m.case.kernel == kernel && m.case.load == load)
                .collect();
            let mut radii: Vec<Real> = mine.iter().map(|m| m.case.a).collect();
            radii.sort_by(|a, b| a.partial_cmp(b).unwrap());
            radii.dedup();
            for a in radii {
                let mut at: Vec<&&Measurement> = mine.iter().filter(|m| m.case.a == a).collect();
                at.sort_by_key(|m| m.case.l);
                if at.len() < 2 {
                    continue;
                }
                let (m1, m2) = (at[at.len() - 2], at[at.len() - 1]);
                let Some((radius, c)) = extrapolate(
                    a,
                    m1.case.l as Real,
                    m1.compliance,
                    m2.case.l as Real,
                    m2.compliance,
                ) else {
                    continue;
                };
                out.push(Extrapolated {
                    kernel,
                    load,
                    a,
                    l: [m1.case.l, m2.case.l],
                    radius,
                    delta: radius - a,
                    image: c / a.powi(3),
                });
            }
        }
    }
    out
}

/// Runs the ladder, writes `moment_radii.md` and `.json` to `out`; measurements already in
/// `out/moment_radii.json` with an identical case are reused.
pub fn report(out: &Path, full: bool, quiet: bool) -> Result<Vec<Measurement>, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let json = out.join("moment_radii.json");
    let old: Vec<Measurement> = std::fs::read_to_string(&json)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default();
    let write = |ms: &[Measurement]| {
        std::fs::write(&json, serde_json::to_string_pretty(ms).unwrap())
            .map_err(|e| format!("{}: {e}", json.display()))
    };
    let mut ms = Vec::new();
    for case in ladder(full) {
        let key = serde_json::to_string(&case).unwrap_or_default();
        if let Some(m) = old
            .iter()
            .find(|m| serde_json::to_string(&m.case).unwrap_or_default() == key)
        {
            ms.push(m.clone());
            continue;
        }
        let m = measure(&case)?;
        if !quiet {
            eprintln!(
                "{:8} {:8} a = {:5.1} L = {:3}: r = {:.6}, radius {:.5} (delta {:+.5}), {} steps, {:.1} s",
                case.kernel.name(),
                case.load.name(),
                case.a,
                case.l,
                m.compliance,
                m.radius,
                m.delta,
                m.steps,
                m.wall_seconds
            );
        }
        ms.push(m);
        // After every case, so that an interrupted ladder resumes where it stopped.
        write(&ms)?;
    }
    write(&ms)?;
    std::fs::write(out.join("moment_radii.md"), markdown(&ms, full))
        .map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(ms)
}

/// The report's markdown.
pub(crate) fn markdown(ms: &[Measurement], full: bool) -> String {
    let mut s = String::new();
    let tier = if full { "full" } else { "quick" };
    let _ = writeln!(
        s,
        "# Stresslet and rotlet radii of an IBM sphere (`capsule report moment_radii --tier {tier}`)\n"
    );
    let _ = writeln!(
        s,
        "Marker shell (icosphere, markers held) loaded with the traction of a rigid sphere in a straining flow \
         (5 mu E.n) or rotating (3 mu Omega x n) in a periodic box; the markers' interpolated velocities fitted \
         to a linear field give the response; radius = a (imposed/response)^(1/3). tau = {}, Re = U a/nu = {}.\n",
        ms.first().map_or(1.5, |m| m.case.tau),
        ms.first().map_or(1e-3, |m| m.case.re)
    );
    let _ = writeln!(
        s,
        "## The isolated shell: r(L) = r_inf + c/L^3 through the two largest boxes\n"
    );
    let _ = writeln!(
        s,
        "| kernel | load | a | L | radius | delta | delta/a | c/a^3 |\n|---|---|---|---|---|---|---|---|"
    );
    for e in extrapolated(ms) {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {}, {} | {:.4} | {:.4} | {:.4} | {:.3} |",
            e.kernel.name(),
            e.load.name(),
            e.a,
            e.l[0],
            e.l[1],
            e.radius,
            e.delta,
            e.delta / e.a,
            e.image
        );
    }
    let _ = writeln!(
        s,
        "\n## The image law: the isolated radius from the pairs (4a, 6a) and (8a, 12a)\n"
    );
    let _ = writeln!(
        s,
        "Where four boxes were run; `c/a^3` of each pair. A clean L^-3 law gives the same c and radius from both.\n"
    );
    let _ = writeln!(
        s,
        "| kernel | load | a | radius (4a, 6a) | c/a^3 | radius (8a, 12a) | c/a^3 | difference |\n|---|---|---|---|---|---|---|---|"
    );
    for kernel in KernelKind::ALL {
        for load in Load::ALL {
            let mut radii: Vec<Real> = ms
                .iter()
                .filter(|m| m.case.kernel == kernel && m.case.load == load)
                .map(|m| m.case.a)
                .collect();
            radii.sort_by(|a, b| a.partial_cmp(b).unwrap());
            radii.dedup();
            for a in radii {
                let at = |ratio: Real| {
                    ms.iter().find(|m| {
                        m.case.kernel == kernel
                            && m.case.load == load
                            && m.case.a == a
                            && m.case.l == (ratio * a).round() as usize
                    })
                };
                let pair = |r1: Real, r2: Real| {
                    let (m1, m2) = (at(r1)?, at(r2)?);
                    extrapolate(
                        a,
                        m1.case.l as Real,
                        m1.compliance,
                        m2.case.l as Real,
                        m2.compliance,
                    )
                };
                if let (Some((r_small, c_small)), Some((r_large, c_large))) =
                    (pair(4.0, 6.0), pair(8.0, 12.0))
                {
                    let _ = writeln!(
                        s,
                        "| {} | {} | {} | {:.4} | {:.3} | {:.4} | {:.3} | {:+.4} |",
                        kernel.name(),
                        load.name(),
                        a,
                        r_small,
                        c_small / a.powi(3),
                        r_large,
                        c_large / a.powi(3),
                        r_large - r_small
                    );
                }
            }
        }
    }
    let _ = writeln!(s, "\n## Every run\n");
    let _ = writeln!(
        s,
        "| kernel | load | a | level | mean edge | L | steps | compliance | nonlinear | radius | delta | s |\n|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for m in ms {
        let c = &m.case;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.3} | {} | {} | {:.6} | {:.1e} | {:.5} | {:+.5} | {:.1} |",
            c.kernel.name(),
            c.load.name(),
            c.a,
            c.mesh_level,
            m.mean_edge,
            c.l,
            m.steps,
            m.compliance,
            m.nonlinear,
            m.radius,
            m.delta,
            m.wall_seconds
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::super::shell::vertex_areas;
    use super::*;
    use crate::membrane::Mesh;

    /// The tractions carry the moments of the rigid sphere: over the unit icosphere,
    /// Σ A x f = (20/3)π E₀ (strain) and Σ A x × f = 8π Ω₀ (rotation), to the mesh's
    /// quadrature error (level 4: area 0.3 % short of 4π).
    #[test]
    fn tractions_carry_the_rigid_sphere_moments() {
        let mesh = Mesh::icosphere(4, 1.0).unwrap();
        let areas = vertex_areas(&mesh);
        let total: Real = areas.iter().sum();
        let quad = total / (4.0 * std::f64::consts::PI);
        let mut sxy = 0.0;
        let mut tz = 0.0;
        for (v, a) in mesh.vertices.iter().zip(&areas) {
            let n = v / v.norm();
            let fs = unit_traction(Load::Strain, &n) * *a;
            sxy += 0.5 * (v.x * fs.y + v.y * fs.x);
            let fr = unit_traction(Load::Rotation, &n) * *a;
            tz += v.cross(&fr).z;
        }
        let pi = std::f64::consts::PI;
        assert!((sxy / (20.0 / 3.0 * pi) / quad - 1.0).abs() < 1e-3, "{sxy}");
        assert!((tz / (8.0 * pi) / quad - 1.0).abs() < 1e-3, "{tz}");
    }

    /// The least-squares fit recovers a linear field exactly.
    #[test]
    fn fit_recovers_a_linear_field() {
        let mesh = Mesh::icosphere(2, 3.0).unwrap();
        let areas = vertex_areas(&mesh);
        let g = Matrix3::new(0.1, 0.3, -0.2, 0.05, -0.4, 0.7, 0.2, 0.0, 0.3);
        let u0 = Vector3::new(1.0, -2.0, 0.5);
        let u: Vec<Vector3<Real>> = mesh.vertices.iter().map(|r| u0 + g * r).collect();
        let (f0, fg) = fit_linear(&mesh.vertices, &u, &areas).unwrap();
        assert!((f0 - u0).norm() < 1e-12 && (fg - g).norm() < 1e-12);
        assert!((response_of(Load::Strain, &fg) - 0.175).abs() < 1e-12);
        assert!((response_of(Load::Rotation, &fg) - (-0.125)).abs() < 1e-12);
    }

    /// The image law is inverted exactly.
    #[test]
    fn extrapolation_inverts_the_image_law() {
        let (a, r_inf, c) = (4.0, 0.8, 3.0);
        let r = |l: Real| r_inf + c / (l * l * l);
        let (radius, c2) = extrapolate(a, 16.0, r(16.0), 24.0, r(24.0)).unwrap();
        assert!((radius - a / r_inf.cbrt()).abs() < 1e-12 && (c2 - c).abs() < 1e-9);
    }
}
