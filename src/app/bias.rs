//! `capsule report bias`: where the elastic capsule's deformation differs from the published
//! boundary-integral answer, and what the immersed boundary's radius correction does about it
//! (issue 13, items 2 and 3).
//!
//! Three groups of runs, all of the paper's base capsule (neo-Hookean, V = 1, η = 0, Eb = 0,
//! the paper's box 10a × 10a × 8a, τ = 2, Re = 0.05):
//!
//! - **Error budget** at one radius (full tier a = 8): from the corrected base, each knob
//!   turned alone: the walls twice as far (H = 20a), the periodic images 1.5× as far in x and z,
//!   Re halved, τ, Peskin's kernel, one mesh level finer; and the paper's method (no
//!   correction). Each knob with a limit is extrapolated to it (walls and images as
//!   (a/L)³, the decay of a stresslet's reflected velocity gradient; inertia as O(Re); the mesh
//!   as O(edge²)); the finite lattice as the Richardson limit in 1/a of the corrected D over
//!   the three largest radii of the radius ladder. Their sum is set against the total
//!   difference from Ramanujan & Pozrikidis (1998) and the remainder named.
//! - **Capillary ladder** at the budget radius, with and without the correction: D against
//!   R&P 1998 at Ca = 0.025–0.2 (at the last strain R&P report, up to the stop) and the
//!   small-deformation limit D/Ca → 25/4 (Barthès-Biesel), extrapolated to Ca → 0 from
//!   Ca = 0.0125 and 0.025 (D/Ca is linear in Ca at small Ca).
//! - **Radius ladder** a = 4, 5, 6, 8 at Ca = 0.05 with recovery, with and without the
//!   correction: D, θ, kτ_s, kτ_r and their Richardson limits in 1/a.
//!
//! The correction's number δ comes from `capsule report hydrodynamic_radius` (no capsule
//! answer); see [`crate::ibm::hydrodynamic`].

use crate::analysis::convergence::richardson;
use crate::app::ensemble::{self, Member, Status};
use crate::io::{timeseries, RunFolder};
use crate::report::reference;
use crate::Real;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// Digitisation error of the published curves in D (`reference-data/README.md`).
pub(crate) const DIGITISATION: Real = 0.005;

/// One run of the study.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BiasRun {
    /// The run's name in `runs/`.
    pub label: String,
    pub(crate) radius: Real,
    pub(crate) mesh_level: u32,
    pub(crate) ca: Real,
    pub(crate) tau: Real,
    pub(crate) re: Real,
    /// `none` (the paper's) or `hydrodynamic`.
    pub correction: String,
    pub(crate) kernel: String,
    pub(crate) size_radii: [Real; 3],
    pub(crate) kt_stop: Real,
    /// D_xy at the stop of the shear.
    pub d_stop: Real,
    /// Inclination θ (rad) at the stop of the shear.
    pub theta_stop: Real,
    /// The strain at which the run is compared with R&P 1998 (their last point, or the stop).
    pub kt_ref: Option<Real>,
    /// This run's D at `kt_ref`.
    pub d_at_ref: Option<Real>,
    /// R&P's D at `kt_ref`.
    pub d_ref: Option<Real>,
    /// The same against Pozrikidis 1995 (short records: its last strain, kt ≤ 2).
    #[serde(default)]
    pub(crate) kt_p95: Option<Real>,
    #[serde(default)]
    pub(crate) d_at_p95: Option<Real>,
    #[serde(default)]
    pub(crate) d_p95: Option<Real>,
    /// Fitted response time kτ_s (eq. 4.1).
    pub k_tau_s: Option<Real>,
    /// Fitted recovery time kτ_r (eq. 4.2).
    pub k_tau_r: Option<Real>,
    /// Lattice cell updates of the run.
    pub cell_updates: Real,
    pub(crate) wall_seconds: Real,
}

/// One part of the error budget: how much of D − D_R&P one knob explains.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct Part {
    pub name: String,
    /// D(this study's setting) − D(the knob's limit), extrapolated.
    pub value: Option<Real>,
    /// How it was obtained.
    pub how: String,
}

/// The error budget at one radius.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Budget {
    /// The capsule radius a (nodes) the budget is made at.
    pub radius: Real,
    pub(crate) kt_ref: Real,
    pub(crate) d_ref: Real,
    /// D of the paper's method (no correction) − R&P.
    pub total: Real,
    /// The correction's own part, then the parts that remain after it.
    pub(crate) parts: Vec<Part>,
    /// Knobs with no limit to extrapolate to (τ, the kernel): D(knob) − D(base), corrected.
    pub(crate) sensitivities: Vec<Part>,
    /// total − Σ parts.
    pub remainder: Real,
}

/// A Richardson limit in 1/a through the three largest radii.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Limit {
    pub(crate) quantity: String,
    pub(crate) correction: String,
    pub(crate) values: Vec<(Real, Real)>,
    pub(crate) limit: Option<Real>,
    pub(crate) order: Option<Real>,
    /// |value at the largest radius − limit| / limit.
    pub(crate) error_at_largest: Option<Real>,
}

/// Everything the study writes to `bias.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Study {
    pub(crate) tier: String,
    /// Every run of the study, with its D against the published curves.
    pub runs: Vec<BiasRun>,
    /// The error budget at the radius the study makes one at; `None` where a run it needs
    /// is missing.
    pub budget: Option<Budget>,
    pub(crate) limits: Vec<Limit>,
    /// (correction, D/Ca at the smallest Ca, D/Ca at the next, D/Ca extrapolated to Ca → 0).
    pub small_deformation: Vec<(String, Real, Real, Real)>,
}

struct Plan {
    budget_radius: Real,
    radii: Vec<Real>,
    capillary: Vec<Real>,
    level: u32,
    shear_kt: Real,
    recovery_kt: Real,
    /// Extra radii of the corrected base capsule, shear only (the paper's a = 12.5).
    extra: Vec<Real>,
    /// How much farther the walls are in the wall knob (the wall Mach number bounds it).
    walls: Real,
}

fn plan(full: bool) -> Plan {
    if full {
        Plan {
            budget_radius: 8.0,
            radii: vec![4.0, 5.0, 6.0, 8.0],
            capillary: vec![0.0125, 0.025, 0.05, 0.1, 0.2],
            level: 3,
            shear_kt: 5.0,
            recovery_kt: 4.0,
            extra: vec![12.5],
            walls: 2.0,
        }
    } else {
        Plan {
            budget_radius: 4.0,
            radii: vec![3.0, 3.5, 4.0],
            capillary: vec![0.0125, 0.025, 0.05],
            level: 2,
            shear_kt: 2.0,
            recovery_kt: 1.0,
            extra: vec![],
            walls: 1.5,
        }
    }
}

/// The mesh level of a study run at radius `a`: the study's `level`, raised to
/// [`FINE_MESH_LEVEL`] from [`FINE_MESH_RADIUS`] on (a level-3 mesh's edge would be 1.9
/// lattice spacings at a = 12.5).
pub(crate) fn mesh_level(a: Real, level: u32) -> u32 {
    if a >= FINE_MESH_RADIUS {
        level.max(FINE_MESH_LEVEL)
    } else {
        level
    }
}

/// See [`mesh_level`].
pub(crate) const FINE_MESH_RADIUS: Real = 12.5;
/// See [`mesh_level`].
pub(crate) const FINE_MESH_LEVEL: u32 = 4;

/// The base scene of the study: the paper's capsule at radius `a` and capillary number `ca`.
pub(crate) fn scene(
    a: Real,
    ca: Real,
    level: u32,
    shear: Real,
    recovery: Real,
    corr: &str,
) -> toml::Table {
    let level = mesh_level(a, level);
    let text = format!(
        "[capsule]\nradius = {a:?}\nmesh_level = {level}\n[physics]\nCa = {ca:?}\n[protocol]\nshear_kt = {shear:?}\nrecovery_kt = {recovery:?}\n[numerics]\ntau = 2.0\nradius_correction = \"{corr}\"\n[output]\ncheckpoint_every_kt = 1.0\n"
    );
    toml::from_str(&text).expect("the study's base scene parses")
}

const CORRECTIONS: [&str; 2] = ["none", "hydrodynamic"];

/// The capillary ladder at the budget radius, from the largest Ca down (Ca = 0.05 with the
/// recovery: it is the radius ladder's run).
fn capillary(p: &Plan, correction: &str) -> Vec<(String, toml::Table)> {
    p.capillary
        .iter()
        .rev()
        .map(|&ca| {
            let rec = if ca == 0.05 && p.radii.contains(&p.budget_radius) {
                p.recovery_kt
            } else {
                0.0
            };
            let t = scene(p.budget_radius, ca, p.level, p.shear_kt, rec, correction);
            (format!("a={} Ca={ca} {correction}", p.budget_radius), t)
        })
        .collect()
}

/// (label, scene) of every run, without duplicates.
fn members(p: &Plan) -> Result<Vec<Member>, String> {
    use toml::Value::{Array, Float as F, Integer as I, String as S};
    let mut v: Vec<(String, toml::Table)> = Vec::new();
    let mut add = |label: String, t: toml::Table| {
        if !v.iter().any(|(_, x)| *x == t) {
            v.push((label, t));
        }
    };
    // The paper's radius first: it is the longest run, so it starts while the others run.
    for &a in &p.extra {
        let t = scene(a, 0.05, p.level, p.shear_kt, 0.0, "hydrodynamic");
        add(format!("a={a} Ca=0.05 hydrodynamic"), t);
    }
    // Then the corrected radius ladder, the paper's, the corrected capillary ladder from the
    // largest Ca down, the budget's knobs: the order in which the answers matter.
    for c in ["hydrodynamic", "none"] {
        for &a in &p.radii {
            let t = scene(a, 0.05, p.level, p.shear_kt, p.recovery_kt, c);
            add(format!("a={a} Ca=0.05 {c}"), t);
        }
    }
    for (l, t) in capillary(p, "hydrodynamic") {
        add(l, t);
    }
    let arr = |x: [Real; 3]| Array(x.iter().map(|&v| F(v)).collect());
    let knobs: Vec<(&str, &str, toml::Value)> = vec![
        ("peskin4", "numerics.kernel", S("peskin4".into())),
        ("level+1", "capsule.mesh_level", I(p.level as i64 + 1)),
        ("tau=1.5", "numerics.tau", F(1.5)),
        (
            "walls farther",
            "domain.size_radii",
            arr([10.0, 10.0 * p.walls, 8.0]),
        ),
        ("Re=0.025", "physics.Re", F(0.025)),
        ("images 1.5x", "domain.size_radii", arr([15.0, 10.0, 12.0])),
    ];
    for (name, key, val) in knobs {
        let mut t = scene(
            p.budget_radius,
            0.05,
            p.level,
            p.shear_kt,
            0.0,
            "hydrodynamic",
        );
        ensemble::set_path(&mut t, key, val).map_err(|e| e.to_string())?;
        add(
            format!("a={} Ca=0.05 hydrodynamic {name}", p.budget_radius),
            t,
        );
    }
    // The paper's method over the capillary ladder last: the comparison, not the budget.
    for (l, t) in capillary(p, "none") {
        add(l, t);
    }
    v.into_iter()
        .map(|(l, t)| ensemble::member(l, &t).map_err(|e| e.to_string()))
        .collect()
}

/// D and θ at strain `kt` in the shear phase of a time series (linear interpolation).
pub fn d_at(rows: &[(Real, Real, Real)], kt: Real) -> Option<(Real, Real)> {
    let i = rows.iter().position(|r| r.0 >= kt)?;
    if i == 0 {
        return Some((rows[0].1, rows[0].2));
    }
    let (a, b) = (rows[i - 1], rows[i]);
    let w = (kt - a.0) / (b.0 - a.0);
    Some((a.1 + w * (b.1 - a.1), a.2 + w * (b.2 - a.2)))
}

/// R&P 1998's curve at `ca`, if there is one.
fn rp1998(ca: Real) -> Option<Vec<(Real, Real)>> {
    reference::matching(ca, 1.0, 0.0, 0.0)
        .filter(|(name, _)| name.starts_with("Ramanujan"))
        .map(|(_, c)| c)
}

/// A finished member's `summary.json` and the (kt, D_xy, θ) rows of its shear phase.
pub(crate) fn summary_and_shear(
    m: &Member,
    dir: &Path,
) -> Result<(serde_json::Value, Vec<(Real, Real, Real)>), String> {
    let folder = RunFolder::new(dir.join(&m.dir_name));
    let p = folder.summary();
    let v: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))?,
    )
    .map_err(|e| format!("{}: {e}", p.display()))?;
    let rows = timeseries::read_columns(&folder.timeseries(), &["kt", "phase", "D_xy", "theta"])
        .into_iter()
        .filter(|r| r[1] == "shear")
        .filter_map(|r| Some((r[0].parse().ok()?, r[2].parse().ok()?, r[3].parse().ok()?)))
        .collect();
    Ok((v, rows))
}

/// Runs (or reuses) a study's members in `out/runs`, two at a time on one lattice thread each
/// (one at a time on a single core), and reads each with `read`; a failed member is an error
/// naming it.
pub(crate) fn run_and_read<T>(
    ms: &[Member],
    out: &Path,
    quiet: bool,
    read: impl Fn(&Member, &Path) -> Result<T, String>,
) -> Result<Vec<T>, String> {
    let jobs = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(2);
    let dir = ensemble::runs_dir(out);
    let status = ensemble::run_members(ms, &dir, jobs, 1, quiet).map_err(|e| e.to_string())?;
    ms.iter()
        .zip(&status)
        .map(|(m, st)| match st {
            Status::Failed(e) => Err(format!("{}: {e}", m.label)),
            _ => read(m, &dir),
        })
        .collect()
}

pub(crate) fn read_run(m: &Member, dir: &Path) -> Result<BiasRun, String> {
    let (v, rows) = summary_and_shear(m, dir)?;
    let f = |ptr: &str| v.pointer(ptr).and_then(|x| x.as_f64());
    let s = &m.scene;
    let kt_stop = f("/at_stop/kt").ok_or("no at_stop")?;
    let against = |c: Option<Vec<(Real, Real)>>| match c {
        Some(c) => {
            let kt = c.last().map_or(kt_stop, |l| l.0.min(kt_stop));
            let ours = d_at(&rows, kt).map(|x| x.0);
            let theirs =
                d_at(&c.iter().map(|&(k, d)| (k, d, 0.0)).collect::<Vec<_>>(), kt).map(|x| x.0);
            (Some(kt), ours, theirs)
        }
        None => (None, None, None),
    };
    let (kt_ref, d_at_ref, d_ref) = against(rp1998(s.physics.ca));
    let (kt_p95, d_at_p95, d_p95) = against(reference::pozrikidis1995(s.physics.ca));
    Ok(BiasRun {
        label: m.label.clone(),
        radius: s.capsule.radius,
        mesh_level: s.capsule.mesh_level,
        ca: s.physics.ca,
        tau: s.numerics.tau,
        re: s.physics.re,
        correction: s.numerics.radius_correction.clone(),
        kernel: s.numerics.kernel.clone(),
        size_radii: s.domain.size_radii,
        kt_stop,
        d_stop: f("/at_stop/D_xy").ok_or("no D")?,
        theta_stop: f("/at_stop/theta").ok_or("no theta")?,
        kt_ref,
        d_at_ref,
        d_ref,
        kt_p95,
        d_at_p95,
        d_p95,
        k_tau_s: f("/response_fit/k_tau"),
        k_tau_r: f("/recovery_fit/k_tau"),
        cell_updates: f("/cost/cell_updates").unwrap_or(Real::NAN),
        wall_seconds: f("/cost/wall_seconds").unwrap_or(Real::NAN),
    })
}

/// Runs (or reuses) the study's runs in `out/runs` and writes `bias.md` and `bias.json`.
pub fn report(out: &Path, full: bool, quiet: bool) -> Result<Study, String> {
    let p = plan(full);
    let runs = run_and_read(&members(&p)?, out, quiet, read_run)?;
    let study = analyse(if full { "full" } else { "quick" }, &p, runs);
    write(out, &study)?;
    Ok(study)
}

fn analyse(tier: &str, p: &Plan, runs: Vec<BiasRun>) -> Study {
    let base_box = [10.0, 10.0, 8.0];
    let is_base = |r: &BiasRun| {
        r.mesh_level == p.level
            && r.tau == 2.0
            && r.re == 0.05
            && r.kernel == "cosine"
            && r.size_radii == base_box
    };
    // Radius ladders at Ca = 0.05.
    let mut limits = Vec::new();
    for c in CORRECTIONS {
        let mut lad: Vec<&BiasRun> = runs
            .iter()
            .filter(|r| r.ca == 0.05 && r.correction == c && is_base(r))
            .filter(|r| p.radii.contains(&r.radius))
            .collect();
        lad.sort_by(|a, b| a.radius.total_cmp(&b.radius));
        type Get = fn(&BiasRun) -> Option<Real>;
        let quantities: [(&str, Get); 5] = [
            ("D at the stop", |r| Some(r.d_stop)),
            ("D at R&P's last strain", |r| r.d_at_ref),
            ("theta at the stop", |r| Some(r.theta_stop)),
            ("k tau_s", |r| r.k_tau_s),
            ("k tau_r", |r| r.k_tau_r),
        ];
        for (q, get) in quantities {
            let values: Vec<(Real, Real)> = lad
                .iter()
                .filter_map(|r| get(r).map(|v| (r.radius, v)))
                .collect();
            limits.push(limit(q, c, values));
        }
    }
    // Small deformation.
    let mut small = Vec::new();
    for c in CORRECTIONS {
        let at = |ca: Real| {
            runs.iter()
                .find(|r| {
                    r.ca == ca && r.correction == c && r.radius == p.budget_radius && is_base(r)
                })
                .map(|r| r.d_stop / ca)
        };
        if let (Some(&c1), Some(&c2)) = (p.capillary.first(), p.capillary.get(1)) {
            if let (Some(x1), Some(x2)) = (at(c1), at(c2)) {
                // D/Ca = A + B Ca: the value at Ca → 0.
                let x0 = x1 - c1 * (x2 - x1) / (c2 - c1);
                small.push((c.to_string(), x1, x2, x0));
            }
        }
    }
    let budget = budget(p, &runs, &limits, is_base);
    Study {
        tier: tier.to_string(),
        runs,
        budget,
        limits,
        small_deformation: small,
    }
}

fn limit(q: &str, correction: &str, values: Vec<(Real, Real)>) -> Limit {
    let n = values.len();
    let (mut lim, mut order) = (None, None);
    if n >= 3 {
        let h = [
            1.0 / values[n - 3].0,
            1.0 / values[n - 2].0,
            1.0 / values[n - 1].0,
        ];
        if let Some(r) = richardson(h, [values[n - 3].1, values[n - 2].1, values[n - 1].1]) {
            lim = Some(r.d_extrapolated);
            order = Some(r.order);
        }
    }
    let error_at_largest = lim.map(|l| ((values[n - 1].1 - l) / l).abs());
    Limit {
        quantity: q.to_string(),
        correction: correction.to_string(),
        values,
        limit: lim,
        order,
        error_at_largest,
    }
}

fn budget(
    p: &Plan,
    runs: &[BiasRun],
    limits: &[Limit],
    is_base: impl Fn(&BiasRun) -> bool,
) -> Option<Budget> {
    let a = p.budget_radius;
    let at_a = |r: &&BiasRun| r.radius == a && r.ca == 0.05;
    let paper = runs
        .iter()
        .filter(at_a)
        .find(|r| r.correction == "none" && is_base(r))?;
    let base = runs
        .iter()
        .filter(at_a)
        .find(|r| r.correction == "hydrodynamic" && is_base(r))?;
    let (kt_ref, d_ref) = (base.kt_ref?, base.d_ref?);
    let d0 = base.d_at_ref?;
    let knob = |f: &dyn Fn(&BiasRun) -> bool| {
        runs.iter()
            .filter(at_a)
            .filter(|r| r.correction == "hydrodynamic")
            .find(|r| f(r))
            .and_then(|r| r.d_at_ref)
    };
    let lvl = p.level;
    let wf = p.walls;
    let walls = knob(&|r| r.size_radii == [10.0, 10.0 * wf, 8.0]);
    let images = knob(&|r| r.size_radii == [15.0, 10.0, 12.0]);
    let re = knob(&|r| r.re == 0.025);
    let tau = knob(&|r| r.tau == 1.5);
    let kernel = knob(&|r| r.kernel == "peskin4");
    let mesh = knob(&|r| r.mesh_level == lvl + 1);
    let richardson_limit = limits
        .iter()
        .find(|l| l.quantity == "D at R&P's last strain" && l.correction == "hydrodynamic")
        .and_then(|l| {
            l.limit
                .filter(|_| l.values.last().is_some_and(|v| v.0 == a))
        });
    // Where the ladder converges faster than a power of 1/a fits (no Richardson limit), the
    // largest corrected radius (the paper's a = 12.5) stands in for the limit.
    let largest = runs
        .iter()
        .filter(|r| r.ca == 0.05 && r.correction == "hydrodynamic" && r.radius > a)
        .max_by(|x, y| x.radius.total_cmp(&y.radius));
    let (lattice, lattice_how) = match (richardson_limit, largest.and_then(|r| r.d_at_ref)) {
        (Some(lim), _) => (
            Some(d0 - lim),
            "D(a) − Richardson limit in 1/a of the corrected ladder".to_string(),
        ),
        (None, Some(d)) => (
            Some(d0 - d),
            format!(
                "D(a) − D(a = {}): the corrected ladder converges faster than a power of 1/a fits, so the largest radius stands in for the limit",
                largest.map_or(0.0, |r| r.radius)
            ),
        ),
        (None, None) => (None, "no Richardson limit and no larger radius".to_string()),
    };
    let part = |name: &str, value: Option<Real>, how: &str| Part {
        name: name.to_string(),
        value,
        how: how.to_string(),
    };
    let parts = vec![
        part(
            "radius offset (the correction)",
            paper.d_at_ref.map(|d| d - d0),
            "D(no correction) − D(markers at a − δ)",
        ),
        part(
            "walls at ±5a (H → ∞)",
            walls.map(|d| (d0 - d) / (1.0 - wf.powi(-3))),
            &format!(
                "(D(H = 10a) − D(H = {}a)) / (1 − {wf}⁻³): the wall effect taken as (a/H)³",
                10.0 * wf
            ),
        ),
        part(
            "periodic images in x, z (L → ∞)",
            images.map(|d| (d0 - d) / (1.0 - 1.0 / 3.375)),
            "(D(10a × 8a) − D(15a × 12a)) / (1 − 1.5⁻³): the image effect taken as (a/L)³",
        ),
        part(
            "inertia (Re → 0)",
            re.map(|d| (d0 - d) * 0.05 / (0.05 - 0.025)),
            "(D(Re = 0.05) − D(Re = 0.025)) · 2: D linear in Re",
        ),
        part(
            "membrane mesh (edge → 0)",
            mesh.map(|d| (d0 - d) * 4.0 / 3.0),
            "(D(level) − D(level + 1)) · 4/3: second order in the edge length",
        ),
        part("lattice (a → ∞)", lattice, &lattice_how),
    ];
    let sensitivities = vec![
        part(
            "tau 2 → 1.5",
            tau.map(|d| d0 - d),
            "D(τ = 2) − D(τ = 1.5); vanishes with the lattice part as a → ∞",
        ),
        part(
            "cosine → Peskin 4-point kernel",
            kernel.map(|d| d0 - d),
            "D(cosine) − D(Peskin), the same δ",
        ),
    ];
    let total = paper.d_at_ref? - d_ref;
    let remainder = total - parts.iter().filter_map(|p| p.value).sum::<Real>();
    Some(Budget {
        radius: a,
        kt_ref,
        d_ref,
        total,
        parts,
        sensitivities,
        remainder,
    })
}

pub(crate) fn fmt_opt(x: Option<Real>, digits: usize) -> String {
    x.map_or("–".into(), |v| format!("{v:.digits$}"))
}

fn write(out: &Path, s: &Study) -> Result<(), String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let json = serde_json::to_string_pretty(s).map_err(|e| e.to_string())?;
    std::fs::write(out.join("bias.json"), json).map_err(|e| e.to_string())?;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Error budget of the elastic capsule's D against Ramanujan & Pozrikidis 1998 ({} tier)\n",
        s.tier
    );
    let _ = writeln!(
        md,
        "The paper's base capsule (neo-Hookean, V = 1), box 10a × 10a × 8a, τ = 2, Re = 0.05, cosine kernel; `hydrodynamic` puts the markers at a − δ, δ = 0.492 from `reports/hydrodynamic_radius/`. R&P's digitisation error: ±{DIGITISATION}.\n"
    );
    if let Some(b) = &s.budget {
        let _ = writeln!(
            md,
            "## Budget at a = {} (D at kt = {:.3}, R&P {:.4})\n",
            b.radius, b.kt_ref, b.d_ref
        );
        let _ = writeln!(
            md,
            "Total, the paper's method − R&P: {:+.4} ({:+.1} %).\n",
            b.total,
            100.0 * b.total / b.d_ref
        );
        let _ = writeln!(md, "| part | D(setting) − D(limit) | how |\n|---|---|---|");
        for p in &b.parts {
            let _ = writeln!(md, "| {} | {} | {} |", p.name, fmt_opt(p.value, 4), p.how);
        }
        let _ = writeln!(
            md,
            "| **remainder** (total − Σ parts) | **{:+.4}** | {} |\n",
            b.remainder,
            if b.remainder.abs() <= DIGITISATION {
                "within the digitisation error: the parts add up"
            } else {
                "outside the digitisation error: unexplained"
            }
        );
        let _ = writeln!(
            md,
            "Sensitivities (no limit to extrapolate to):\n\n| knob | D change | how |\n|---|---|---|"
        );
        for p in &b.sensitivities {
            let _ = writeln!(md, "| {} | {} | {} |", p.name, fmt_opt(p.value, 4), p.how);
        }
        let _ = writeln!(
            md,
            "\nNot a knob here: the one-step lag of the force in the velocity the membrane moves with (no option exists to remove it).\n"
        );
    }
    let _ = writeln!(md, "## Against R&P 1998 and the small-deformation limit\n");
    let _ = writeln!(
        md,
        "| a | level | Ca | correction | kt | D | R&P 1998 | D − R&P | kt (P95) | D | Pozrikidis 1995 | D − P95 | θ at stop (rad) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let mut rows: Vec<&BiasRun> = s
        .runs
        .iter()
        .filter(|r| {
            r.size_radii == [10.0, 10.0, 8.0]
                && r.tau == 2.0
                && r.re == 0.05
                && r.kernel == "cosine"
        })
        .collect();
    rows.sort_by(|a, b| {
        (a.radius, a.ca, &a.correction)
            .partial_cmp(&(b.radius, b.ca, &b.correction))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    for r in &rows {
        let diff = r.d_at_ref.zip(r.d_ref).map(|(a, b)| a - b);
        let diff95 = r.d_at_p95.zip(r.d_p95).map(|(a, b)| a - b);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.4} |",
            r.radius,
            r.mesh_level,
            r.ca,
            r.correction,
            fmt_opt(r.kt_ref.or(Some(r.kt_stop)), 2),
            fmt_opt(r.d_at_ref.or(Some(r.d_stop)), 4),
            fmt_opt(r.d_ref, 4),
            diff.map_or("–".into(), |d| format!("{d:+.4}")),
            fmt_opt(r.kt_p95, 2),
            fmt_opt(r.d_at_p95, 4),
            fmt_opt(r.d_p95, 4),
            diff95.map_or("–".into(), |d| format!("{d:+.4}")),
            r.theta_stop
        );
    }
    let _ = writeln!(md);
    for (c, x1, x2, x0) in &s.small_deformation {
        let _ = writeln!(
            md,
            "- small deformation, {c}: D/Ca = {x1:.3} and {x2:.3} at the two smallest Ca, {x0:.3} extrapolated to Ca → 0 ({:+.1} % from 25/4)",
            100.0 * (x0 / 6.25 - 1.0)
        );
    }
    let _ = writeln!(
        md,
        "\n## Radius ladders at Ca = 0.05 (Richardson in 1/a through the three largest radii)\n"
    );
    let _ = writeln!(
        md,
        "| quantity | correction | values (a: value) | limit | order | error at the largest a |\n|---|---|---|---|---|---|"
    );
    for l in &s.limits {
        let vals: Vec<String> = l
            .values
            .iter()
            .map(|(a, v)| format!("{a}: {v:.4}"))
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} |",
            l.quantity,
            l.correction,
            vals.join(", "),
            fmt_opt(l.limit, 4),
            fmt_opt(l.order, 2),
            l.error_at_largest
                .map_or("–".into(), |e| format!("{:.1} %", 100.0 * e))
        );
    }
    let _ = writeln!(
        md,
        "\n## Runs\n\n| run | cell updates | wall s (one thread) |\n|---|---|---|"
    );
    for r in &s.runs {
        let _ = writeln!(
            md,
            "| {} | {:.3e} | {:.0} |",
            r.label, r.cell_updates, r.wall_seconds
        );
    }
    std::fs::write(out.join("bias.md"), md).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_inside_and_refuses_past_the_end() {
        let rows = [(0.0, 0.0, 1.0), (1.0, 0.2, 0.5), (2.0, 0.3, 0.4)];
        let (d, th) = d_at(&rows, 1.5).unwrap();
        assert!((d - 0.25).abs() < 1e-15 && (th - 0.45).abs() < 1e-15);
        assert!(d_at(&rows, 2.5).is_none());
    }

    #[test]
    fn every_planned_scene_is_valid_and_unique() {
        for full in [false, true] {
            let p = plan(full);
            let ms = members(&p).unwrap();
            let mut dirs: Vec<&str> = ms.iter().map(|m| m.dir_name.as_str()).collect();
            dirs.sort();
            dirs.dedup();
            assert_eq!(dirs.len(), ms.len());
        }
    }
}
