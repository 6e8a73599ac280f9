//! `capsule report ladders`: resolution ladders of the capsule's four answers (issue 13,
//! item 4): D and θ at the stop of the shear, kτ_s and kτ_r (eqs. 4.1–4.2), over the capsule
//! radius a in lattice units, with the observed order, the Richardson limit and the grid
//! convergence index of the finest run (Celik et al. 2008, [`crate::analysis::convergence::gci`]).
//!
//! Four cases, the paper's box 10a × 10a × 8a, Re = 0.05, τ = 2, the cosine kernel, mesh level
//! 3 at every radius below 12.5 (so the ladder refines the lattice only; the mesh's own part was
//! measured in `reports/bias/`: −0.0003 in D at a = 8) and level 4 at a = 12.5 (`bias::scene`:
//! level 3's edge would be 1.9 lattice spacings there), with the radius correction of the default scene
//! (markers at a − δ, δ from `reports/hydrodynamic_radius/`):
//!
//! - elastic, Ca = 0.05, V = 1 (the runs of `reports/bias/`'s radius ladder; a = 10 added;
//!   the next three cases also go to a = 10 since 2026-12-24);
//! - elastic, Ca = 0.2, V = 1;
//! - viscosity ratio V = 5, Ca = 0.05;
//! - membrane viscosity η = 10 with G = 50 (standard linear solid), Ca = 0.05: the paper's
//!   Fig. 3 case.
//!
//! Beside the fitted times the recovery's local decay time over an early and a late window is
//! tabulated (−Δt / Δln D): a single exponential has them equal, and where they differ the
//! resolution dependence of kτ_r can be placed in time.

use crate::analysis::convergence::{fit_line, gci, richardson, Gci};
use crate::app::bias;
use crate::app::ensemble::{self, Member, Status};
use crate::io::{timeseries, RunFolder};
use crate::Real;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// One physical case of the study.
#[derive(Clone, Debug)]
struct Case {
    name: &'static str,
    ca: Real,
    v: Real,
    eta: Real,
    /// Material-time ratio G of the standard linear solid (only read when η > 0).
    g: Real,
    /// The immersed-boundary kernel (`numerics.kernel`).
    kernel: &'static str,
    shear_kt: Real,
    recovery_kt: Real,
    radii: Vec<Real>,
}

fn cases(full: bool) -> Vec<Case> {
    let c = |name, ca, v, eta, shear_kt, recovery_kt, radii: &[Real]| Case {
        name,
        ca,
        v,
        eta,
        g: 50.0,
        kernel: "cosine",
        shear_kt,
        recovery_kt,
        radii: radii.to_vec(),
    };
    if full {
        // Recovery ≈ 5 kτ_r of Table 1's a = 4 fits (0.8, 3.1, 2.0, 1.4): D falls below 1 %.
        vec![
            c(
                "elastic Ca=0.05",
                0.05,
                1.0,
                0.0,
                5.0,
                4.0,
                &[4.0, 5.0, 6.0, 8.0, 10.0],
            ),
            c(
                "elastic Ca=0.2",
                0.2,
                1.0,
                0.0,
                5.0,
                16.0,
                // a = 12.5: D's limit through a = 6, 8, 10 (0.528 ± 0.025 by the GCI)
                // brackets R&P's 0.50; one more radius narrows it.
                &[4.0, 5.0, 6.0, 8.0, 10.0, 12.5],
            ),
            c(
                "V=5 Ca=0.05",
                0.05,
                5.0,
                0.0,
                8.0,
                10.0,
                &[4.0, 5.0, 6.0, 8.0, 10.0],
            ),
            c(
                "eta=10 G=50 Ca=0.05",
                0.05,
                1.0,
                10.0,
                8.0,
                8.0,
                // a = 12.5: through a = 6, 8, 10 its kτ_r order was 0.9 (session 22).
                &[4.0, 5.0, 6.0, 8.0, 10.0, 12.5],
            ),
            // The kernel-width test: the 3-point kernel at 3/4 of the cosine's radii.
            Case {
                kernel: "roma3",
                ..c(
                    "elastic Ca=0.05 roma3",
                    0.05,
                    1.0,
                    0.0,
                    5.0,
                    4.0,
                    &[3.0, 3.75, 4.0, 4.5, 5.0, 6.0, 8.0],
                )
            },
        ]
    } else {
        vec![
            c(
                "elastic Ca=0.05",
                0.05,
                1.0,
                0.0,
                2.0,
                1.5,
                &[3.0, 3.5, 4.0],
            ),
            c(
                "eta=10 G=50 Ca=0.05",
                0.05,
                1.0,
                10.0,
                2.0,
                1.5,
                &[3.0, 3.5, 4.0],
            ),
        ]
    }
}

/// The case's scene at radius `a`: `capsule report bias`'s base scene (so that study's runs are
/// reused when copied in) with the case's viscosity ratio, membrane viscosity and kernel.
fn scene(c: &Case, a: Real, level: u32) -> Result<toml::Table, String> {
    use toml::Value::{Float, String as S};
    let mut t = bias::scene(a, c.ca, level, c.shear_kt, c.recovery_kt, "hydrodynamic");
    let mut set = |key: &str, v: toml::Value| {
        ensemble::set_path(&mut t, key, v).map_err(|e| format!("{}: {e}", c.name))
    };
    if c.v != 1.0 {
        set("physics.V", Float(c.v))?;
    }
    if c.eta > 0.0 {
        set("physics.eta", Float(c.eta))?;
        set("physics.G", Float(c.g))?;
    }
    if c.kernel != "cosine" {
        set("numerics.kernel", S(c.kernel.to_string()))?;
    }
    Ok(t)
}

fn label(c: &Case, a: Real) -> String {
    if c.name == "elastic Ca=0.05" {
        format!("a={a} Ca=0.05 hydrodynamic")
    } else if c.name == "elastic Ca=0.05 roma3" {
        format!("a={a} Ca=0.05 hydrodynamic roma3")
    } else {
        format!("a={a} {}", c.name)
    }
}

/// Every run, cheapest radii first across the cases (the answers that are ready soonest),
/// then each larger radius.
fn members(cs: &[Case], level: u32) -> Result<Vec<(usize, Member)>, String> {
    let mut radii: Vec<Real> = cs.iter().flat_map(|c| c.radii.clone()).collect();
    radii.sort_by(|a, b| a.total_cmp(b));
    radii.dedup();
    let mut v = Vec::new();
    for a in radii {
        for (i, c) in cs.iter().enumerate() {
            if c.radii.contains(&a) {
                let m = ensemble::member(label(c, a), &scene(c, a, level)?)
                    .map_err(|e| e.to_string())?;
                v.push((i, m));
            }
        }
    }
    Ok(v)
}

/// One run's answers.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LadderRun {
    /// The case's name.
    pub case: String,
    /// Capsule radius a in lattice units.
    pub radius: Real,
    /// D, θ at the stop, the fitted kτ_s and kτ_r, and R&P's comparison (elastic V = 1 only).
    pub run: bias::BiasRun,
    /// Local decay time of D in the recovery, −Δt/Δln D (in kt), over kt ∈ [0, 0.5] and over
    /// [1, 2] after the stop.
    pub decay_early: Option<Real>,
    /// See `decay_early`.
    pub decay_late: Option<Real>,
}

/// A quantity's ladder: its values, the Richardson fit and the GCI through the three largest
/// radii, and the same through the three below them where there are four or more.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Ladder {
    /// The case's name.
    pub case: String,
    /// `D`, `theta`, `k tau_s`, `k tau_r`, `D - R&P`, ….
    pub quantity: String,
    /// (a, value) from the smallest radius up.
    pub values: Vec<(Real, Real)>,
    /// Richardson's order and limit through the three largest radii.
    pub order: Option<Real>,
    /// See `order`.
    pub limit: Option<Real>,
    /// The GCI procedure through the three largest radii.
    pub gci: Option<Gci>,
    /// The GCI procedure through the three radii below the largest (a check of the order).
    pub gci_coarser: Option<Gci>,
}

/// φ = φ∞ + C (w/a)^p at a fixed order p, least squares over the elastic Ca = 0.05 runs of one
/// kernel or of both with w/a ≤ [`WIDTH_RANGE`], w the kernel's support in lattice spacings
/// (4 for the cosine kernel, 3 for Roma's).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct WidthFit {
    /// `D at the stop`, `k tau_s`, `k tau_r`.
    pub quantity: String,
    /// `cosine`, `roma3` or `both`.
    pub kernels: String,
    /// The order assumed.
    pub order: Real,
    /// Number of runs fitted.
    pub n: usize,
    /// φ∞.
    pub limit: Option<Real>,
    /// C.
    pub slope: Option<Real>,
    /// Root-mean-square residual of the fit.
    pub rms: Option<Real>,
}

/// The largest w/a fitted: below a = 5 (cosine) the ladders are not monotone (pre-asymptotic).
pub const WIDTH_RANGE: Real = 0.8;

/// The support of a kernel in lattice spacings.
fn support(kernel: &str) -> Real {
    if kernel == "roma3" {
        3.0
    } else {
        4.0
    }
}

/// What `ladders.json` holds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Study {
    /// `quick` or `full`.
    pub tier: String,
    /// Every run.
    pub runs: Vec<LadderRun>,
    /// Every quantity's ladder.
    pub ladders: Vec<Ladder>,
    /// The kernel-width fits.
    pub kernel_width: Vec<WidthFit>,
    /// Runs of the plan not finished when the report was built (`--finished-only`).
    #[serde(default)]
    pub missing: Vec<String>,
    /// Runs whose folder is gone, taken from the earlier `ladders.json` of the same folder
    /// (`--finished-only`): their numbers as that report recorded them.
    #[serde(default)]
    pub earlier: Vec<String>,
}

/// −Δt / Δln D between `t1` and `t2` after the stop of the shear.
fn decay(rec: &[(Real, Real)], t1: Real, t2: Real) -> Option<Real> {
    let at = |t: Real| {
        rec.iter()
            .min_by(|x, y| (x.0 - t).abs().total_cmp(&(y.0 - t).abs()))
            .filter(|x| (x.0 - t).abs() < 0.05)
            .map(|x| x.1)
    };
    let (d1, d2) = (at(t1)?, at(t2)?);
    (d1 > 0.0 && d2 > 0.0 && d1 != d2).then(|| (t2 - t1) / (d1 / d2).ln())
}

fn read(c: &Case, m: &Member, dir: &Path) -> Result<LadderRun, String> {
    let mut run = bias::read_run(m, dir)?;
    if c.v != 1.0 || c.eta > 0.0 {
        // R&P 1998 is the elastic capsule at V = 1: no reference for these cases.
        (run.kt_ref, run.d_at_ref, run.d_ref) = (None, None, None);
        (run.kt_p95, run.d_at_p95, run.d_p95) = (None, None, None);
    }
    let folder = RunFolder::new(dir.join(&m.dir_name));
    let rows = timeseries::read_columns(&folder.timeseries(), &["kt", "phase", "D_xy"]);
    let rec: Vec<(Real, Real)> = rows
        .iter()
        .filter(|r| r[1] != "shear")
        .filter_map(|r| Some((r[0].parse::<Real>().ok()?, r[2].parse::<Real>().ok()?)))
        .collect();
    let rec: Vec<(Real, Real)> = match rec.first() {
        Some(&(k0, _)) => rec.iter().map(|&(k, d)| (k - k0, d)).collect(),
        None => rec,
    };
    Ok(LadderRun {
        case: c.name.to_string(),
        radius: m.scene.capsule.radius,
        run,
        decay_early: decay(&rec, 0.0, 0.5),
        decay_late: decay(&rec, 1.0, 2.0),
    })
}

fn ladder(case: &str, quantity: &str, values: Vec<(Real, Real)>) -> Ladder {
    let n = values.len();
    let three = |k: usize| -> Option<([Real; 3], [Real; 3])> {
        (n >= k + 3).then(|| {
            let w = &values[n - 3 - k..n - k];
            (
                [1.0 / w[0].0, 1.0 / w[1].0, 1.0 / w[2].0],
                [w[0].1, w[1].1, w[2].1],
            )
        })
    };
    let r = three(0).and_then(|(h, d)| richardson(h, d));
    Ladder {
        case: case.to_string(),
        quantity: quantity.to_string(),
        order: r.as_ref().map(|r| r.order),
        limit: r.map(|r| r.d_extrapolated),
        gci: three(0).and_then(|(h, d)| gci(h, d)),
        gci_coarser: three(1).and_then(|(h, d)| gci(h, d)),
        values,
    }
}

/// The tier's cases with only the radii inside `radii` = (min, max), and its mesh level.
fn window(full: bool, radii: (Option<Real>, Option<Real>)) -> (Vec<Case>, u32) {
    let mut cs = cases(full);
    for c in &mut cs {
        c.radii
            .retain(|&a| radii.0.is_none_or(|m| a >= m) && radii.1.is_none_or(|m| a <= m));
    }
    (cs, if full { 3 } else { 2 })
}

/// Runs (or reuses) the study's runs in `out/runs` and writes `ladders.md` and
/// `ladders.json`. `radii` = (min, max) leaves out the radii outside it (a first pass of a
/// long study, or one radius added to it; a second invocation without it reuses every
/// finished run). With `finished_only` nothing is run: the report is built from the runs
/// already finished; a run whose folder is gone is taken from the earlier `out/ladders.json`
/// of the same tier when that holds its case and radius (and named so in the report), else
/// named as missing.
pub fn report(
    out: &Path,
    full: bool,
    radii: (Option<Real>, Option<Real>),
    finished_only: bool,
    quiet: bool,
) -> Result<Study, String> {
    let tier = if full { "full" } else { "quick" };
    let (cs, level) = window(full, radii);
    let mut ms = members(&cs, level)?;
    let dir = ensemble::runs_dir(out);
    let mut missing = Vec::new();
    let mut earlier = Vec::new();
    let mut from_earlier = Vec::new();
    if finished_only {
        let before: Option<Study> = std::fs::read_to_string(out.join("ladders.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .filter(|s: &Study| s.tier == tier);
        ms.retain(|(i, m)| {
            if RunFolder::new(dir.join(&m.dir_name)).is_finished() {
                return true;
            }
            let old = before.as_ref().and_then(|s| {
                s.runs
                    .iter()
                    .find(|r| r.case == cs[*i].name && r.radius == m.scene.capsule.radius)
            });
            match old {
                Some(r) => {
                    earlier.push(m.label.clone());
                    from_earlier.push(r.clone());
                }
                None => missing.push(m.label.clone()),
            }
            false
        });
    }
    let jobs = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(2);
    let plain: Vec<Member> = ms.iter().map(|(_, m)| m.clone()).collect();
    let status = ensemble::run_members(&plain, &dir, jobs, 1, quiet).map_err(|e| e.to_string())?;
    let mut runs = Vec::new();
    for ((i, m), st) in ms.iter().zip(&status) {
        if let Status::Failed(e) = st {
            return Err(format!("{}: {e}", m.label));
        }
        runs.push(read(&cs[*i], m, &dir)?);
    }
    runs.extend(from_earlier);
    let mut study = analyse(tier, &cs, runs);
    study.missing = missing;
    study.earlier = earlier;
    write(out, &study)?;
    Ok(study)
}

/// Writes the resolved scene of every run of the plan inside `radii` (as in [`report`]) that
/// has not finished into its folder `out/runs/<member>/scene.toml`, runs nothing, and returns
/// those folders: each runs with `capsule run DIR/scene.toml --out DIR` (on any machine) and
/// the report is built afterwards with `--finished-only`. A folder holding another scene is
/// an error and nothing is written.
pub fn plan(
    out: &Path,
    full: bool,
    radii: (Option<Real>, Option<Real>),
) -> Result<Vec<std::path::PathBuf>, String> {
    let (cs, level) = window(full, radii);
    let dir = ensemble::runs_dir(out);
    let mut todo = Vec::new();
    for (_, m) in members(&cs, level)? {
        let d = dir.join(&m.dir_name);
        let folder = RunFolder::new(&d);
        let text = m.scene.to_toml();
        match std::fs::read_to_string(folder.scene()) {
            Ok(t) if t != text => {
                return Err(format!("{} holds a run of another scene", d.display()))
            }
            _ if folder.is_finished() => continue,
            _ => todo.push((d, folder, text)),
        }
    }
    for (d, folder, text) in &todo {
        std::fs::create_dir_all(d).map_err(|e| format!("{}: {e}", d.display()))?;
        crate::io::atomic_write(&folder.scene(), text.as_bytes())
            .map_err(|e| format!("{}: {e}", folder.scene().display()))?;
    }
    Ok(todo.into_iter().map(|(d, ..)| d).collect())
}

type Get = fn(&LadderRun) -> Option<Real>;

const QUANTITIES: [(&str, Get); 5] = [
    ("D at the stop", |r| Some(r.run.d_stop)),
    ("theta at the stop", |r| Some(r.run.theta_stop)),
    ("k tau_s", |r| r.run.k_tau_s),
    ("k tau_r", |r| r.run.k_tau_r),
    ("D at R&P's last strain", |r| r.run.d_at_ref),
];

fn analyse(tier: &str, cs: &[Case], runs: Vec<LadderRun>) -> Study {
    let mut ladders = Vec::new();
    for c in cs {
        let mut lad: Vec<&LadderRun> = runs.iter().filter(|r| r.case == c.name).collect();
        lad.sort_by(|a, b| a.radius.total_cmp(&b.radius));
        for (q, get) in QUANTITIES {
            let values: Vec<(Real, Real)> = lad
                .iter()
                .filter_map(|r| get(r).map(|v| (r.radius, v)))
                .collect();
            if !values.is_empty() {
                ladders.push(ladder(c.name, q, values));
            }
        }
    }
    let mut kernel_width = Vec::new();
    let elastic: Vec<(&LadderRun, Real)> = runs
        .iter()
        .filter_map(|r| match r.case.as_str() {
            "elastic Ca=0.05" => Some((r, support("cosine"))),
            "elastic Ca=0.05 roma3" => Some((r, support("roma3"))),
            _ => None,
        })
        .filter(|(r, w)| w / r.radius <= WIDTH_RANGE + 1e-12)
        .collect();
    for (q, get) in &QUANTITIES[..4] {
        for order in [1.0, 1.5, 2.0] {
            for kernels in ["cosine", "roma3", "both"] {
                let pts: Vec<(Real, Real)> = elastic
                    .iter()
                    .filter(|(_, w)| kernels == "both" || *w == support(kernels))
                    .filter_map(|(r, w)| get(r).map(|v| ((w / r.radius).powf(order), v)))
                    .collect();
                let line = if pts.len() >= 3 { fit_line(&pts) } else { None };
                let rms = line.map(|(c, l)| {
                    (pts.iter()
                        .map(|(x, y)| (l + c * x - y).powi(2))
                        .sum::<Real>()
                        / pts.len() as Real)
                        .sqrt()
                });
                kernel_width.push(WidthFit {
                    quantity: q.to_string(),
                    kernels: kernels.to_string(),
                    order,
                    n: pts.len(),
                    limit: line.map(|x| x.1),
                    slope: line.map(|x| x.0),
                    rms,
                });
            }
        }
    }
    Study {
        tier: tier.to_string(),
        runs,
        ladders,
        kernel_width,
        missing: Vec::new(),
        earlier: Vec::new(),
    }
}

use bias::fmt_opt as opt;

fn write(out: &Path, s: &Study) -> Result<(), String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let json = serde_json::to_string_pretty(s).map_err(|e| e.to_string())?;
    std::fs::write(out.join("ladders.json"), json).map_err(|e| e.to_string())?;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Resolution ladders of the capsule's answers ({} tier)\n",
        s.tier
    );
    let _ = writeln!(
        md,
        "Box 10a × 10a × 8a, Re = 0.05, τ = 2, cosine kernel, markers at a − δ (δ = {}), mesh level {} below a = {}, where the radius a refines the lattice only, and level {} at a ≥ {} (`bias::mesh_level`). Order and limit: Richardson through the three largest radii; GCI: Celik et al. (2008), F_s = 1.25, of the largest radius (relative), with the same procedure one radius lower as a check of the order (`p (lower)`); `asym.` is GCI₃₂ / (r^p GCI₂₁), ≈ 1 in the asymptotic range. A dash: the values do not converge monotonically, or no order in (0.05, 8) fits.\n",
        crate::ibm::hydrodynamic::COSINE_OFFSET,
        window(s.tier == "full", (None, None)).1,
        bias::FINE_MESH_RADIUS,
        bias::FINE_MESH_LEVEL,
        bias::FINE_MESH_RADIUS,
    );
    if !s.missing.is_empty() {
        let _ = writeln!(
            md,
            "**Incomplete**: built from the finished runs only; not finished: {}.\n",
            s.missing.join("; ")
        );
    }
    if !s.earlier.is_empty() {
        let _ = writeln!(
            md,
            "Taken from this folder's earlier `ladders.json` (their run folders are gone; the numbers as that report recorded them): {}.\n",
            s.earlier.join("; ")
        );
    }
    let mut case = "";
    for l in &s.ladders {
        if l.case != case {
            case = &l.case;
            let _ = writeln!(md, "\n## {case}\n");
            let _ = writeln!(
                md,
                "| quantity | values (a: value) | order | limit | GCI at the largest a | p (lower) | asym. | error of the largest a |"
            );
            let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
        }
        let vals: Vec<String> = l
            .values
            .iter()
            .map(|(a, v)| format!("{a}: {v:.4}"))
            .collect();
        let last = l.values.last().map(|x| x.1);
        let err = match (l.limit, last) {
            (Some(lim), Some(v)) => format!("{:+.1} %", 100.0 * (v - lim) / lim),
            _ => "–".into(),
        };
        let (gci_txt, asym) = match &l.gci {
            Some(g) if !g.oscillatory => (
                format!(
                    "{:.1} % (±{:.4})",
                    100.0 * g.gci,
                    g.gci * last.unwrap_or(0.0).abs()
                ),
                format!("{:.2}", g.asymptotic_ratio),
            ),
            Some(_) => ("oscillatory".into(), "–".into()),
            None => ("–".into(), "–".into()),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            l.quantity,
            vals.join(", "),
            opt(l.order, 2),
            opt(l.limit, 4),
            gci_txt,
            opt(
                l.gci_coarser
                    .as_ref()
                    .filter(|g| !g.oscillatory)
                    .map(|g| g.order),
                2
            ),
            asym,
            err
        );
    }
    let _ = writeln!(
        md,
        "\n## The kernel's width: the 3-point kernel at 3/4 of the radius against the cosine kernel\n\nIf the resolution error is a function of the kernel's support over the radius (4 spacings for the cosine kernel, 3 for Roma's), the 3-point kernel at a' = 3a/4 gives the cosine kernel's answer at a.\n\n| a (cosine) | a' (roma3) | D cosine | D roma3 | kτ_s cosine | kτ_s roma3 | kτ_r cosine | kτ_r roma3 | cell updates roma3 / cosine |\n|---|---|---|---|---|---|---|---|---|"
    );
    for c in s.runs.iter().filter(|r| r.case == "elastic Ca=0.05") {
        let Some(r) = s
            .runs
            .iter()
            .find(|r| r.case == "elastic Ca=0.05 roma3" && r.radius == 0.75 * c.radius)
        else {
            continue;
        };
        let _ = writeln!(
            md,
            "| {} | {} | {:.4} | {:.4} | {} | {} | {} | {} | {:.2} |",
            c.radius,
            r.radius,
            c.run.d_stop,
            r.run.d_stop,
            opt(c.run.k_tau_s, 4),
            opt(r.run.k_tau_s, 4),
            opt(c.run.k_tau_r, 4),
            opt(r.run.k_tau_r, 4),
            r.run.cell_updates / c.run.cell_updates
        );
    }
    let _ = writeln!(
        md,
        "\nThe same runs fitted as φ = φ∞ + C (w/a)^p at fixed orders p = 1, 1.5, 2 in the kernel's support over the radius (w = 4 cosine, 3 roma3; runs with w/a ≤ {WIDTH_RANGE}), each kernel alone and both together. Where one curve in w/a carries both kernels, the joint fit's residual stays at the single fits'; where the kernels agree on φ∞ at every order, the limit is the same physics and its spread over p is the uncertainty that the order leaves.\n\n| quantity | p | kernels | runs | φ∞ | C | rms residual |\n|---|---|---|---|---|---|---|"
    );
    for f in &s.kernel_width {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} |",
            f.quantity,
            f.order,
            f.kernels,
            f.n,
            opt(f.limit, 4),
            opt(f.slope, 4),
            f.rms.map_or("–".into(), |r| format!("{r:.1e}"))
        );
    }
    let _ = writeln!(
        md,
        "\n## Recovery: one exponential or two?\n\nLocal decay time of D after the stop, −Δt/Δln D in kt, over kt ∈ [0, 0.5] and [1, 2]; the fitted kτ_r (eq. 4.2) is a weighted mean of them.\n\n| case | a | early | late | kτ_r (fit) |\n|---|---|---|---|---|"
    );
    for r in &s.runs {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} |",
            r.case,
            r.radius,
            opt(r.decay_early, 4),
            opt(r.decay_late, 4),
            opt(r.run.k_tau_r, 4)
        );
    }
    let _ = writeln!(
        md,
        "\n## Runs\n\n| case | a | cell updates | wall s (as run: one thread two at a time, or two threads alone; see the README) | D − R&P at their last strain |\n|---|---|---|---|---|"
    );
    let mut total = 0.0;
    for r in &s.runs {
        total += r.run.cell_updates;
        let vs = match (r.run.d_at_ref, r.run.d_ref) {
            (Some(x), Some(y)) => format!("{:+.4}", x - y),
            _ => "–".into(),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {:.3e} | {:.0} | {vs} |",
            r.case, r.radius, r.run.cell_updates, r.run.wall_seconds
        );
    }
    let _ = writeln!(md, "\nTotal: {:.3e} cell updates.", total);
    std::fs::write(out.join("ladders.md"), md).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A quick-tier run's numbers as an earlier `ladders.json` holds them (D at the stop set
    /// from the radius, so the ladder's values show where each came from; binary fractions,
    /// because serde_json's default parser can miss a decimal's nearest double by one ulp).
    fn earlier_run(c: &Case, a: Real) -> LadderRun {
        let run: bias::BiasRun = serde_json::from_value(serde_json::json!({
            "label": label(c, a), "radius": a, "mesh_level": 2, "ca": c.ca, "tau": 2.0,
            "re": 0.05, "correction": "hydrodynamic", "kernel": c.kernel,
            "size_radii": [10.0, 10.0, 8.0], "kt_stop": c.shear_kt, "d_stop": 0.25 + a / 64.0,
            "theta_stop": 0.6, "kt_ref": null, "d_at_ref": null, "d_ref": null,
            "k_tau_s": 0.5, "k_tau_r": 0.8, "cell_updates": 1.0, "wall_seconds": 1.0
        }))
        .unwrap();
        LadderRun {
            case: c.name.to_string(),
            radius: a,
            run,
            decay_early: None,
            decay_late: None,
        }
    }

    #[test]
    fn finished_only_takes_runs_whose_folders_are_gone_from_the_earlier_json() {
        let out = std::env::temp_dir().join(format!("ladders-earlier-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir_all(&out).unwrap();
        let cs = cases(false);
        // The earlier report holds every run of the plan but the last case's largest radius.
        let mut runs = Vec::new();
        for (i, c) in cs.iter().enumerate() {
            for &a in &c.radii {
                if !(i == cs.len() - 1 && a == *c.radii.last().unwrap()) {
                    runs.push(earlier_run(c, a));
                }
            }
        }
        let n = runs.len();
        let before = analyse("quick", &cs, runs);
        std::fs::write(
            out.join("ladders.json"),
            serde_json::to_string(&before).unwrap(),
        )
        .unwrap();
        let s = report(&out, false, (None, None), true, true).unwrap();
        assert_eq!(s.runs.len(), n);
        assert_eq!(s.earlier.len(), n);
        let last = cs.last().unwrap();
        assert_eq!(s.missing, vec![label(last, *last.radii.last().unwrap())]);
        let d = s
            .ladders
            .iter()
            .find(|l| l.case == cs[0].name && l.quantity == "D at the stop")
            .unwrap();
        let want: Vec<(Real, Real)> = cs[0].radii.iter().map(|&a| (a, 0.25 + a / 64.0)).collect();
        assert_eq!(d.values, want);
        // The folder's report is now this one; an earlier report of the other tier is not
        // taken.
        let full = Study {
            tier: "full".into(),
            ..before
        };
        std::fs::write(
            out.join("ladders.json"),
            serde_json::to_string(&full).unwrap(),
        )
        .unwrap();
        let s = report(&out, false, (None, None), true, true).unwrap();
        assert!(s.runs.is_empty() && s.earlier.is_empty());
        assert_eq!(s.missing.len(), n + 1);
        // The radius window: only a = 4 of every case.
        let s = report(&out, false, (Some(4.0), Some(4.0)), true, true).unwrap();
        assert_eq!(s.missing.len(), cs.len());
        // The plan of that window: one scene per case, each the member's, nothing run.
        let dirs = plan(&out, false, (Some(4.0), Some(4.0))).unwrap();
        assert_eq!(dirs.len(), cs.len());
        for (d, c) in dirs.iter().zip(&cs) {
            let text = std::fs::read_to_string(d.join("scene.toml")).unwrap();
            let m = ensemble::member(label(c, 4.0), &scene(c, 4.0, 2).unwrap()).unwrap();
            assert_eq!(text, m.scene.to_toml());
            assert!(!RunFolder::new(d).is_finished());
        }
        assert_eq!(plan(&out, false, (Some(4.0), Some(4.0))).unwrap(), dirs);
        // A folder that holds another scene stops the plan before anything is written.
        std::fs::write(dirs[0].join("scene.toml"), "[capsule]\nradius = 4.5\n").unwrap();
        let _ = std::fs::remove_dir_all(&dirs[1]);
        assert!(plan(&out, false, (Some(4.0), Some(4.0)))
            .unwrap_err()
            .contains("another scene"));
        assert!(!dirs[1].exists());
        let _ = std::fs::remove_dir_all(&out);
    }
}
