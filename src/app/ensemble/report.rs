//! The report of a sweep (paper §4): every run's fitted times (eqs. 4.1–4.2), the bilinear fits
//! kτ = aη + bV + c of each ensemble (eqs. 4.5–4.6) in the layout of the paper's Table 1 beside
//! the published row, the plots against V and η, the artificial-viscosity comparison (eqs.
//! 4.7–4.8, Figs. 6–7), the normalised times against Ca and Eb (Fig. 5) and the limitation
//! pairs (Figs. 8–9).
//!
//! An ensemble is the set of runs that differ only in V and η. A run whose fit failed is listed
//! with the reason and left out of the bilinear fit; an ensemble of fewer than four fitted runs,
//! or one where V or η does not vary, gets a message instead of coefficients.

use crate::analysis::convergence::richardson_at_order;
use crate::analysis::fits::{self, Bilinear};
use crate::io::{HistoryRow, RunFolder};
use crate::report::plot::{self, Marker, Plot, Series};
use crate::scene::Scene;
use crate::Real;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One fitted time of one run.
#[derive(Clone, Debug, Serialize)]
pub struct Time {
    /// The fitted time kτ (eq. 4.1 or 4.2), dimensionless.
    pub k_tau: Real,
    /// D_max (response) or D_stop (recovery).
    pub amplitude: Real,
    /// The fit's coefficient of determination.
    pub r2: Real,
    /// τ over the elastic time τ_e = V μ_a a / E_s.
    pub over_tau_e: Real,
    /// τ over the bending time τ_b = V μ_a a³ / E_B; `None` without bending.
    pub over_tau_b: Option<Real>,
}

/// One run as the report sees it.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// The run's label (its varied values).
    pub label: String,
    /// The run folder.
    pub dir: PathBuf,
    /// The run's resolved scene.
    #[serde(skip)]
    pub scene: Scene,
    /// `None` when the run finished; the error otherwise.
    pub failed: Option<String>,
    /// The response fit or why there is none.
    pub s: Result<Time, String>,
    /// The recovery fit or why there is none.
    pub r: Result<Time, String>,
    /// Wall seconds the run took, from its summary.
    pub wall_seconds: Real,
}

impl Row {
    /// Reads a run folder's `summary.json`; `failed` is the run's error when it did not finish.
    pub fn read(label: &str, dir: &Path, scene: &Scene, failed: Option<String>) -> Row {
        let mut row = Row {
            label: label.into(),
            dir: dir.into(),
            scene: scene.clone(),
            failed: failed.clone(),
            s: Err("the run did not finish".into()),
            r: Err("the run did not finish".into()),
            wall_seconds: Real::NAN,
        };
        if failed.is_some() {
            return row;
        }
        let folder = RunFolder::new(dir);
        let p = folder.summary();
        let v = match folder.read_summary() {
            Ok(v) => v,
            Err(e) => {
                row.failed = Some(e);
                return row;
            }
        };
        let time = |key: &str, amp: &str| -> Result<Time, String> {
            let f = &v[key];
            if let Some(e) = f.get("error").and_then(|e| e.as_str()) {
                return Err(e.to_string());
            }
            let num = |k: &str| {
                f.get(k)
                    .and_then(|x| x.as_f64())
                    .ok_or(format!("{}: no {key}.{k}", p.display()))
            };
            Ok(Time {
                k_tau: num("k_tau")?,
                amplitude: num(amp)?,
                r2: num("R2")?,
                over_tau_e: num("tau_over_tau_e")?,
                over_tau_b: f.get("tau_over_tau_b").and_then(|x| x.as_f64()),
            })
        };
        row.s = time("response_fit", "D_max");
        row.r = time("recovery_fit", "D_stop");
        row.wall_seconds = v
            .pointer("/cost/wall_seconds")
            .and_then(|x| x.as_f64())
            .unwrap_or(Real::NAN);
        row
    }

    fn v(&self) -> Real {
        self.scene.physics.v
    }
    fn eta(&self) -> Real {
        self.scene.physics.eta
    }
    fn time(&self, which: Which) -> &Result<Time, String> {
        match which {
            Which::Response => &self.s,
            Which::Recovery => &self.r,
        }
    }
}

/// Response (τ_s, eq. 4.1) or recovery (τ_r, eq. 4.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Which {
    /// The response under shear, τ_s (eq. 4.1).
    Response,
    /// The recovery after the stop, τ_r (eq. 4.2).
    Recovery,
}

impl Which {
    pub(crate) const BOTH: [Which; 2] = [Which::Response, Which::Recovery];
    fn sub(self) -> &'static str {
        match self {
            Which::Response => "s",
            Which::Recovery => "r",
        }
    }
}

/// Runs that differ only in V and η, with their bilinear fits.
#[derive(Clone, Debug, Serialize)]
pub struct Ensemble {
    /// What the runs share, e.g. `Ca = 0.05, Eb = 0, G = 50, a = 5, level 3`.
    pub name: String,
    /// `Ca = 0.05, Eb = 0` (plot titles).
    pub short: String,
    pub(crate) ca: Real,
    pub(crate) eb: Real,
    /// Indices into the rows.
    pub rows: Vec<usize>,
    /// Eq. 4.5 fit, or why there is none.
    pub fit_s: Result<Bilinear, String>,
    /// Eq. 4.6 fit, or why there is none.
    pub fit_r: Result<Bilinear, String>,
    /// The same two fits with the membrane viscosity scaled by the outer fluid's viscosity,
    /// η_a = μ_s/(a μ_a) = Vη, in place of the paper's η = μ_s/(a μ_c): a diagnostic of which
    /// definition makes the times bilinear.
    pub fit_s_mu_a: Result<Bilinear, String>,
    /// The recovery's fit with η_a in place of η.
    pub fit_r_mu_a: Result<Bilinear, String>,
    /// The same fits (in η) from the paper's one-V designs inside this ensemble.
    pub one_v: Vec<OneV>,
    /// Runs left out of a fit, and why.
    pub left_out: Vec<String>,
}

impl Ensemble {
    pub(crate) fn fit(&self, which: Which) -> &Result<Bilinear, String> {
        self.fit_in(which, false)
    }
    /// The fit of `which` in the paper's η, or in η_a = Vη when `outer`.
    pub(crate) fn fit_in(&self, which: Which, outer: bool) -> &Result<Bilinear, String> {
        match (which, outer) {
            (Which::Response, false) => &self.fit_s,
            (Which::Recovery, false) => &self.fit_r,
            (Which::Response, true) => &self.fit_s_mu_a,
            (Which::Recovery, true) => &self.fit_r_mu_a,
        }
    }
    /// The smallest V of the ensemble: the base of the artificial-viscosity comparison.
    pub(crate) fn base_v(&self, rows: &[Row]) -> Real {
        self.rows
            .iter()
            .map(|&i| rows[i].v())
            .fold(Real::INFINITY, Real::min)
    }
}

/// The figures' caption: the resolution a, N, τ of the runs (of the first when they differ).
fn caption(rows: &[&Row]) -> String {
    let Some(r) = rows.first() else {
        return String::new();
    };
    let sc = &r.scene;
    let res = plot::resolution(
        sc.capsule.radius,
        crate::membrane::Mesh::icosphere_triangles(sc.capsule.mesh_level),
        sc.numerics.tau,
    );
    let same = rows.iter().all(|x| {
        x.scene.capsule.radius == sc.capsule.radius
            && x.scene.capsule.mesh_level == sc.capsule.mesh_level
            && x.scene.numerics.tau == sc.numerics.tau
    });
    if same {
        res
    } else {
        format!("{res} (first run; the runs differ)")
    }
}

/// A scene with V and η removed: the key of its ensemble.
fn ensemble_key(s: &Scene) -> String {
    let mut s = s.clone();
    s.physics.v = 1.0;
    s.physics.eta = 0.0;
    s.to_toml()
}

fn ensemble_name(s: &Scene) -> String {
    format!(
        "Ca = {}, Eb = {}, G = {}, Re = {}, a = {}, level {}",
        s.physics.ca,
        s.physics.eb,
        s.physics.g,
        s.physics.re,
        s.capsule.radius,
        s.capsule.mesh_level
    )
}

/// The bilinear fit (eqs. 4.5–4.6) of `which` over the rows `idx`, in the paper's η or, when
/// `outer`, in η_a = Vη. Runs whose time has no fit are left out and, given `left_out`, named
/// there.
fn fit_rows(
    rows: &[Row],
    idx: &[usize],
    which: Which,
    outer: bool,
    mut left_out: Option<&mut Vec<String>>,
) -> Result<Bilinear, String> {
    let mut x = (Vec::new(), Vec::new(), Vec::new());
    for &i in idx {
        match rows[i].time(which) {
            Ok(t) => {
                x.0.push(if outer {
                    rows[i].eta() * rows[i].v()
                } else {
                    rows[i].eta()
                });
                x.1.push(rows[i].v());
                x.2.push(t.k_tau);
            }
            Err(e) => {
                if let Some(l) = left_out.as_deref_mut() {
                    l.push(format!("{} (kτ_{}): {e}", rows[i].label, which.sub()));
                }
            }
        }
    }
    let distinct = |v: &[Real]| {
        let mut v = v.to_vec();
        v.sort_by(Real::total_cmp);
        v.dedup();
        v.len()
    };
    if distinct(&x.0) < 2 || distinct(&x.1) < 2 {
        return Err(format!(
            "{} fitted runs with {} values of η and {} of V: a bilinear fit needs both to vary",
            x.2.len(),
            distinct(&x.0),
            distinct(&x.1)
        ));
    }
    fits::bilinear(&x.0, &x.1, &x.2).map_err(|e| e.to_string())
}

/// The fits from the paper's sampling design for Figs. 6–7 (§4.2): V varied at η = 0 and η
/// varied at one V (V = 0.2 for Ca = 0.05, Eb = 0, Fig. 6a/7a; V = 1 for Eb = 0.025, Fig.
/// 6b/7b), an L-shaped subset of a grid in V and η. At one V the columns η and η_a = Vη differ
/// by the factor V only, so the fit in η_a has the same b, c and R² and a_ηa = a/V: both are
/// kept, since at V = 0.2 the paper's slope a reads five times larger in η_a than in η.
#[derive(Clone, Debug, Serialize)]
pub struct OneV {
    /// The V at which η is varied.
    pub v: Real,
    /// Indices into the rows: those with η = 0 and those with V = `v`.
    pub rows: Vec<usize>,
    /// Eq. 4.5 from those rows, in the paper's η.
    pub fit_s: Result<Bilinear, String>,
    /// Eq. 4.6 from those rows, in the paper's η.
    pub fit_r: Result<Bilinear, String>,
    /// Eq. 4.5 from those rows in η_a = Vη.
    pub fit_s_mu_a: Result<Bilinear, String>,
    /// Eq. 4.6 from those rows in η_a = Vη.
    pub fit_r_mu_a: Result<Bilinear, String>,
}

impl OneV {
    fn fit_in(&self, which: Which, outer: bool) -> &Result<Bilinear, String> {
        match (which, outer) {
            (Which::Response, false) => &self.fit_s,
            (Which::Recovery, false) => &self.fit_r,
            (Which::Response, true) => &self.fit_s_mu_a,
            (Which::Recovery, true) => &self.fit_r_mu_a,
        }
    }
}

/// The V at which the paper varies η for the ensemble (Ca, Eb) (§4.2, Figs. 6–7), where it
/// says: V = 0.2 for Ca = 0.05, Eb = 0 and V = 1 for Ca = 0.05, Eb = 0.025; not stated for
/// Ca = 0.2.
fn paper_one_v(ca: Real, eb: Real) -> Option<Real> {
    let is = |x: Real, y: Real| (x - y).abs() < 1e-12;
    match (is(ca, 0.05), is(eb, 0.0), is(eb, 0.025)) {
        (true, true, _) => Some(0.2),
        (true, _, true) => Some(1.0),
        _ => None,
    }
}

/// The one-V designs inside the ensemble `idx`: for each V at which at least two η > 0 were
/// run, the rows at η = 0 (at least two values of V) and those at that V. None when the
/// ensemble has no such subset smaller than itself.
fn one_v_designs(rows: &[Row], idx: &[usize]) -> Vec<OneV> {
    let mut vs: Vec<Real> = idx.iter().map(|&i| rows[i].v()).collect();
    vs.sort_by(Real::total_cmp);
    vs.dedup();
    let at_zero = idx.iter().filter(|&&i| rows[i].eta() == 0.0).count();
    if at_zero < 2 {
        return Vec::new();
    }
    vs.into_iter()
        .filter(|&v| {
            idx.iter()
                .filter(|&&i| rows[i].v() == v && rows[i].eta() > 0.0)
                .count()
                >= 2
        })
        .filter_map(|v| {
            let sub: Vec<usize> = idx
                .iter()
                .copied()
                .filter(|&i| rows[i].eta() == 0.0 || rows[i].v() == v)
                .collect();
            (sub.len() < idx.len()).then(|| OneV {
                v,
                fit_s: fit_rows(rows, &sub, Which::Response, false, None),
                fit_r: fit_rows(rows, &sub, Which::Recovery, false, None),
                fit_s_mu_a: fit_rows(rows, &sub, Which::Response, true, None),
                fit_r_mu_a: fit_rows(rows, &sub, Which::Recovery, true, None),
                rows: sub,
            })
        })
        .collect()
}

/// Groups the rows into ensembles and fits eqs. 4.5–4.6 in each.
pub fn ensembles(rows: &[Row]) -> Vec<Ensemble> {
    let mut groups: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for (i, r) in rows.iter().enumerate() {
        groups.entry(ensemble_key(&r.scene)).or_default().push(i);
    }
    let mut out: Vec<Ensemble> = groups
        .into_values()
        .map(|idx| {
            let sc = &rows[idx[0]].scene;
            let mut left_out = Vec::new();
            let fit_s = fit_rows(rows, &idx, Which::Response, false, Some(&mut left_out));
            let fit_r = fit_rows(rows, &idx, Which::Recovery, false, Some(&mut left_out));
            let fit_s_mu_a = fit_rows(rows, &idx, Which::Response, true, None);
            let fit_r_mu_a = fit_rows(rows, &idx, Which::Recovery, true, None);
            Ensemble {
                name: ensemble_name(sc),
                short: format!("Ca = {}, Eb = {}", sc.physics.ca, sc.physics.eb),
                ca: sc.physics.ca,
                eb: sc.physics.eb,
                one_v: one_v_designs(rows, &idx),
                rows: idx,
                fit_s,
                fit_r,
                fit_s_mu_a,
                fit_r_mu_a,
                left_out,
            }
        })
        .collect();
    out.sort_by(|a, b| a.ca.total_cmp(&b.ca).then(a.eb.total_cmp(&b.eb)));
    out
}

/// V* = V + (a/b)η (eq. 4.7).
pub(crate) fn v_star(f: &Bilinear, v: Real, eta: Real) -> Real {
    v + f.a / f.b * eta
}

/// η* = (b/a)(V* − V) (eq. 4.8).
pub(crate) fn eta_star(f: &Bilinear, v_star: Real, v: Real) -> Real {
    f.b / f.a * (v_star - v)
}

/// An elastic twin (η = 0, V = V*) of a viscoelastic run, for one of the two times.
#[derive(Clone, Debug, Serialize)]
pub struct Twin {
    /// The label of the real-η run.
    pub of: String,
    pub(crate) which: Which,
    pub(crate) v: Real,
    pub(crate) eta: Real,
    pub(crate) v_star: Real,
    /// Whether V* came from the fit in η_a = Vη (`eta_a`) or in the paper's η (`eta`).
    pub(crate) definition: &'static str,
    /// The scene of the twin.
    #[serde(skip)]
    pub scene: Scene,
}

/// The twins the comparison needs: for each ensemble with its fits, each η > 0 run at the
/// ensemble's smallest V, one twin per time with that time's a/b, from the fit in the paper's
/// η (V* = V + (a/b)η, eq. 4.7) and from the fit in η_a = Vη (V* = V + (a/b)Vη).
pub fn twins(rows: &[Row], ens: &[Ensemble]) -> (Vec<Twin>, Vec<String>) {
    let mut out = Vec::new();
    let mut notes = Vec::new();
    for e in ens {
        let base = e.base_v(rows);
        for (definition, which, fit) in [
            ("eta", Which::Response, &e.fit_s),
            ("eta", Which::Recovery, &e.fit_r),
            ("eta_a", Which::Response, &e.fit_s_mu_a),
            ("eta_a", Which::Recovery, &e.fit_r_mu_a),
        ] {
            let Ok(f) = fit else { continue };
            for &i in &e.rows {
                let r = &rows[i];
                if r.eta() <= 0.0 || r.v() != base {
                    continue;
                }
                let eta = if definition == "eta" {
                    r.eta()
                } else {
                    r.eta() * r.v()
                };
                let vs = v_star(f, r.v(), eta);
                let mut scene = r.scene.clone();
                scene.physics.eta = 0.0;
                scene.physics.v = vs;
                // A twin of kτ_s is compared on its response only: the shear phase, which
                // does not depend on what follows it (its kτ_s is the same bits with or
                // without the recovery; 3/7 of a quick-tier twin's steps).
                if which == Which::Response {
                    scene.protocol.recovery_kt = 0.0;
                }
                if let Err(err) = scene.validate() {
                    notes.push(format!(
                        "no twin of {} for kτ_{} ({definition}): V* = {vs:.4} ({err})",
                        r.label,
                        which.sub()
                    ));
                    continue;
                }
                out.push(Twin {
                    of: r.label.clone(),
                    which,
                    v: r.v(),
                    eta: r.eta(),
                    v_star: vs,
                    definition,
                    scene,
                });
            }
        }
    }
    (out, notes)
}

fn pm(x: Real, ci: Real) -> String {
    format!("{x:.4} ± {ci:.4}")
}

/// A published Table 1 row: (a, b, c) and their half-widths.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Published {
    pub(crate) coef: [Real; 3],
    pub(crate) ci95: [Real; 3],
}

/// The paper's Table 1 row for (time, Ca, Eb), if it has one.
pub fn table1(which: Which, ca: Real, eb: Real) -> Option<Published> {
    let text = include_str!("../../../reference-data/table1_paper.csv");
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("time"))
        .find_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let n = |i: usize| f[i].trim().parse::<Real>().unwrap();
            (f[0] == which.sub() && (n(1) - ca).abs() < 1e-12 && (n(2) - eb).abs() < 1e-12).then(
                || Published {
                    coef: [n(3), n(5), n(7)],
                    ci95: [n(4), n(6), n(8)],
                },
            )
        })
}

/// The pair of runs with the closest time `which` among runs of different (V, η) or Ca or Eb.
fn closest_pair(rows: &[Row], which: Which) -> Option<(usize, usize, Real)> {
    let mut best: Option<(usize, usize, Real)> = None;
    for i in 0..rows.len() {
        for j in i + 1..rows.len() {
            let (Ok(a), Ok(b)) = (rows[i].time(which), rows[j].time(which)) else {
                continue;
            };
            let rel = (a.k_tau - b.k_tau).abs() / (0.5 * (a.k_tau + b.k_tau));
            if best.is_none_or(|(_, _, r)| rel < r) {
                best = Some((i, j, rel));
            }
        }
    }
    best
}

/// One Table 1 row (`head`: which time of which fit), followed by the paper's row for
/// (`which`, Ca, Eb) where one exists and whether the 95 % intervals overlap. A missing fit
/// gets dashes and its reason in `msgs`.
fn fit_row(
    md: &mut String,
    head: &str,
    fit: &Result<Bilinear, String>,
    paper: Option<Published>,
    runs: usize,
    msgs: &mut Vec<String>,
) {
    let f = match fit {
        Ok(f) => f,
        Err(m) => {
            let _ = writeln!(md, "| {head} | — | — | — | — | — | {runs} |");
            msgs.push(format!("{head}: no fit: {m}"));
            return;
        }
    };
    let _ = writeln!(
        md,
        "| {head} | {} | {} | {} | {:.4} | {:.2} | {} |",
        pm(f.a, f.ci95[0]),
        pm(f.b, f.ci95[1]),
        pm(f.c, f.ci95[2]),
        f.r2,
        f.b / f.a,
        f.n
    );
    if let Some(p) = paper {
        let agree: Vec<&str> = (0..3)
            .map(|k| {
                let ours = [f.a, f.b, f.c][k];
                if (ours - p.coef[k]).abs() <= f.ci95[k] + p.ci95[k] {
                    "overlap"
                } else {
                    "DISJOINT"
                }
            })
            .collect();
        let _ = writeln!(
            md,
            "| paper, Table 1 | {} ({}) | {} ({}) | {} ({}) | | {:.2} | |",
            pm(p.coef[0], p.ci95[0]),
            agree[0],
            pm(p.coef[1], p.ci95[1]),
            agree[1],
            pm(p.coef[2], p.ci95[2]),
            agree[2],
            p.coef[1] / p.coef[0]
        );
    }
}

const FIT_HEAD: &str = "| kτ | a | b | c | R² | b/a | runs |\n|---|---|---|---|---|---|---|\n";

/// The Table 1 rows of every ensemble (with the paper's η, or with η_a = Vη when `outer`),
/// each followed by the paper's row where one exists and whether the 95 % intervals overlap.
fn table1_rows(md: &mut String, ens: &[Ensemble], outer: bool, msgs: &mut Vec<String>) {
    md.push_str(FIT_HEAD);
    for (gi, e) in ens.iter().enumerate() {
        for which in Which::BOTH {
            let head = format!("kτ_{}({}) [ensemble {gi}]", which.sub(), e.short);
            let paper = table1(which, e.ca, e.eb);
            fit_row(md, &head, e.fit_in(which, outer), paper, e.rows.len(), msgs);
        }
    }
}

/// The fits from the one-V designs (`OneV`) of every ensemble that has them.
fn one_v_section(md: &mut String, ens: &[Ensemble]) {
    if ens.iter().all(|e| e.one_v.is_empty()) {
        return;
    }
    md.push_str("\nThe same fits (in η) from the paper's sampling design of Figs. 6–7 (§4.2): the runs at η = 0 (V varied) and those at one V (η varied), an L-shaped subset of the grid; the paper varies η at V = 0.2 for Ca = 0.05, Eb = 0 and at V = 1 for Eb = 0.025. At one V the fit in η_a = Vη has the same b, c and R² and a_ηa = a/V (rows \"in η_a\", where V ≠ 1).\n\n");
    md.push_str(FIT_HEAD);
    let mut msgs = Vec::new();
    for (gi, e) in ens.iter().enumerate() {
        for o in &e.one_v {
            for outer in [false, true] {
                if outer && o.v == 1.0 {
                    continue;
                }
                for which in Which::BOTH {
                    let head = format!(
                        "kτ_{}({}) [ensemble {gi}, η at V = {}{}{}]",
                        which.sub(),
                        e.short,
                        o.v,
                        if outer { ", in η_a" } else { "" },
                        if paper_one_v(e.ca, e.eb) == Some(o.v) {
                            ", the paper's design"
                        } else {
                            ""
                        }
                    );
                    let paper = table1(which, e.ca, e.eb);
                    let fit = o.fit_in(which, outer);
                    fit_row(md, &head, fit, paper, o.rows.len(), &mut msgs);
                }
            }
        }
    }
    md.push('\n');
    for m in &msgs {
        let _ = writeln!(md, "- {m}");
    }
}

/// Writes `runs.csv`, `ensemble.json`, `ensemble.md` and the plots into `out`. `twins` are
/// the twin runs with their rows (same order). `missing` names the runs of the sweep that are
/// not in `rows` or `twins` because they have not finished (a cluster collect with
/// `--allow-incomplete`); the report then says so first, and `ensemble.json` lists them.
pub fn write(
    out: &Path,
    rows: &[Row],
    ens: &[Ensemble],
    twins: &[(Twin, Row)],
    notes: &[String],
    missing: &[String],
) -> Result<String, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    write_runs_csv(out, rows, twins)?;
    let mut md = String::from("# Sweep report (paper §4)\n\n");
    if !missing.is_empty() {
        let _ = writeln!(
            md,
            "**INCOMPLETE**: {} run(s) of the sweep had not finished when this report was made; the fits below leave them out:\n",
            missing.len()
        );
        for m in missing {
            let _ = writeln!(md, "- MISSING {m}");
        }
        md.push('\n');
    }
    let _ = writeln!(
        md,
        "{} runs ({} failed), {} twins. Times in units of 1/k (kτ). Every run's numbers are in `runs.csv`.\n",
        rows.len(),
        rows.iter().filter(|r| r.failed.is_some()).count(),
        twins.len()
    );
    for r in rows.iter().chain(twins.iter().map(|(_, r)| r)) {
        if let Some(e) = &r.failed {
            let _ = writeln!(md, "- FAILED {}: {e}", r.label);
        }
    }
    let radius = radius_extrapolations(rows, ens);
    table1_section(&mut md, ens, &radius);
    for (gi, e) in ens.iter().enumerate() {
        ensemble_section(&mut md, out, rows, twins, gi, e)?;
    }
    twins_section(&mut md, rows, twins, notes);
    fig5(&mut md, out, rows)?;
    fig8_fig9(&mut md, out, rows)?;
    std::fs::write(crate::io::SweepFolder::new(out).report(), &md).map_err(|e| e.to_string())?;
    write_json(out, rows, ens, &radius, twins, notes, missing)?;
    Ok(md)
}

/// `runs.csv`: one line per run and twin, for Python.
fn write_runs_csv(out: &Path, rows: &[Row], twins: &[(Twin, Row)]) -> Result<(), String> {
    let mut w = csv::Writer::from_path(out.join("runs.csv")).map_err(|e| e.to_string())?;
    w.write_record([
        "label",
        "dir",
        "Ca",
        "Re",
        "V",
        "eta",
        "Eb",
        "G",
        "radius",
        "mesh_level",
        "k_tau_s",
        "D_max",
        "R2_s",
        "k_tau_r",
        "D_stop",
        "R2_r",
        "tau_s_over_tau_e",
        "tau_r_over_tau_e",
        "tau_s_over_tau_b",
        "tau_r_over_tau_b",
        "wall_seconds",
        "error",
    ])
    .map_err(|e| e.to_string())?;
    let all: Vec<&Row> = rows.iter().chain(twins.iter().map(|(_, r)| r)).collect();
    for r in &all {
        let p = &r.scene.physics;
        let t = |x: &Result<Time, String>, f: fn(&Time) -> Option<Real>| {
            x.as_ref()
                .ok()
                .and_then(f)
                .map_or(String::new(), |v| format!("{v}"))
        };
        let err = r
            .failed
            .clone()
            .or(r.s.as_ref().err().map(|e| format!("response: {e}")))
            .or(r.r.as_ref().err().map(|e| format!("recovery: {e}")))
            .unwrap_or_default();
        w.write_record([
            r.label.clone(),
            r.dir.display().to_string(),
            p.ca.to_string(),
            p.re.to_string(),
            p.v.to_string(),
            p.eta.to_string(),
            p.eb.to_string(),
            p.g.to_string(),
            r.scene.capsule.radius.to_string(),
            r.scene.capsule.mesh_level.to_string(),
            t(&r.s, |t| Some(t.k_tau)),
            t(&r.s, |t| Some(t.amplitude)),
            t(&r.s, |t| Some(t.r2)),
            t(&r.r, |t| Some(t.k_tau)),
            t(&r.r, |t| Some(t.amplitude)),
            t(&r.r, |t| Some(t.r2)),
            t(&r.s, |t| Some(t.over_tau_e)),
            t(&r.r, |t| Some(t.over_tau_e)),
            t(&r.s, |t| t.over_tau_b),
            t(&r.r, |t| t.over_tau_b),
            r.wall_seconds.to_string(),
            err,
        ])
        .map_err(|e| e.to_string())?;
    }
    w.flush().map_err(|e| e.to_string())?;

    Ok(())
}

/// The order in 1/a at which the Table 1 coefficients are extrapolated in the radius: the
/// observed order of kτ_r of the corrected elastic capsule, 2.00 through a = 6, 8, 10
/// (`reports/ladders/`, the one time of the ensembles with a measured ladder that far). The
/// report also gives the limit at order 1, so a reader sees how much the assumed order moves it.
pub(crate) const RADIUS_ORDER: Real = 2.0;

/// One coefficient of Table 1 extrapolated in the radius from the two largest radii of
/// ensembles that differ only in a.
#[derive(Clone, Debug, Serialize)]
pub struct RadiusExtrapolation {
    /// `kτ_s` or `kτ_r`, and the ensemble's Ca, Eb.
    pub time: String,
    /// `eta` (the paper's η = μ_s/(a μ_c)) or `eta_a` (η_a = Vη), over the whole grid; with
    /// `, one V = v` appended, over the one-V design at v (`OneV`).
    pub eta: String,
    /// `a`, `b` or `c` of kτ = aη + bV + c.
    pub coef: String,
    /// The ensembles (indices), in increasing radius.
    pub ensembles: Vec<usize>,
    /// Their radii.
    pub radii: Vec<Real>,
    /// The coefficient at each radius.
    pub values: Vec<Real>,
    /// Its 95 % half-width at each radius.
    pub ci95: Vec<Real>,
    /// The limit a → ∞ at [`RADIUS_ORDER`].
    pub limit: Real,
    /// The limit's 95 % half-width, propagated from the two fits' as independent errors:
    /// √((w₂ ci₂)² + (w₁ ci₁)²), w₂ = r^p/(r^p − 1), w₁ = 1/(r^p − 1), r = a₂/a₁.
    pub limit_ci95: Real,
    /// The limit at order 1.
    pub limit_order1: Real,
    /// The paper's value and half-width, where Table 1 has the row.
    pub paper: Option<(Real, Real)>,
}

/// The fit of `which` over the whole grid of `e` (`one_v` None) or over its one-V design at
/// that V, in η_a when `outer`, if there is one.
fn design_fit(e: &Ensemble, which: Which, outer: bool, one_v: Option<Real>) -> Option<&Bilinear> {
    match one_v {
        None => e.fit_in(which, outer).as_ref().ok(),
        Some(v) => e
            .one_v
            .iter()
            .find(|o| o.v == v)
            .and_then(|o| o.fit_in(which, outer).as_ref().ok()),
    }
}

/// Ensembles that differ only in the radius (two or more radii), each group in increasing a,
/// and every coefficient extrapolated from its two largest radii.
pub fn radius_extrapolations(rows: &[Row], ens: &[Ensemble]) -> Vec<RadiusExtrapolation> {
    let radius = |e: &Ensemble| rows[e.rows[0]].scene.capsule.radius;
    let mut groups: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for (gi, e) in ens.iter().enumerate() {
        let mut sc = rows[e.rows[0]].scene.clone();
        sc.capsule.radius = 1.0;
        groups.entry(ensemble_key(&sc)).or_default().push(gi);
    }
    let mut out = Vec::new();
    for mut g in groups.into_values().filter(|g| g.len() >= 2) {
        g.sort_by(|&i, &j| radius(&ens[i]).total_cmp(&radius(&ens[j])));
        let e2 = &ens[g[g.len() - 1]];
        let (a1, a2) = (radius(&ens[g[g.len() - 2]]), radius(e2));
        // The whole grid in η_a and η, then the one-V designs (`OneV`): the paper's where it
        // states one, else every V of the largest radius's.
        let mut designs: Vec<(String, bool, Option<Real>)> =
            vec![("eta_a".into(), true, None), ("eta".into(), false, None)];
        let one_vs: Vec<Real> = match paper_one_v(e2.ca, e2.eb) {
            Some(v) => vec![v],
            None => e2.one_v.iter().map(|o| o.v).collect(),
        };
        for v in one_vs {
            for outer in [true, false] {
                if !(outer && v == 1.0) {
                    let eta = if outer { "eta_a" } else { "eta" };
                    designs.push((format!("{eta}, one V = {v}"), outer, Some(v)));
                }
            }
        }
        for which in Which::BOTH {
            for (eta, outer, one_v) in &designs {
                // Every radius fitted, or this coefficient is left out.
                let Some(fits) = g
                    .iter()
                    .map(|&i| design_fit(&ens[i], which, *outer, *one_v))
                    .collect::<Option<Vec<&Bilinear>>>()
                else {
                    continue;
                };
                let (f1, f2) = (fits[fits.len() - 2], fits[fits.len() - 1]);
                let paper = table1(which, e2.ca, e2.eb);
                for (k, name) in ["a", "b", "c"].into_iter().enumerate() {
                    let x = |f: &&Bilinear| [f.a, f.b, f.c][k];
                    // h = 1/a: the coarse radius first.
                    let lim =
                        |p: Real| richardson_at_order([1.0 / a1, 1.0 / a2], [x(&f1), x(&f2)], p);
                    out.push(RadiusExtrapolation {
                        time: format!("kτ_{}({})", which.sub(), e2.short),
                        eta: eta.clone(),
                        coef: name.into(),
                        ensembles: g.clone(),
                        radii: g.iter().map(|&i| radius(&ens[i])).collect(),
                        values: fits.iter().map(x).collect(),
                        ci95: fits.iter().map(|f| f.ci95[k]).collect(),
                        limit: lim(RADIUS_ORDER),
                        limit_ci95: {
                            let rp = (a2 / a1).powf(RADIUS_ORDER);
                            let (w1, w2) = (1.0 / (rp - 1.0), rp / (rp - 1.0));
                            ((w2 * f2.ci95[k]).powi(2) + (w1 * f1.ci95[k]).powi(2)).sqrt()
                        },
                        limit_order1: lim(1.0),
                        paper: paper.map(|p| (p.coef[k], p.ci95[k])),
                    });
                }
            }
        }
    }
    out
}

/// The coefficients of ensembles that differ only in the radius, extrapolated to a → ∞, beside
/// the paper's, with the count inside the paper's 95 % intervals.
fn radius_section(md: &mut String, xs: &[RadiusExtrapolation]) {
    if xs.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "\n## Extrapolated in the radius\n\nEnsembles that differ only in the radius a. Each coefficient of the two largest radii a₁ < a₂ is extrapolated as X∞ = X₂ + (X₂ − X₁)/((a₂/a₁)^p − 1) with p = {RADIUS_ORDER} (the observed order of kτ_r of the corrected elastic capsule, a = 6, 8, 10: `reports/ladders/`); its ± is the 95 % half-width propagated from the two fits (taken as independent); the column p = 1 shows how far the limit moves if the order were 1 (an uncertainty of the assumed order, not a confidence interval). \"inside\": the limit lies within the paper's value ± its 95 % half-width; \"overlap\": the two intervals overlap.\n"
    );
    let radii = |x: &RadiusExtrapolation| {
        x.radii
            .iter()
            .map(|a| format!("a = {a}"))
            .collect::<Vec<_>>()
            .join(" | ")
    };
    let head = radii(&xs[0]);
    let _ = writeln!(
        md,
        "| kτ | η used | coef | {head} | a → ∞, p = {RADIUS_ORDER} | p = 1 | paper | inside | overlap |\n|---|---|---|{}---|---|---|---|---|",
        "---|".repeat(xs[0].radii.len())
    );
    let mut count = BTreeMap::<&str, (usize, usize, usize)>::new();
    for x in xs {
        let vals: Vec<String> = x
            .values
            .iter()
            .zip(&x.ci95)
            .map(|(v, c)| pm(*v, *c))
            .collect();
        let yes = |b: bool| if b { "yes" } else { "no" };
        let (paper, inside, overlap) = match x.paper {
            Some((p, c)) => {
                let inside = (x.limit - p).abs() <= c;
                let overlap = (x.limit - p).abs() <= c + x.limit_ci95;
                let n = count.entry(x.eta.as_str()).or_default();
                n.2 += 1;
                n.0 += usize::from(inside);
                n.1 += usize::from(overlap);
                (pm(p, c), yes(inside), yes(overlap))
            }
            None => ("—".into(), "—", "—"),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {:.4} | {paper} | {inside} | {overlap} |",
            x.time,
            greek(&x.eta),
            x.coef,
            vals.join(" | "),
            pm(x.limit, x.limit_ci95),
            x.limit_order1
        );
    }
    md.push('\n');
    for (eta, (inside, overlap, n)) in &count {
        let _ = writeln!(
            md,
            "- fitted in {}: of {n} extrapolated coefficients, {inside} inside the paper's 95 % intervals, {overlap} overlapping them",
            greek(eta)
        );
    }
}

/// The bilinear fits in the layout of the paper's Table 1, in η and in η_a = Vη, and what
/// was left out of them.
fn table1_section(md: &mut String, ens: &[Ensemble], radius: &[RadiusExtrapolation]) {
    md.push_str("\n## Bilinear fits, eqs. 4.5–4.6 (layout of the paper's Table 1)\n\n");
    md.push_str("With the paper's definition η = μ_s/(a μ_c):\n\n");
    let mut msgs = Vec::new();
    table1_rows(md, ens, false, &mut msgs);
    md.push_str("\nThe same fits with the membrane viscosity scaled by the outer viscosity, η_a = μ_s/(a μ_a) = Vη: a higher R² here says the times are bilinear in V and η_a rather than in V and η.\n\n");
    table1_rows(md, ens, true, &mut Vec::new());
    md.push('\n');
    for m in &msgs {
        let _ = writeln!(md, "- {m}");
    }
    for e in ens {
        for l in &e.left_out {
            let _ = writeln!(md, "- left out of the fit of {}: {l}", e.name);
        }
    }
    one_v_section(md, ens);
    radius_section(md, radius);
}

/// One ensemble: kτ against V and η with the fits, and Figs. 6–7.
fn ensemble_section(
    md: &mut String,
    out: &Path,
    rows: &[Row],
    twins: &[(Twin, Row)],
    gi: usize,
    e: &Ensemble,
) -> Result<(), String> {
    let _ = writeln!(md, "\n## Ensemble {gi}: {}\n", e.name);
    for which in Which::BOTH {
        tau_plots(md, out, rows, gi, e, which)?;
        if let Ok(f) = e.fit(which) {
            fig6_fig7(md, out, rows, twins, gi, e, which, f)?;
        }
    }
    Ok(())
}

/// kτ of one ensemble against V (one series per η) and against η (one per V), with the
/// bilinear fit's lines.
fn tau_plots(
    md: &mut String,
    out: &Path,
    rows: &[Row],
    gi: usize,
    e: &Ensemble,
    which: Which,
) -> Result<(), String> {
    let s = which.sub();
    let by = |key: fn(&Row) -> Real, other: fn(&Row) -> Real| {
        let mut m: BTreeMap<i64, Vec<(Real, Real)>> = BTreeMap::new();
        for &i in &e.rows {
            if let Ok(t) = rows[i].time(which) {
                m.entry((other(&rows[i]) * 1e6).round() as i64)
                    .or_default()
                    .push((key(&rows[i]), t.k_tau));
            }
        }
        m
    };
    for (xname, key, oname, other) in [
        (
            "V",
            Row::v as fn(&Row) -> Real,
            "eta",
            Row::eta as fn(&Row) -> Real,
        ),
        ("eta", Row::eta, "V", Row::v),
    ] {
        let (xn, on) = (greek(xname), greek(oname));
        let mut plot = Plot::new(
            format!(
                "kτ_{s} against {xn}, {} (markers: runs; dashed: bilinear fit, eq. 4.{})",
                e.short,
                if s == "s" { 5 } else { 6 }
            ),
            xn,
            format!("kτ_{s}"),
        )
        .caption(caption(
            &e.rows.iter().map(|&i| &rows[i]).collect::<Vec<_>>(),
        ));
        for (gk, (o, mut pts)) in by(key, other).into_iter().enumerate() {
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let ov = o as Real / 1e6;
            plot = plot.with(Series::points(format!("{on} = {ov}"), pts.clone()).color(gk));
            if let Ok(f) = e.fit(which) {
                let line: Vec<(Real, Real)> = pts
                    .iter()
                    .map(|&(x, _)| {
                        let (v, eta) = if xname == "V" { (x, ov) } else { (ov, x) };
                        (x, f.a * eta + f.b * v + f.c)
                    })
                    .collect();
                plot = plot.with(Series::fit(format!("fit, {on} = {ov}"), line).color(gk));
            }
        }
        let file = format!("ensemble{gi}_tau_{s}_vs_{xname}.svg");
        plot.write_svg(&out.join(&file))?;
        let _ = writeln!(md, "![]({file})");
    }
    Ok(())
}

/// Figs. 6–7: the artificial-viscosity equivalence of one ensemble (eqs. 4.7–4.8), with the
/// elastic twins where they were run.
#[allow(clippy::too_many_arguments)]
fn fig6_fig7(
    md: &mut String,
    out: &Path,
    rows: &[Row],
    twins: &[(Twin, Row)],
    gi: usize,
    e: &Ensemble,
    which: Which,
    f: &Bilinear,
) -> Result<(), String> {
    let s = which.sub();
    let base = e.base_v(rows);
    let mut squares_v = Vec::new();
    let mut tri_v = Vec::new();
    let mut squares_eta = Vec::new();
    let mut tri_eta = Vec::new();
    for &i in &e.rows {
        let r = &rows[i];
        let Ok(t) = r.time(which) else { continue };
        if r.eta() == 0.0 {
            squares_v.push((r.v(), t.k_tau));
            if r.v() > base {
                tri_eta.push((eta_star(f, r.v(), base), t.k_tau));
            }
        }
        if r.v() == base {
            squares_eta.push((r.eta(), t.k_tau));
            if r.eta() > 0.0 {
                tri_v.push((v_star(f, base, r.eta()), t.k_tau));
            }
        }
    }
    for v in [&mut squares_v, &mut tri_v, &mut squares_eta, &mut tri_eta] {
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    let twin_pts = |def: &str| -> Vec<(Real, Real)> {
        twins
            .iter()
            .filter(|(t, _)| {
                t.which == which
                    && t.definition == def
                    && e.rows.iter().any(|&i| rows[i].label == t.of)
            })
            .filter_map(|(t, r)| r.time(which).as_ref().ok().map(|x| (t.v_star, x.k_tau)))
            .collect()
    };
    let cap = caption(&e.rows.iter().map(|&i| &rows[i]).collect::<Vec<_>>());
    let mut p6 = equivalence_plot(
        format!(
            "Fig. 6: kτ_{s} against V and V* = V + (a/b)η (eq. 4.7), {}",
            e.short
        ),
        "V (squares), V* (triangles; twins: diamonds, crosses)",
        s,
        cap.clone(),
        Series::line_points("η = 0: kτ against V", squares_v),
        Series::points(format!("V = {base}, η > 0: kτ against V*"), tri_v),
    );
    for (def, name, m, c) in [
        ("eta", "elastic twins at V* (fit in η)", Marker::Diamond, 2),
        (
            "eta_a",
            "elastic twins at V* (fit in η_a = Vη)",
            Marker::Cross,
            3,
        ),
    ] {
        let pts = twin_pts(def);
        if !pts.is_empty() {
            p6 = p6.with(Series::points(name, pts).marker(m).color(c));
        }
    }
    let file6 = format!("ensemble{gi}_fig6_tau_{s}.svg");
    p6.write_svg(&out.join(&file6))?;
    let file7 = format!("ensemble{gi}_fig7_tau_{s}.svg");
    equivalence_plot(
        format!(
            "Fig. 7: kτ_{s} against η and η* = (b/a)(V − V_0) (eq. 4.8), {}",
            e.short
        ),
        "η (squares), η* (triangles)",
        s,
        cap,
        Series::line_points(format!("V = {base}: kτ against η"), squares_eta),
        Series::points(format!("η = 0, V > {base}: kτ against η*"), tri_eta),
    )
    .write_svg(&out.join(&file7))?;
    let _ = writeln!(md, "![]({file6}) ![]({file7})");
    Ok(())
}

/// The frame Figs. 6 and 7 share: kτ_s or kτ_r of the runs that vary one quantity alone
/// (squares, joined) and of the runs moved onto its axis by eq. 4.7 or 4.8 (triangles).
fn equivalence_plot(
    title: String,
    x_label: &str,
    s: &str,
    caption: String,
    alone: Series,
    moved: Series,
) -> Plot {
    Plot::new(title, x_label, format!("kτ_{s}"))
        .caption(caption)
        .with(alone.marker(Marker::Square).color(0))
        .with(moved.marker(Marker::Triangle).color(1))
}

/// The twins table: each viscoelastic run against its elastic twin at V*.
fn twins_section(md: &mut String, rows: &[Row], twins: &[(Twin, Row)], notes: &[String]) {
    if !twins.is_empty() || !notes.is_empty() {
        md.push_str("\n## Artificial viscosity (eq. 4.7): each viscoelastic run against its elastic twin at V*\n\n");
        md.push_str("V* from the bilinear fit in the paper's η (V* = V + (a/b)η) or in η_a = Vη (V* = V + (a/b)Vη).\n\n| run | time | fit in | V* | kτ (real η) | kτ (twin) | twin − real | relative |\n|---|---|---|---|---|---|---|---|\n");
        for (t, tr) in twins {
            let real = rows.iter().find(|r| {
                r.label == t.of && r.scene.physics.v == t.v && r.scene.physics.eta == t.eta
            });
            let (Some(real), Ok(tw)) = (
                real.and_then(|r| r.time(t.which).as_ref().ok()),
                tr.time(t.which),
            ) else {
                let _ = writeln!(
                    md,
                    "| {} | kτ_{} | {} | {:.4} | — | — | no fit | |",
                    t.of,
                    t.which.sub(),
                    t.definition,
                    t.v_star
                );
                continue;
            };
            let _ = writeln!(
                md,
                "| {} | kτ_{} | {} | {:.4} | {:.4} | {:.4} | {:+.4} | {:+.1} % |",
                t.of,
                t.which.sub(),
                t.definition,
                t.v_star,
                real.k_tau,
                tw.k_tau,
                tw.k_tau - real.k_tau,
                100.0 * (tw.k_tau / real.k_tau - 1.0)
            );
        }
        for n in notes {
            let _ = writeln!(md, "- {n}");
        }
    }
}

/// Fig. 5: normalised times against Ca (τ/τ_e) and Eb (τ/τ_b), where the rows vary them.
fn fig5(md: &mut String, out: &Path, rows: &[Row]) -> Result<(), String> {
    for (param, file, norm) in [
        ("Ca", "fig5a_tau_over_tau_e_vs_Ca.svg", "tau_e"),
        ("Eb", "fig5b_tau_over_tau_b_vs_Eb.svg", "tau_b"),
    ] {
        let mut groups: BTreeMap<String, Vec<(Real, &Row)>> = BTreeMap::new();
        for r in rows {
            let mut s = r.scene.clone();
            let x = if param == "Ca" {
                std::mem::replace(&mut s.physics.ca, 0.0)
            } else {
                std::mem::replace(&mut s.physics.eb, 0.0)
            };
            groups
                .entry(format!("V = {}, eta = {}|{}", r.v(), r.eta(), s.to_toml()))
                .or_default()
                .push((x, r));
        }
        let normg = greek(norm);
        let mut plot = Plot::new(
            format!("Fig. 5: response and recovery times over {normg} against {param}"),
            param,
            format!("τ / {normg}"),
        )
        .caption(caption(&rows.iter().collect::<Vec<_>>()));
        let mut any = false;
        for (gk, (k, mut v)) in groups.into_iter().enumerate() {
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            if v.len() < 2 {
                continue;
            }
            let name = k.split('|').next().unwrap().to_string();
            for which in Which::BOTH {
                let pts: Vec<(Real, Real)> = v
                    .iter()
                    .filter_map(|(x, r)| {
                        let t = r.time(which).as_ref().ok()?;
                        if param == "Ca" {
                            Some((*x, t.over_tau_e))
                        } else {
                            t.over_tau_b.map(|b| (*x, b))
                        }
                    })
                    .collect();
                if pts.len() >= 2 {
                    any = true;
                    plot = plot.with(
                        Series::line_points(
                            format!("τ_{} / {normg}, {}", which.sub(), greek(&name)),
                            pts,
                        )
                        .color(2 * gk + usize::from(which == Which::Recovery))
                        .marker(if which == Which::Response {
                            Marker::Circle
                        } else {
                            Marker::Square
                        }),
                    );
                }
            }
        }
        if any {
            plot.write_svg(&out.join(file))?;
            let _ = writeln!(md, "\n![]({file})");
        }
    }
    Ok(())
}

/// Figs. 8–9: the pair of runs of nearly equal time with different histories.
fn fig8_fig9(md: &mut String, out: &Path, rows: &[Row]) -> Result<(), String> {
    md.push_str(
        "\n## Limitations (Figs. 8–9): runs of nearly equal time with different histories\n\n",
    );
    for which in Which::BOTH {
        let Some((i, j, rel)) = closest_pair(rows, which) else {
            let _ = writeln!(md, "- kτ_{}: fewer than two fitted runs", which.sub());
            continue;
        };
        let (a, b) = (&rows[i], &rows[j]);
        let (ta, tb) = (
            a.time(which).as_ref().unwrap(),
            b.time(which).as_ref().unwrap(),
        );
        let _ = writeln!(
            md,
            "- kτ_{}: {} ({:.4}, amplitude {:.4}) and {} ({:.4}, amplitude {:.4}): times {:.1} % apart, amplitudes {:.1} %",
            which.sub(),
            a.label,
            ta.k_tau,
            ta.amplitude,
            b.label,
            tb.k_tau,
            tb.amplitude,
            100.0 * rel,
            100.0 * (ta.amplitude - tb.amplitude).abs() / (0.5 * (ta.amplitude + tb.amplitude))
        );
        let (ha, hb) = (
            RunFolder::new(&a.dir).read_history(),
            RunFolder::new(&b.dir).read_history(),
        );
        let stop = |h: &[HistoryRow]| {
            h.iter()
                .filter(|x| x.shear)
                .map(|x| x.kt)
                .fold(0.0, Real::max)
        };
        let pick = |h: &[HistoryRow], theta: bool, amp: Real| -> Vec<(Real, Real)> {
            let t0 = stop(h);
            h.iter()
                .filter(|x| {
                    (which == Which::Response) == x.shear
                        || (which == Which::Recovery && x.kt == t0)
                })
                .map(|x| {
                    (
                        if which == Which::Response {
                            x.kt
                        } else {
                            x.kt - t0
                        },
                        if theta { x.theta } else { x.d_xy / amp },
                    )
                })
                .collect()
        };
        let (fig, xl) = match which {
            Which::Response => ("fig8", "kt"),
            Which::Recovery => ("fig9", "kt - kt_stop"),
        };
        let (amp, fign) = match which {
            Which::Response => ("D_max", "Fig. 8"),
            Which::Recovery => ("D_stop", "Fig. 9"),
        };
        for (theta, q) in [(false, "D_xy"), (true, "theta")] {
            if which == Which::Recovery && theta {
                continue;
            }
            let file = format!("{fig}_equal_tau_{}_{q}.svg", which.sub());
            let (title, yl) = if theta {
                (
                    format!(
                        "{fign}: inclination θ of the two runs whose kτ_{} differ by {:.1} %",
                        which.sub(),
                        100.0 * rel
                    ),
                    "θ (radians)".to_string(),
                )
            } else {
                (
                    format!(
                        "{fign}: D_xy/{amp} of the two runs whose kτ_{} differ by {:.1} %",
                        which.sub(),
                        100.0 * rel
                    ),
                    format!("D_xy / {amp}"),
                )
            };
            let name = |r: &Row, t: &Time| {
                format!(
                    "{} ({amp} = {:.3}, kτ_{} = {:.3})",
                    greek(&r.label),
                    t.amplitude,
                    which.sub(),
                    t.k_tau
                )
            };
            Plot::new(title, xl, yl)
                .caption(format!(
                    "{}; amplitudes {:.1} % apart, so each curve is divided by its own to compare the time scales",
                    caption(&[a, b]),
                    100.0 * (ta.amplitude - tb.amplitude).abs() / (0.5 * (ta.amplitude + tb.amplitude))
                ))
                .with(Series::line(name(a, ta), pick(&ha, theta, ta.amplitude)).color(0))
                .with(Series::line(name(b, tb), pick(&hb, theta, tb.amplitude)).color(1).dashed())
                .write_svg(&out.join(&file))?;
            let _ = writeln!(md, "![]({file})");
        }
    }
    Ok(())
}

/// `eta` and `tau` spelt as the paper does (η, τ) in figure text.
fn greek(s: &str) -> String {
    s.replace("eta", "η").replace("tau", "τ")
}

/// `ensemble.json`: rows, ensembles, twins and notes.
fn write_json(
    out: &Path,
    rows: &[Row],
    ens: &[Ensemble],
    radius: &[RadiusExtrapolation],
    twins: &[(Twin, Row)],
    notes: &[String],
    missing: &[String],
) -> Result<(), String> {
    let mut json = serde_json::json!({
        "rows": rows,
        "ensembles": ens,
        "twins": twins.iter().map(|(t, r)| serde_json::json!({"twin": t, "row": r})).collect::<Vec<_>>(),
        "notes": notes,
    });
    // Both only when there is something to say, so a report of one radius, complete, is
    // unchanged.
    if !radius.is_empty() {
        json["radius_extrapolation"] = serde_json::json!(radius);
    }
    if !missing.is_empty() {
        json["missing"] = serde_json::json!(missing);
    }
    std::fs::write(
        out.join("ensemble.json"),
        serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?,
    )
    .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows on exact bilinear planes kτ = aη + bV + c whose coefficients approach their limits
    /// as 1/a² (the assumed order): the radius extrapolation gives the limits back, the other
    /// ensembles (another Ca) are not mixed in, and the radii come out in increasing order.
    #[test]
    fn radius_extrapolation_recovers_coefficients_converging_at_the_assumed_order() {
        let lim = [0.05, 0.27, 0.40];
        let coef = |a: Real| {
            [
                lim[0] + 0.1 / (a * a),
                lim[1] - 0.5 / (a * a),
                lim[2] + 4.0 / (a * a),
            ]
        };
        let mut rows = Vec::new();
        for (a, ca) in [(8.0, 0.05), (5.0, 0.05), (4.0, 0.1)] {
            for v in [0.2, 1.0, 5.0] {
                for eta in [0.0, 5.0, 10.0] {
                    let mut scene = Scene::default();
                    scene.capsule.radius = a;
                    scene.physics.ca = ca;
                    scene.physics.v = v;
                    scene.physics.eta = eta;
                    let c = coef(a);
                    let t = |k: Real| {
                        Ok(Time {
                            k_tau: k,
                            amplitude: 0.3,
                            r2: 1.0,
                            over_tau_e: 1.0,
                            over_tau_b: None,
                        })
                    };
                    rows.push(Row {
                        label: format!("a={a} V={v} eta={eta}"),
                        dir: PathBuf::new(),
                        scene,
                        failed: None,
                        s: t(c[0] * eta + c[1] * v + c[2]),
                        r: t(c[0] * v * eta + c[1] * v + c[2]),
                        wall_seconds: 0.0,
                    });
                }
            }
        }
        let ens = ensembles(&rows);
        assert_eq!(ens.len(), 3);
        let xs = radius_extrapolations(&rows, &ens);
        // Two times; η and η_a over the grid and over the paper's one-V design of this ensemble
        // (η varied at V = 0.2); three coefficients; only the Ca = 0.05 pair.
        assert_eq!(xs.len(), 24);
        for x in &xs {
            assert_eq!(x.radii, vec![5.0, 8.0]);
            let k = ["a", "b", "c"].iter().position(|c| *c == x.coef).unwrap();
            // kτ_s lies on the plane in η, kτ_r in η_a: there the fits are exact.
            // So are the one-V fits of the same time in the same definition.
            let eta = x.eta.trim_end_matches(", one V = 0.2");
            if (x.time.starts_with("kτ_s") && eta == "eta")
                || (x.time.starts_with("kτ_r") && eta == "eta_a")
            {
                assert!((x.limit - lim[k]).abs() < 1e-12, "{x:?}");
                assert!((x.values[1] - coef(8.0)[k]).abs() < 1e-12, "{x:?}");
            }
        }
        let mut md = String::new();
        radius_section(&mut md, &xs);
        assert!(
            md.contains("| kτ_r(Ca = 0.05, Eb = 0) | η_a | b | "),
            "{md}"
        );
    }

    #[test]
    fn equivalences_invert_and_table1_reads() {
        let f = Bilinear {
            a: 0.0534,
            b: 0.2711,
            c: 0.3986,
            ci95: [0.0; 3],
            r2: 1.0,
            n: 9,
        };
        // Eq. 4.7 then 4.8 gives back η; the twin at V* has the real capsule's kτ on the plane.
        let vs = v_star(&f, 0.2, 10.0);
        assert!((eta_star(&f, vs, 0.2) - 10.0).abs() < 1e-12);
        let real = f.a * 10.0 + f.b * 0.2 + f.c;
        assert!((f.b * vs + f.c - real).abs() < 1e-12);
        let p = table1(Which::Recovery, 0.2, 0.0).unwrap();
        assert_eq!(p.coef, [0.2438, 1.0120, 1.614]);
        assert_eq!(p.ci95[2], 0.162);
        assert!(table1(Which::Response, 0.1, 0.0).is_none());
        assert_eq!(
            table1(Which::Response, 0.05, 0.025).unwrap().coef[0],
            0.0157
        );
    }
}
