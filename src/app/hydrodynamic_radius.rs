//! `capsule report hydrodynamic_radius`: the hydrodynamic radius a_h of an immersed-boundary
//! sphere, measured without any capsule answer (issue 13, item 1).
//!
//! Hypothesis (Krüger, Varnik & Raabe 2011, Comput. Math. Appl. 61:3485): the discrete delta
//! function smears the membrane's force over its support, so the immersed body is
//! hydrodynamically larger than its marker surface, a_h = a + δ with δ a fraction of h that
//! depends on the kernel and not on a.
//!
//! Method (the mobility problem): a shell of marker points (the icosphere of
//! [`Mesh::icosphere`], the capsule's mesh) in a fully periodic box of side L (a simple cubic
//! array of spheres), loaded with a uniform traction F/area (the exact surface traction of a
//! translating rigid sphere in Stokes flow), spread with the kernel (eq. 2.8), with the back
//! force −F/L³ on every node so that the box carries no net force. The markers are not held:
//! the shell's velocity V is the area-weighted mean of the velocities interpolated at the
//! markers (eq. 2.6, u = (j + F/2)/ρ: the velocity a membrane moves with), and the spread of
//! the marker velocities about it says how far the shell is from a rigid translation. (A held
//! sphere with feedback forcing was tried first and dropped: with markers denser than the
//! lattice, no slip at every marker is ill-conditioned and the sphere's velocity still drifted
//! after 5e4 steps; `reports/hydrodynamic_radius/README.md`.)
//!
//! Reference: Stokes drag of a simple cubic array, F = 6πμ a_h U K(φ), φ = (4π/3)(a_h/L)³,
//! with Sangani & Acrivos (1982, Int. J. Multiphase Flow 8:343) extending Hasimoto (1959,
//! J. Fluid Mech. 5:317):
//! 1/K = 1 − 1.7601 χ + χ³ − 1.5593 χ⁶ + 3.9799 χ⁸ − 3.0734 χ¹⁰, χ = φ^(1/3).
//! (1.7601 χ = 2.837297 a/L, Hasimoto's point-force coefficient.) The series is checked
//! against the integral-equation values of Zick & Homsy (1982, J. Fluid Mech. 115:13,
//! Table 2) in the unit tests: within 0.06 % up to χ = 0.5, so boxes of L ≥ 4a are used.
//! Solving F/(6πμU) = a_h K(a_h/L) for a_h gives the hydrodynamic radius.
//!
//! Why this method and not the torque in shear (method (b) of the issue): the periodic box
//! has no walls, so the only correction is Hasimoto's, known in closed form and checked by
//! varying L; the drag is the imposed force, so only one number (V) has to converge. Stokes regime: the body force is chosen for a Reynolds number Re = U a/ν (given
//! per case, 1e-3 by default), and the linearity is checked by a run at 10× the force.

use super::shell::{run_until_steady, Shell};
use crate::analysis::convergence::{bisect, fit_line};
use crate::ibm::{Cosine4, DeltaKernel, Peskin4, Roma3};
use crate::lbm::{viscosity_of_rate, Boundary, Dims, Lattice, LatticeParams};
use crate::Real;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// The delta kernels compared (the capsule runs use the first two).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum KernelKind {
    /// The paper's 4-point cosine kernel (eq. 2.5).
    Cosine,
    /// Peskin's standard 4-point kernel (Peskin 2002).
    Peskin4,
    /// The 3-point kernel of Roma, Peskin & Berger (1999).
    Roma3,
}

impl KernelKind {
    /// Every kernel the study measures, in report order.
    pub const ALL: [KernelKind; 3] = [KernelKind::Cosine, KernelKind::Peskin4, KernelKind::Roma3];
    /// The kernel's name in reports: `cosine`, `peskin4` or `roma3`.
    pub fn name(self) -> &'static str {
        match self {
            KernelKind::Cosine => "cosine",
            KernelKind::Peskin4 => "peskin4",
            KernelKind::Roma3 => "roma3",
        }
    }
}

/// One measurement's set-up.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Case {
    /// Marker radius a (lattice units): the icosphere's vertices lie at distance a.
    pub a: Real,
    /// Icosphere level of the marker mesh (20·4^level triangles).
    pub mesh_level: u32,
    /// Box side L (nodes; periodic in x, y, z).
    pub l: usize,
    /// Relaxation time τ of the fluid.
    pub tau: Real,
    /// The delta kernel that spreads and interpolates.
    pub kernel: KernelKind,
    /// Sphere centre relative to the box's central node (i.e. sub-grid position).
    pub offset: [Real; 3],
    /// Target Reynolds number U a / ν of the driven flow (sets g).
    pub re: Real,
}

/// One measured hydrodynamic radius.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Measurement {
    /// The set-up measured.
    pub case: Case,
    pub(crate) markers: usize,
    /// Mean edge length of the marker mesh (lattice units).
    pub(crate) mean_edge: Real,
    /// Lattice steps run until V converged.
    pub steps: u64,
    /// Back force per node, F/L³.
    pub g: Real,
    /// The force F on the sphere (uniform traction over the shell).
    pub drag: Real,
    /// Largest deviation of a marker's velocity from the shell's mean, relative to it (how
    /// far the uniform traction is from moving the shell rigidly).
    pub(crate) nonrigid: Real,
    /// Mean velocity of the box (zero up to round-off).
    pub(crate) u_mean: Real,
    /// The shell's velocity V (area-weighted mean of the interpolated marker velocities).
    pub(crate) v_sphere: Real,
    /// Change of V over the last check interval, relative to V.
    pub(crate) last_change: Real,
    /// Measured Re = U a / ν.
    pub re: Real,
    /// The hydrodynamic radius in this box (lattice units): F/(6πμV) = a_h K(a_h/L) solved
    /// for a_h.
    pub a_h: Real,
    /// a_h − a.
    pub delta: Real,
    /// Wall seconds of the measurement.
    pub wall_seconds: Real,
}

/// 1/K of a simple cubic array of spheres at volume fraction φ: Sangani & Acrivos (1982)
/// eq. (39) coefficients, the first three terms Hasimoto's (1959).
pub(crate) fn inverse_drag_factor(phi: Real) -> Real {
    let x = phi.cbrt();
    1.0 - 1.7601 * x + x.powi(3) - 1.5593 * x.powi(6) + 3.9799 * x.powi(8) - 3.0734 * x.powi(10)
}

/// Drag of a sphere of radius `a` in a simple cubic array of period `l`, per unit 6πμU:
/// a K(φ).
pub(crate) fn reduced_drag(a: Real, l: Real) -> Real {
    let phi = 4.0 / 3.0 * PI * (a / l).powi(3);
    a / inverse_drag_factor(phi)
}

/// The radius whose periodic-array Stokes drag is `f_reduced` = F/(6πμU) in a box of side
/// `l` (bisection; the reduced drag increases with a for a/L < 0.4).
pub fn radius_of_drag(f_reduced: Real, l: Real) -> Option<Real> {
    let (mut lo, mut hi) = (1e-6 * l, 0.35 * l);
    if !(reduced_drag(lo, l) <= f_reduced && reduced_drag(hi, l) >= f_reduced) {
        return None;
    }
    for _ in 0..200 {
        let m = 0.5 * (lo + hi);
        if reduced_drag(m, l) < f_reduced {
            lo = m;
        } else {
            hi = m;
        }
    }
    Some(0.5 * (lo + hi))
}

/// Measures the hydrodynamic radius of one case (see the module docs).
pub fn measure(case: &Case) -> Result<Measurement, String> {
    match case.kernel {
        KernelKind::Cosine => measure_with::<Cosine4>(case),
        KernelKind::Peskin4 => measure_with::<Peskin4>(case),
        KernelKind::Roma3 => measure_with::<Roma3>(case),
    }
}

fn measure_with<K: DeltaKernel>(case: &Case) -> Result<Measurement, String> {
    let start = Instant::now();
    let l = case.l;
    let lr = l as Real;
    let mut shell = Shell::new(case.mesh_level, case.a, l, case.offset)?;
    let n = shell.areas.len();
    let params = LatticeParams::new(Dims::new(l, l, l), case.tau, Boundary::Periodic);
    let mut lat = Lattice::new(params).map_err(|e| e.to_string())?;
    let nu = viscosity_of_rate(1.0 / case.tau);
    let mu = nu; // ρ = 1
                 // Force for the target Re: F = 6πμ a V K(a/L).
    let v_target = case.re * nu / case.a;
    let drag = 6.0 * PI * mu * v_target * reduced_drag(case.a, lr);
    let cells = (l * l * l) as Real;
    let g = drag / cells;

    // The uniform traction F/(area) on the shell (the exact traction of a translating rigid
    // sphere in Stokes flow), spread once with eq. 2.8, and the uniform back force −F/L³ on
    // every node (the mean pressure gradient of the sedimenting array): the total force is
    // zero, so the mean velocity stays zero.
    let forces: Vec<Vector3<Real>> = shell
        .areas
        .iter()
        .map(|ac| Vector3::new(drag * ac / shell.total_area, 0.0, 0.0))
        .collect();
    lat.force_mut()[0].iter_mut().for_each(|v| *v = -g);
    shell.add_forces::<K>(&mut lat, &forces);
    let mut vel = vec![Vector3::zeros(); n];
    let mut v_sphere = 0.0;
    // Eq. 2.6: the velocity the membrane would move with, u = (j + F/2)/ρ, averaged over the
    // shell with the vertex areas, until it stops changing.
    let (steps, last_change) = run_until_steady(&mut lat, |lat, _| {
        shell.velocities::<K>(lat, &mut vel);
        v_sphere = vel
            .iter()
            .zip(&shell.areas)
            .map(|(v, a)| v.x * a)
            .sum::<Real>()
            / shell.total_area;
        Ok(v_sphere)
    })
    .map_err(|e| format!("a = {}, L = {l}, {}: {e}", case.a, case.kernel.name()))?;
    // The mean velocity is zero by momentum conservation; the sphere's velocity is taken
    // relative to it (round-off only).
    let p = lat.total_momentum();
    let u_mean = p[0] / lat.total_mass();
    let v_rel = v_sphere - u_mean;
    // Spread of the marker velocities about their mean: how far from a rigid translation.
    let spread = vel
        .iter()
        .map(|v| ((v.x - v_sphere).powi(2) + v.y * v.y + v.z * v.z).sqrt())
        .fold(0.0, Real::max)
        / v_rel;
    let a_h = radius_of_drag(drag / (6.0 * PI * mu * v_rel), lr)
        .ok_or_else(|| format!("a = {}, L = {l}: drag outside the series' range", case.a))?;
    Ok(Measurement {
        case: case.clone(),
        markers: n,
        mean_edge: shell.mean_edge,
        steps,
        g,
        drag,
        nonrigid: spread,
        u_mean,
        v_sphere: v_rel,
        last_change,
        re: v_rel * case.a / nu,
        a_h,
        delta: a_h - case.a,
        wall_seconds: start.elapsed().as_secs_f64(),
    })
}

/// The smallest icosphere level whose mean edge is at most `max_edge` (lattice units).
pub fn level_for(a: Real, max_edge: Real) -> u32 {
    // Level 0's mean edge is 1.0515 a; each level halves it (to within 2 %).
    let mut level = 0;
    while level < crate::membrane::mesh::MAX_LEVEL
        && 1.0515 * a / (1u32 << level) as Real > max_edge
    {
        level += 1;
    }
    level
}

/// Sub-grid positions of the centre used for the scatter: on a node, on a cell centre, and
/// a generic point.
pub const OFFSETS: [[Real; 3]; 3] = [[0.0, 0.0, 0.0], [0.5, 0.5, 0.5], [0.23, 0.41, 0.07]];

/// Box sizes of each radius. The isolated sphere is extrapolated from the two largest: at
/// a = 4 the pair (16, 24) is 0.0075 above the value the pairs (32, 48) and (48, 64) agree on
/// to 2e-4, the pair (24, 32) 0.0014 above; so boxes of 6a and 8a where affordable (a 96³
/// box costs ~10 min here).
pub fn boxes(a: Real) -> Vec<usize> {
    let ratios: &[Real] = match a as u32 {
        0..=4 => &[4.0, 6.0, 8.0, 12.0],
        5..=8 => &[4.0, 6.0, 8.0],
        _ => &[4.0, 6.0],
    };
    ratios.iter().map(|r| (r * a).round() as usize).collect()
}

/// The radii each kernel is run at in the full tier (the Roma and Peskin kernels stop
/// earlier: cost).
fn radii(kernel: KernelKind, full: bool) -> &'static [Real] {
    match (full, kernel) {
        (false, _) => &[4.0],
        (true, KernelKind::Cosine) => &[4.0, 6.0, 8.0, 12.0, 16.0],
        (true, KernelKind::Peskin4) => &[4.0, 6.0, 8.0, 12.0],
        (true, KernelKind::Roma3) => &[4.0, 6.0, 8.0],
    }
}

/// The cases of the report, cheapest first (so an interrupted ladder has every kernel's small
/// radii): `quick` is a = 4 only.
pub fn ladder(full: bool) -> Vec<Case> {
    let mut cases = Vec::new();
    for &kernel in &KernelKind::ALL {
        for &a in radii(kernel, full) {
            let level = level_for(a, 0.7);
            for (i, l) in boxes(a).into_iter().enumerate() {
                // The sub-grid scatter at the smallest box and a ≤ 8.
                let offsets: &[[Real; 3]] = if i == 0 && a <= 8.0 {
                    &OFFSETS
                } else {
                    &OFFSETS[..1]
                };
                for &offset in offsets {
                    cases.push(Case {
                        a,
                        mesh_level: level,
                        l,
                        tau: 1.5,
                        kernel,
                        offset,
                        re: 1e-3,
                    });
                }
            }
        }
    }
    cases.sort_by_key(|c| c.l);
    cases
}

/// The reduced mobility M = 6πμV/F of a measurement.
pub fn mobility(m: &Measurement) -> Real {
    let mu = viscosity_of_rate(1.0 / m.case.tau);
    6.0 * PI * mu * m.v_sphere / m.drag
}

/// The hydrodynamic radius of the isolated sphere from two box sizes. The rigid-sphere series
/// fixes the point-force image term (2.837297/L, universal: any body with force F sees the
/// same image Stokeslets) but not the O(φ) term, which depends on the body's size seen by the
/// images (measured at a = 4, cosine, L = 16–48: a free fit of M = A − B/L + C/L³ gives
/// B = 2.833–2.836 and C = 0.87–0.88 of the rigid sphere's (4π/3)a_h²). So the model is
/// M(L) = (1/K(a_h/L))/a_h + c/L³, solved for a_h and c from (L₁, M₁), (L₂, M₂).
pub fn extrapolate(l1: Real, m1: Real, l2: Real, m2: Real) -> Option<(Real, Real)> {
    let series = |a: Real, l: Real| inverse_drag_factor(4.0 / 3.0 * PI * (a / l).powi(3)) / a;
    let resid = |a: Real| {
        let c = (m1 - series(a, l1)) * l1.powi(3);
        m2 - series(a, l2) - c / l2.powi(3)
    };
    // Bracket around the single-box radius.
    let a0 = radius_of_drag(1.0 / m2, l2)?;
    let a = bisect(resid, 0.5 * a0, 1.5 * a0)?;
    Some((a, (m1 - series(a, l1)) * l1.powi(3)))
}

/// The unbounded hydrodynamic radius of one kernel and radius: extrapolated from the two
/// box sizes at the centred offset.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Extrapolated {
    /// The kernel.
    pub kernel: KernelKind,
    /// The marker radius a (lattice units).
    pub a: Real,
    pub(crate) l: [usize; 2],
    /// The isolated sphere's hydrodynamic radius (lattice units), from [`extrapolate`].
    pub a_h: Real,
    pub(crate) delta: Real,
    /// c / ((4π/3) a_h²): the O(φ) image term relative to a rigid sphere's.
    pub(crate) phi_term: Real,
    /// Spread (max − min) of the single-box δ over the sub-grid offsets at the smaller box.
    pub(crate) offset_spread: Option<Real>,
}

/// The isolated sphere's radius of every (kernel, a) with measurements in two or more box
/// sizes at the centred offset, from the two largest boxes.
pub fn extrapolated(ms: &[Measurement]) -> Vec<Extrapolated> {
    let mut out = Vec::new();
    for k in KernelKind::ALL {
        let mut radii: Vec<Real> = ms
            .iter()
            .filter(|m| m.case.kernel == k)
            .map(|m| m.case.a)
            .collect();
        radii.sort_by(|a, b| a.partial_cmp(b).unwrap());
        radii.dedup();
        for a in radii {
            let centred: Vec<&Measurement> = ms
                .iter()
                .filter(|m| m.case.kernel == k && m.case.a == a && m.case.offset == OFFSETS[0])
                .collect();
            let mut ls: Vec<usize> = centred.iter().map(|m| m.case.l).collect();
            ls.sort();
            ls.dedup();
            if ls.len() < 2 {
                continue;
            }
            let (l1, l2) = (ls[ls.len() - 2], ls[ls.len() - 1]);
            let m_at = |l: usize| mobility(centred.iter().find(|m| m.case.l == l).unwrap());
            let Some((a_h, c)) = extrapolate(l1 as Real, m_at(l1), l2 as Real, m_at(l2)) else {
                continue;
            };
            let at_small: Vec<Real> = ms
                .iter()
                .filter(|m| m.case.kernel == k && m.case.a == a && m.case.l == ls[0])
                .map(|m| m.delta)
                .collect();
            let offset_spread = (at_small.len() > 1).then(|| {
                at_small.iter().cloned().fold(Real::NEG_INFINITY, Real::max)
                    - at_small.iter().cloned().fold(Real::INFINITY, Real::min)
            });
            out.push(Extrapolated {
                kernel: k,
                a,
                l: [l1, l2],
                a_h,
                delta: a_h - a,
                phi_term: c / (4.0 / 3.0 * PI * a_h * a_h),
                offset_spread,
            });
        }
    }
    out
}

/// Runs the ladder, writes `hydrodynamic_radius.md` and `.json` to `out`. Measurements
/// already in `out/hydrodynamic_radius.json` with an identical case are reused.
pub fn report(out: &Path, full: bool, quiet: bool) -> Result<Vec<Measurement>, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let json = out.join("hydrodynamic_radius.json");
    let old: Vec<Measurement> = std::fs::read_to_string(&json)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default();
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
                "{:8} a = {:5.1} L = {:3} level {} offset {:?}: a_h = {:.5}, delta = {:+.5} ({} steps, {:.1} s)",
                case.kernel.name(),
                case.a,
                case.l,
                case.mesh_level,
                case.offset,
                m.a_h,
                m.delta,
                m.steps,
                m.wall_seconds
            );
        }
        ms.push(m);
        // Written after every case, so an interrupted ladder resumes where it stopped.
        std::fs::write(&json, serde_json::to_string_pretty(&ms).unwrap())
            .map_err(|e| format!("{}: {e}", json.display()))?;
    }
    std::fs::write(&json, serde_json::to_string_pretty(&ms).unwrap())
        .map_err(|e| format!("{}: {e}", json.display()))?;
    let md = markdown(&ms, full);
    std::fs::write(out.join("hydrodynamic_radius.md"), md)
        .map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(ms)
}

/// The report's markdown from a set of measurements.
pub(crate) fn markdown(ms: &[Measurement], full: bool) -> String {
    let mut s = String::new();
    let tier = if full { "full" } else { "quick" };
    let _ = writeln!(
        s,
        "# Hydrodynamic radius of an IBM sphere (`capsule report hydrodynamic_radius --tier {tier}`)\n"
    );
    let _ = writeln!(
        s,
        "Marker shell (icosphere) loaded with a uniform traction in a periodic box with the uniform back force -F/L^3; \
         the shell's interpolated velocity V gives a_h from the Sangani & Acrivos (1982) periodic-array drag. \
         tau = {}, Re = V a/nu as listed.\n",
        ms.first().map_or(1.5, |m| m.case.tau)
    );
    let ex = extrapolated(ms);
    let _ = writeln!(
        s,
        "## delta = a_h - a (lattice units), the isolated sphere: extrapolated from two boxes (L listed)\n"
    );
    let _ = writeln!(
        s,
        "The model M(L) = (1/K(a_h/L))/a_h + c/L^3 (see `extrapolate`); `phi term` is c against a rigid sphere's \
         (4 pi/3) a_h^2; `offset spread` the max - min of the single-box delta over the three sub-grid centres \
         at the smaller box.\n"
    );
    let _ = writeln!(s, "| kernel | a | L | a_h | delta | delta/a | phi term | offset spread |\n|---|---|---|---|---|---|---|---|");
    for e in &ex {
        let _ = writeln!(
            s,
            "| {} | {} | {}, {} | {:.4} | {:.4} | {:.4} | {:.3} | {} |",
            e.kernel.name(),
            e.a,
            e.l[0],
            e.l[1],
            e.a_h,
            e.delta,
            e.delta / e.a,
            e.phi_term,
            e.offset_spread.map_or("-".into(), |x| format!("{x:.4}"))
        );
    }
    let _ = writeln!(
        s,
        "\n## Least-squares line a_h = s a + delta_0 through the extrapolated radii\n"
    );
    let _ = writeln!(
        s,
        "s = 1 is a length-scale offset, delta_0 = 0 a relative one.\n"
    );
    let _ = writeln!(s, "| kernel | radii | s | delta_0 |\n|---|---|---|---|");
    for k in KernelKind::ALL {
        let pts: Vec<(Real, Real)> = ex
            .iter()
            .filter(|e| e.kernel == k)
            .map(|e| (e.a, e.a_h))
            .collect();
        if let Some((sl, d0)) = fit_line(&pts) {
            let _ = writeln!(
                s,
                "| {} | {} | {:.4} | {:.4} |",
                k.name(),
                pts.len(),
                sl,
                d0
            );
        }
    }
    let _ = writeln!(s, "\n## Every run\n");
    let _ = writeln!(
        s,
        "| kernel | a | level | mean edge | L | offset | steps | Re | nonrigid | a_h | delta | s |\n|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for m in ms {
        let c = &m.case;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.3} | {} | {:?} | {} | {:.2e} | {:.1e} | {:.5} | {:+.5} | {:.1} |",
            c.kernel.name(),
            c.a,
            c.mesh_level,
            m.mean_edge,
            c.l,
            c.offset,
            m.steps,
            m.re,
            m.nonrigid,
            m.a_h,
            m.delta,
            m.wall_seconds
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::membrane::Mesh;

    #[test]
    fn series_matches_zick_homsy() {
        // Zick & Homsy (1982) Table 2, simple cubic array: K at φ = 0.027, 0.064, 0.125
        // (given to 4 digits). Measured deviations 1.5e-4, 4e-5 and 6.0e-4: the O(χ¹¹)
        // truncation grows to 6e-4 at χ = 0.5; the bound is that with the table's rounding.
        for (phi, k) in [(0.027, 2.008), (0.064, 2.810), (0.125, 4.292)] {
            let kk = 1.0 / inverse_drag_factor(phi);
            assert!(((kk - k) / k).abs() < 7e-4, "phi = {phi}: K = {kk} vs {k}");
        }
        // Hasimoto's point-force coefficient: 1.7601 χ = 2.8373 a/L.
        let chi_per_a = (4.0 * PI / 3.0_f64).cbrt();
        assert!((1.7601 * chi_per_a - 2.837297).abs() < 1e-4);
    }

    #[test]
    fn radius_of_drag_inverts_the_drag() {
        for (a, l) in [(4.0, 16.0), (4.3, 24.0), (16.5, 64.0)] {
            let r = radius_of_drag(reduced_drag(a, l), l).unwrap();
            assert!((r - a).abs() < 1e-9);
        }
    }

    #[test]
    fn extrapolation_recovers_a_modified_phi_term() {
        // Synthetic mobilities with the series at a_h = 4.5 plus c/L³: both come back.
        let series = |a: Real, l: Real| inverse_drag_factor(4.0 / 3.0 * PI * (a / l).powi(3)) / a;
        let c = -10.0;
        let m = |l: Real| series(4.5, l) + c / l.powi(3);
        let (a, cc) = extrapolate(16.0, m(16.0), 24.0, m(24.0)).unwrap();
        assert!((a - 4.5).abs() < 1e-9 && (cc - c).abs() < 1e-6, "{a} {cc}");
    }

    #[test]
    fn levels_keep_edges_below_the_bound() {
        for a in [4.0, 6.0, 8.0, 12.0, 16.0] {
            let level = level_for(a, 0.7);
            let m = Mesh::icosphere(level, a).unwrap();
            let t = m.triangles[0];
            let e = (m.vertices[t[0] as usize] - m.vertices[t[1] as usize]).norm();
            assert!(e < 0.8, "a = {a}: level {level}, edge {e}");
        }
    }
}
