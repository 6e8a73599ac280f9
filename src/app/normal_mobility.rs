//! `capsule report normal_mobility`: how fast the immersed-boundary shell's shape moves under
//! a membrane's restoring traction, against the continuum (issue 13: the cause of the time
//! scales' resolution error).
//!
//! Why: `reports/recovery_stages/` found that kτ_s and kτ_r fall 14–22 % from a = 4 to 8 at
//! Ca = 0.0125 while D/Ca stays within 2 %, with or without the radius correction: the
//! capsule's linear dynamics is slow at coarse resolution. A shape mode relaxes at a rate set
//! by the membrane's stiffness times the fluid's *mobility* for the mode: the normal velocity
//! the shell gets from a normal traction of the mode's pattern. The drag, stresslet and
//! rotlet radii ([`super::hydrodynamic_radius`], [`super::moment_radii`]) measure loads with a
//! tangential part, whose velocity has a kink at the shell (its normal derivative jumps by
//! the tangential traction over μ) that the kernel's smearing cuts at first order: an offset
//! δ ≈ 0.5 h. A purely normal traction leaves the velocity's normal derivative continuous
//! (only the pressure jumps), so its error is expected at second order — but of what size?
//!
//! Method ([`super::moment_radii`]'s marker shell, held, periodic box, τ = 1.5, Re = 1e-3):
//! the strain load 5μE₀·n split into its normal part 5μ(n·E₀·n)n and its tangential rest; the
//! response is the projection α of the markers' normal velocities on Y = n·E₀·n = 2n_x n_y.
//! A continuum shell of radius a with the same fluid inside and out gives α = (4/7)·rate·a to
//! the normal part (mobility m_2 = 4/35, [`super::moment_radii::drop_mobility_l2`] at λ = 1) and
//! (3/7)·rate·a to the tangential one, so the compliance r = α/(share·rate·a) is 1 for the
//! continuum. The isolated shell's r∞ comes from the boxes 4a and 6a by r(L) = r∞ + c/L³.
//!
//! Two ladders: the convergence ladder (a = 4 … 12, the mesh refined with a so that the mean
//! edge is ≤ 0.7 lattice units), and the shells of the capsule runs the time scales were
//! measured on (1280 triangles at a = 4 … 8 and at a − δ, δ = 0.492 the cosine kernel's drag
//! offset of the radius correction; 5120 at a = 8 and 12.5, `reports/paper_base/`), whose
//! r∞ `reports/normal_mobility/scaling.py` sets beside the capsules' kτ.

use super::hydrodynamic_radius::{level_for, KernelKind};
use super::moment_radii::{extrapolate, measure, Case, Load, Measurement};
use crate::lbm::{rate_of_viscosity, viscosity_of_rate};
use crate::Real;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

use crate::io::RunFolder;

/// Box side for a shell of radius `a`: `ratio`·a, rounded for whole radii; for a radius
/// between nodes rounded up with two nodes to spare (the kernel's reach).
pub fn box_side(a: Real, ratio: Real) -> usize {
    if a.fract() == 0.0 {
        (ratio * a).round() as usize
    } else {
        (ratio * a).ceil() as usize + 2
    }
}

/// One shell: marker radius, mesh level and kernel.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShellSpec {
    /// Marker radius (lattice units).
    pub a: Real,
    /// Icosphere level.
    pub level: u32,
    /// The delta kernel.
    #[serde(default = "cosine")]
    pub kernel: KernelKind,
    /// Relaxation time of the outer fluid.
    #[serde(default = "tau_default")]
    pub tau: Real,
    /// Viscosity ratio λ = μ_inside/μ_outside (the viscosity field about the markers).
    #[serde(default = "unit")]
    pub viscosity_ratio: Real,
    /// s_q, s_m follow the local viscosity ([`Case::follow_rates`]).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub follow_rates: bool,
    /// Half width of the viscosity field's Heaviside ([`Case::heaviside_half_width`]).
    #[serde(
        default = "super::moment_radii::paper_half_width",
        skip_serializing_if = "crate::scene::is_paper_half_width"
    )]
    pub heaviside_half_width: Real,
    /// Where the viscosity jump sits ([`Case::heaviside_shift`]).
    #[serde(default, skip_serializing_if = "crate::scene::is_zero")]
    pub heaviside_shift: Real,
}

fn cosine() -> KernelKind {
    KernelKind::Cosine
}

fn tau_default() -> Real {
    TAU
}

fn unit() -> Real {
    1.0
}

/// The relaxation time of the ladders (the capsule runs' is 2; see [`ratio_shells`]).
pub const TAU: Real = 1.5;

impl ShellSpec {
    /// A shell at τ = [`TAU`] with the same fluid inside and out.
    pub fn new(a: Real, level: u32, kernel: KernelKind) -> ShellSpec {
        ShellSpec {
            a,
            level,
            kernel,
            tau: TAU,
            viscosity_ratio: 1.0,
            follow_rates: false,
            heaviside_half_width: crate::viscosity::HEAVISIDE_HALF_WIDTH,
            heaviside_shift: 0.0,
        }
    }

    /// The same shell at relaxation time `tau` and viscosity ratio `lambda`.
    pub fn with_fluid(self, tau: Real, lambda: Real) -> ShellSpec {
        ShellSpec {
            tau,
            viscosity_ratio: lambda,
            ..self
        }
    }
}

/// The convergence ladder: a = 4, 5, 6, 8 and (full) 12, each with the mesh of mean edge
/// ≤ 0.7.
pub fn convergence_ladder(full: bool) -> Vec<ShellSpec> {
    let radii: &[Real] = if full {
        &[4.0, 5.0, 6.0, 8.0, 12.0]
    } else {
        &[4.0, 8.0]
    };
    radii
        .iter()
        .map(|&a| ShellSpec::new(a, level_for(a, 0.7), KernelKind::Cosine))
        .collect()
}

/// The shells of the capsule runs in `reports/recovery_stages/` (level 3 at a = 4, 5, 6, 8:
/// the cosine kernel at the marker radius a and a − 0.492 of the radius correction, Roma's
/// 3-point kernel at a) and `reports/paper_base/` (cosine, level 4 at a = 8 and 12.5, no
/// correction).
pub fn capsule_shells() -> Vec<ShellSpec> {
    let (cos, roma) = (KernelKind::Cosine, KernelKind::Roma3);
    let shell = ShellSpec::new;
    let corrected = |a| {
        crate::ibm::hydrodynamic::membrane_radius(a, cos.name(), "hydrodynamic")
            .expect("the cosine kernel has a measured offset")
    };
    let mut v = Vec::new();
    for a in [4.0, 5.0, 6.0, 8.0] {
        v.push(shell(a, 3, cos));
        v.push(shell(corrected(a), 3, cos));
        v.push(shell(a, 3, roma));
    }
    v.push(shell(8.0, 4, cos));
    v.push(shell(12.5, 4, cos));
    v
}

/// The convergence ladder's shells ([`convergence_ladder`]) with the viscosity field of a
/// viscosity ratio λ = 0.2 and 5 (the Table 1 ensembles' extremes) about them, at τ = [`TAU`]
/// outside: the lattice's viscosity field (eqs. 2.9–2.10) against the clean interface's l = 2
/// mobility m_2(λ) ([`super::moment_radii::drop_mobility_l2`]).
pub fn ratio_ladder(full: bool) -> Vec<ShellSpec> {
    [0.2, 5.0]
        .into_iter()
        .flat_map(|lambda| {
            convergence_ladder(full)
                .into_iter()
                .map(move |s| s.with_fluid(TAU, lambda))
        })
        .collect()
}

/// The shells of the Table 1 ensembles' capsule runs (`reports/table1/radius_*`: cosine,
/// radius correction, 1280 triangles, a = 5 and 8; `reports/table1/a12.5_one_v_*`: 5120
/// triangles, a = 12.5), at the runs' τ = 2 and each viscosity ratio of the ensembles,
/// V = 0.2, 1, 5: whether the normal mobility's deficit also scales out the resolution
/// error of kτ at V ≠ 1 and with bending or membrane viscosity.
pub fn ratio_shells() -> Vec<ShellSpec> {
    let cos = KernelKind::Cosine;
    let mut v = Vec::new();
    for (a, level) in [(5.0, 3), (8.0, 3), (12.5, 4)] {
        let a_m = crate::ibm::hydrodynamic::membrane_radius(a, cos.name(), "hydrodynamic")
            .expect("the cosine kernel has a measured offset");
        for lambda in [0.2, 1.0, 5.0] {
            v.push(ShellSpec::new(a_m, level, cos).with_fluid(2.0, lambda));
        }
    }
    v
}

/// The a = 5 Table 1 shell (markers at 4.508, 1280 triangles) at V = 1 and 5 and τ = 0.8, 1,
/// 1.5, 2 outside (so 2.0, 3.0, 5.5, 8.0 inside at V = 5): how the held shell's mobility moves
/// with the lattice viscosity, beside the V = 5 capsule's kτ at the same τ.
pub fn tau_shells() -> Vec<ShellSpec> {
    let cos = KernelKind::Cosine;
    let a_m = crate::ibm::hydrodynamic::membrane_radius(5.0, cos.name(), "hydrodynamic")
        .expect("the cosine kernel has a measured offset");
    let mut v = Vec::new();
    for lambda in [1.0, 5.0] {
        for tau in [0.8, 1.0, 1.5, 2.0] {
            v.push(ShellSpec::new(a_m, 3, cos).with_fluid(tau, lambda));
        }
    }
    // The same V = 5 shells with s_q, s_m following the viscosity field (`reports/ghost_rates/`).
    for tau in [0.8, 1.0, 1.5, 2.0] {
        v.push(ShellSpec {
            follow_rates: true,
            ..ShellSpec::new(a_m, 3, cos).with_fluid(tau, 5.0)
        });
    }
    v
}

/// The two-box cases of a shell under `load`.
pub fn cases(shell: ShellSpec, load: Load) -> [Case; 2] {
    [4.0, 6.0].map(|ratio| Case {
        a: shell.a,
        mesh_level: shell.level,
        l: box_side(shell.a, ratio),
        tau: shell.tau,
        kernel: shell.kernel,
        load,
        re: 1e-3,
        viscosity_ratio: shell.viscosity_ratio,
        follow_rates: shell.follow_rates,
        heaviside_half_width: shell.heaviside_half_width,
        heaviside_shift: shell.heaviside_shift,
    })
}

/// The isolated shell's compliance under one load.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Isolated {
    /// The shell.
    pub shell: ShellSpec,
    /// The load ([`Load::Normal`] or [`Load::Tangential`]).
    pub load: Load,
    /// Mean edge of the mesh (lattice units).
    pub mean_edge: Real,
    /// The two boxes' measurements.
    pub boxes: [Measurement; 2],
    /// r∞ of r(L) = r∞ + c/L³ (1 for the continuum).
    pub compliance: Real,
    /// c/a³.
    pub image: Real,
}

/// Measures `shell` under `load` in its two boxes and extrapolates.
pub fn isolated(shell: ShellSpec, load: Load) -> Result<Isolated, String> {
    let [c1, c2] = cases(shell, load);
    let (m1, m2) = (measure(&c1)?, measure(&c2)?);
    let (radius, c) = extrapolate(
        shell.a,
        m1.case.l as Real,
        m1.compliance,
        m2.case.l as Real,
        m2.compliance,
    )
    .ok_or_else(|| format!("a = {}: boxes give no isolated compliance", shell.a))?;
    Ok(Isolated {
        shell,
        load,
        mean_edge: m1.mean_edge,
        compliance: (shell.a / radius).powi(3),
        image: c / shell.a.powi(3),
        boxes: [m1, m2],
    })
}

/// Observed order p of e = 1 − r∞ between two shells, taking the continuum's r = 1 as the
/// limit: e ∝ a^{−p}.
pub fn order(a1: Real, e1: Real, a2: Real, e2: Real) -> Option<Real> {
    (e1 > 0.0 && e2 > 0.0 && a1 != a2).then(|| (e1 / e2).ln() / (a2 / a1).ln())
}

/// Both ladders' results.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct NormalMobility {
    /// The convergence ladder, normal and (full tier) tangential.
    pub convergence: Vec<Isolated>,
    /// The capsule runs' shells, normal load (full tier).
    pub capsules: Vec<Isolated>,
    /// The convergence ladder's shells with a viscosity ratio ([`ratio_ladder`]), normal and
    /// (full tier) tangential load.
    #[serde(default)]
    pub ratio_convergence: Vec<Isolated>,
    /// The Table 1 runs' shells at τ = 2 and V = 0.2, 1, 5, normal and tangential load (full
    /// tier; [`ratio_shells`]).
    #[serde(default)]
    pub ratios: Vec<Isolated>,
    /// The a = 5 shell at V = 1, 5 and four τ, normal and tangential load (full tier;
    /// [`tau_shells`]).
    #[serde(default)]
    pub taus: Vec<Isolated>,
}

/// Runs the ladders and writes `normal_mobility.json` and `.md` to `out`; results already in
/// `out/normal_mobility.json` for the same cases are reused.
pub fn report(out: &Path, full: bool, quiet: bool) -> Result<NormalMobility, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let json = out.join("normal_mobility.json");
    let old: Option<NormalMobility> = std::fs::read_to_string(&json)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let mut known: Vec<Isolated> = old
        .map(|o| {
            o.convergence
                .into_iter()
                .chain(o.capsules)
                .chain(o.ratio_convergence)
                .chain(o.ratios)
                .chain(o.taus)
                .collect()
        })
        .unwrap_or_default();
    let mut result = NormalMobility {
        convergence: Vec::new(),
        capsules: Vec::new(),
        ratio_convergence: Vec::new(),
        ratios: Vec::new(),
        taus: Vec::new(),
    };
    // Each shell once: the capsule shells repeat a = 4 of the convergence ladder.
    let mut get = |shell: ShellSpec, load: Load| -> Result<Isolated, String> {
        let key = serde_json::to_string(&cases(shell, load)).unwrap_or_default();
        if let Some(i) = known.iter().find(|i| {
            serde_json::to_string(&[&i.boxes[0].case, &i.boxes[1].case]).unwrap_or_default() == key
        }) {
            return Ok(i.clone());
        }
        let i = isolated(shell, load)?;
        if !quiet {
            eprintln!(
                "{:10} a = {:6.3} level {}: r = {:.5} (boxes {} {}: {:.5} {:.5}), {:.1} s",
                load.name(),
                shell.a,
                shell.level,
                i.compliance,
                i.boxes[0].case.l,
                i.boxes[1].case.l,
                i.boxes[0].compliance,
                i.boxes[1].compliance,
                i.boxes[0].wall_seconds + i.boxes[1].wall_seconds
            );
        }
        known.push(i.clone());
        Ok(i)
    };
    let loads: &[Load] = if full {
        &[Load::Normal, Load::Tangential]
    } else {
        &[Load::Normal]
    };
    for shell in convergence_ladder(full) {
        for &load in loads {
            result.convergence.push(get(shell, load)?);
        }
    }
    for shell in ratio_ladder(full) {
        for &load in loads {
            result.ratio_convergence.push(get(shell, load)?);
        }
    }
    if full {
        for shell in capsule_shells() {
            result.capsules.push(get(shell, Load::Normal)?);
        }
        for shell in ratio_shells() {
            for load in [Load::Normal, Load::Tangential] {
                result.ratios.push(get(shell, load)?);
            }
        }
        for shell in tau_shells() {
            for load in [Load::Normal, Load::Tangential] {
                result.taus.push(get(shell, load)?);
            }
        }
    }
    std::fs::write(&json, serde_json::to_string_pretty(&result).unwrap())
        .map_err(|e| format!("{}: {e}", json.display()))?;
    std::fs::write(out.join("normal_mobility.md"), markdown(&result, full))
        .map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(result)
}

/// A finished run's time scales scaled by its own marker shell's normal mobility
/// (`capsule mobility`, written to the run folder's `mobility.json`): kτ (continuum, radius a)
/// = kτ (run) · r∞(a_m) · a/a_m, the model `reports/normal_mobility/` tested.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ScaledTimeScales {
    /// The scene's radius a (lattice units).
    pub radius: Real,
    /// The markers' radius a_m (a, or a − δ with the radius correction).
    pub marker_radius: Real,
    /// r∞ of the run's shell (kernel, a_m, mesh level, the run's τ and viscosity ratio V) under
    /// the normal l = 2 load, against the continuum's m_2(V).
    pub r_inf: Real,
    /// r∞ · a/a_m.
    pub factor: Real,
    /// The run's kτ_s (eq. 4.1) and its scaled value, when the fit succeeded.
    pub k_tau_s: Option<[Real; 2]>,
    /// The run's kτ_r (eq. 4.2) and its scaled value, when the fit succeeded.
    pub k_tau_r: Option<[Real; 2]>,
    /// Whether the scaling was tested for a scene like this one, and what was found.
    pub tested: bool,
    /// What the test found for scenes like this one, or why it does not apply.
    pub note: String,
    /// The shell's measurement.
    pub shell: Isolated,
}

/// Whether the scaling was shown to remove kτ_r's resolution error for scenes of this kind,
/// and what was measured (`reports/normal_mobility/`: each run's kτ_r over a = 5 and 8 at
/// 1280 triangles, raw and scaled, as the spread max − min over the mean).
pub fn verdict(ca: Real, v: Real, eta: Real, eb: Real) -> (bool, String) {
    let near = |x: Real, y: Real| (x - y).abs() < 1e-9;
    let kind = format!("Ca = {ca}, V = {v}, eta = {eta}, Eb = {eb}");
    let (tested, found) = if ca > 0.05 {
        (
            false,
            "above Ca = 0.05 it was tested at Ca = 0.2 only (Table 1's ensemble), where the scaled k tau_r spreads as much as or more than the raw one              (V = 1, eta = 0: 1.5 % raw, 12.8 % scaled): the large deformation is not the linear mode",
        )
    } else if eb > 0.0 {
        (
            false,
            "with bending (Eb = 0.025, Table 1's ensemble) the scaling over-corrects: V = 1, eta = 0, a = 5, 8, 12.5              spread 5.7 % raw, 11.1 % scaled (V = 0.2: 8.8 % and 8.2 %)",
        )
    } else if near(v, 1.0) && eta == 0.0 {
        (
            true,
            "holds at V = 1, eta = 0, Eb = 0: the scaled k tau_r does not depend on a or the kernel (Ca = 0.0125,              0.05: spreads 0.2-2.4 % against 8-14 % raw); the scaled k tau_s only at Ca = 0.0125 (at Ca = 0.05 the              raw one is the closer to a-independent)",
        )
    } else if near(v, 0.2) {
        (
            true,
            "holds at V = 0.2, Eb = 0, Ca = 0.05 (eta = 0, 5, 10): scaled k tau_r spreads 0.2-1.0 % against 11-13 % raw;              k tau_s does not scale",
        )
    } else if near(v, 1.0) {
        (
            false,
            "partly at V = 1 with membrane viscosity (eta = 5, 10; Eb = 0, Ca = 0.05): scaled k tau_r spreads 3.6 %              and 4.4 % against 7.8 % and 6.9 % raw",
        )
    } else if near(v, 5.0) {
        (
            false,
            "fails at V = 5 (Eb = 0, Ca = 0.05; eta = 0: 1.1 % raw, 4.4 % scaled), although the shell's mobility              itself converges to the drop's m_2(5) at second order: the viscous interior's resolution error is              elsewhere",
        )
    } else {
        (
            false,
            "untested at this viscosity ratio (tested at V = 0.2, 1 and 5)",
        )
    };
    (
        tested,
        format!("{kind}: {found} (reports/normal_mobility/)"),
    )
}

/// Measures the normal mobility of the marker shell of the finished run in `dir` and scales
/// its time scales (see [`ScaledTimeScales`]); writes `mobility.json` there.
pub fn scale_run(dir: &Path) -> Result<ScaledTimeScales, String> {
    let folder = RunFolder::new(dir);
    let scene = super::run::read_run_scene(&folder)?;
    if !folder.summary().exists() {
        return Err(format!(
            "{}: the run has not finished (no summary.json)",
            dir.display()
        ));
    }
    let summary = folder.read_summary()?;
    let (c, n, p) = (&scene.capsule, &scene.numerics, &scene.physics);
    let ghost = scene.validate().map_err(|e| e.to_string())?.ghost_rates;
    let kernel = KernelKind::ALL
        .into_iter()
        .find(|k| k.name() == n.kernel)
        .ok_or_else(|| format!("numerics.kernel `{}` has no shell measurement", n.kernel))?;
    let a_m = crate::ibm::hydrodynamic::membrane_radius(c.radius, &n.kernel, &n.radius_correction)
        .ok_or_else(|| format!("numerics.radius_correction `{}`", n.radius_correction))?;
    // The shell with the run's ghost rates and Heaviside.
    let shell = isolated(
        ShellSpec {
            follow_rates: ghost == crate::scene::GhostRates::Follow,
            heaviside_half_width: n.heaviside_half_width,
            heaviside_shift: scene.viscosity_shift(),
            ..ShellSpec::new(a_m, c.mesh_level, kernel).with_fluid(n.tau, p.v)
        },
        Load::Normal,
    )?;
    let factor = shell.compliance * c.radius / a_m;
    let k_tau = |fit: &str| summary[fit]["k_tau"].as_f64().map(|t| [t, t * factor]);
    let (tested, note) = verdict(p.ca, p.v, p.eta, p.eb);
    let scaled = ScaledTimeScales {
        radius: c.radius,
        marker_radius: a_m,
        r_inf: shell.compliance,
        factor,
        k_tau_s: k_tau("response_fit"),
        k_tau_r: k_tau("recovery_fit"),
        tested,
        note,
        shell,
    };
    let out = folder.mobility();
    std::fs::write(&out, serde_json::to_string_pretty(&scaled).unwrap())
        .map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(scaled)
}

const LADDER_HEADER: &str = "| load | V | a | level | mean edge | r (4a) | r (6a) | r_inf | 1 - r_inf | order from the previous a | c/a^3 |\n|---|---|---|---|---|---|---|---|---|---|---|";

/// The rows of a ladder table ([`LADDER_HEADER`]), by load, with the observed order of
/// 1 − r∞ from the previous shell of the same load and viscosity ratio.
fn ladder_rows(s: &mut String, ladder: &[Isolated]) {
    for load in [Load::Normal, Load::Tangential] {
        let mut prev: Option<&Isolated> = None;
        for i in ladder.iter().filter(|i| i.load == load) {
            let p = prev
                .filter(|p| p.shell.viscosity_ratio == i.shell.viscosity_ratio)
                .and_then(|p| order(p.shell.a, 1.0 - p.compliance, i.shell.a, 1.0 - i.compliance))
                .map_or("–".to_string(), |p| format!("{p:.2}"));
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {:.3} | {:.5} | {:.5} | {:.5} | {:.4} | {} | {:.3} |",
                load.name(),
                i.shell.viscosity_ratio,
                i.shell.a,
                i.shell.level,
                i.mean_edge,
                i.boxes[0].compliance,
                i.boxes[1].compliance,
                i.compliance,
                1.0 - i.compliance,
                p,
                i.image
            );
            prev = Some(i);
        }
    }
}

fn markdown(r: &NormalMobility, full: bool) -> String {
    let mut s = String::new();
    let tier = if full { "full" } else { "quick" };
    let _ = writeln!(
        s,
        "# Normal mobility of the IBM shell (`capsule report normal_mobility --tier {tier}`)\n"
    );
    let _ = writeln!(
        s,
        "Marker shell (markers held; cosine kernel unless named, periodic boxes 4a and 6a, tau = 1.5, Re = 1e-3) loaded with \
         the normal part 5 mu (n.E.n) n or the tangential part of the strain traction 5 mu E.n; compliance r = \
         the markers' normal velocity projected on n.E.n over the continuum shell's (4/7 and 3/7 of rate a). \
         r = 1 for the continuum; r_inf from r(L) = r_inf + c/L^3.\n"
    );
    let _ = writeln!(s, "## Convergence ladder (mean edge <= 0.7)\n");
    let _ = writeln!(s, "{LADDER_HEADER}");
    ladder_rows(&mut s, &r.convergence);
    if !r.capsules.is_empty() {
        let _ = writeln!(
            s,
            "\n## The capsule runs' shells (normal load)\n\n| kernel | a (markers) | level | mean edge | r_inf | 1 - r_inf | c/a^3 |\n|---|---|---|---|---|---|---|"
        );
        for i in &r.capsules {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.3} | {:.5} | {:.4} | {:.3} |",
                i.shell.kernel.name(),
                i.shell.a,
                i.shell.level,
                i.mean_edge,
                i.compliance,
                1.0 - i.compliance,
                i.image
            );
        }
    }
    const RATIO_NOTE: &str = "Viscosity field of eqs. 2.9-2.10 about the markers (mu inside = V mu outside); the \
        continuum reference is the clean interface's u.n per unit rate and a: 5 m_2(V) = 50(V+1)/((2V+3)(19V+16)) for \
        the normal part, t(V) = 15(3V+2)/((2V+3)(19V+16)) for the tangential part (reports/normal_mobility/lamb.py).";
    if !r.ratio_convergence.is_empty() {
        let _ = writeln!(
            s,
            "\n## Convergence ladder with a viscosity ratio (tau = 1.5 outside)\n\n{RATIO_NOTE}\n\n{LADDER_HEADER}"
        );
        ladder_rows(&mut s, &r.ratio_convergence);
    }
    if !r.ratios.is_empty() {
        let _ = writeln!(
            s,
            "\n## The Table 1 runs' shells at their tau = 2, with the viscosity ratio\n\n{RATIO_NOTE}\n\n\
             | load | V | continuum u.n | a (markers) | level | mean edge | r (4a) | r (6a) | r_inf | 1 - r_inf | c/a^3 |\n|---|---|---|---|---|---|---|---|---|---|---|"
        );
        for load in [Load::Normal, Load::Tangential] {
            for i in r.ratios.iter().filter(|i| i.load == load) {
                let _ = writeln!(
                    s,
                    "| {} | {} | {:.5} | {:.3} | {} | {:.3} | {:.5} | {:.5} | {:.5} | {:.4} | {:.3} |",
                    load.name(),
                    i.shell.viscosity_ratio,
                    super::moment_radii::normal_share(load, i.shell.viscosity_ratio),
                    i.shell.a,
                    i.shell.level,
                    i.mean_edge,
                    i.boxes[0].compliance,
                    i.boxes[1].compliance,
                    i.compliance,
                    1.0 - i.compliance,
                    i.image
                );
            }
        }
    }
    if !r.taus.is_empty() {
        let _ = writeln!(
            s,
            "\n## The a = 5 Table 1 shell at four tau (markers at 4.508, level 3)\n\n{RATIO_NOTE}\n\n\
             MRT ghost rates: `paper` (fixed s_q = 1.2, s_m = 1.98) or `follow` (s_q, s_m per \
             cell holding the outer Lambda, `numerics.ghost_rates = \"follow\"`; `reports/ghost_rates/`).\n\n\
             | load | V | tau outside | tau inside | ghost rates | r (4a) | r (6a) | r_inf | 1 - r_inf |\n|---|---|---|---|---|---|---|---|---|"
        );
        for load in [Load::Normal, Load::Tangential] {
            for i in r.taus.iter().filter(|i| i.load == load) {
                let nu_in = i.shell.viscosity_ratio * viscosity_of_rate(1.0 / i.shell.tau);
                let tau_in = 1.0 / rate_of_viscosity(nu_in);
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {:.1} | {} | {:.5} | {:.5} | {:.5} | {:.4} |",
                    load.name(),
                    i.shell.viscosity_ratio,
                    i.shell.tau,
                    tau_in,
                    if i.shell.follow_rates {
                        "follow"
                    } else {
                        "paper"
                    },
                    i.boxes[0].compliance,
                    i.boxes[1].compliance,
                    i.compliance,
                    1.0 - i.compliance
                );
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boxes_hold_the_shell_and_orders_invert_a_power_law() {
        assert_eq!(box_side(4.0, 4.0), 16);
        assert_eq!(box_side(3.508, 4.0), 17);
        let e = |a: Real| 5.0 * a.powf(-2.0);
        assert!((order(4.0, e(4.0), 8.0, e(8.0)).unwrap() - 2.0).abs() < 1e-12);
        assert!(order(4.0, -0.1, 8.0, 0.01).is_none());
    }

    #[test]
    fn the_verdict_follows_the_measured_kinds() {
        let holds = |ca, v, eta, eb| verdict(ca, v, eta, eb).0;
        assert!(holds(0.05, 1.0, 0.0, 0.0) && holds(0.0125, 1.0, 0.0, 0.0));
        assert!(holds(0.05, 0.2, 0.0, 0.0) && holds(0.05, 0.2, 10.0, 0.0));
        assert!(!holds(0.05, 5.0, 0.0, 0.0), "V = 5");
        assert!(!holds(0.05, 1.0, 5.0, 0.0), "membrane viscosity at V = 1");
        assert!(!holds(0.05, 1.0, 0.0, 0.025), "bending");
        assert!(!holds(0.2, 1.0, 0.0, 0.0), "Ca = 0.2");
        assert!(!holds(0.05, 2.0, 0.0, 0.0), "an untested ratio");
        assert!(verdict(0.05, 2.0, 0.0, 0.0).1.contains("untested"));
    }

    #[test]
    fn the_drop_mobility_is_the_equal_viscosity_one_at_ratio_one() {
        use crate::app::moment_radii::drop_mobility_l2;
        assert!((drop_mobility_l2(1.0) - 4.0 / 35.0).abs() < 1e-15);
        // A rigid interior stops the interface; an inviscid one (a bubble) moves it at 10/48.
        assert!(drop_mobility_l2(1e9) < 1e-8);
        assert!((drop_mobility_l2(0.0) - 10.0 / 48.0).abs() < 1e-15);
        // The two parts of the strain load add up to its 5/(2λ+3); 3/7 tangential at λ = 1.
        use crate::app::moment_radii::drop_tangential_l2;
        assert!((drop_tangential_l2(1.0) - 3.0 / 7.0).abs() < 1e-15);
        for lambda in [0.0, 0.2, 1.0, 5.0, 100.0] {
            let sum = 5.0 * drop_mobility_l2(lambda) + drop_tangential_l2(lambda);
            assert!(
                (sum - 5.0 / (2.0 * lambda + 3.0)).abs() < 1e-14,
                "lambda {lambda}"
            );
        }
    }
}
