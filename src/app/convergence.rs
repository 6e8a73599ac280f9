//! `capsule report convergence` (paper Fig. 3): the steady deformation of the paper's
//! convergence capsule (Ca = 0.05, η = 10, i.e. μ_s = 10 μ_a a at V = 1, G = 50) under mesh
//! refinement at a fixed lattice and under lattice refinement (capsule radius in nodes) at a
//! fixed mesh, with observed orders, Richardson estimates and the error against the cost.
//!
//! Each run lives in its own folder under the report folder; a finished run (its
//! `summary.json` exists) is read, not run again, so an interrupted report resumes. The full
//! tier is the paper's study (levels 3, 4, 5 at a = 12.5; a = 7.5, 10, 12.5, 15 at level 4;
//! τ = 2, kt = 5);
//! the quick tier is a coarse copy that runs in about a minute.

use crate::analysis::convergence::{richardson, Richardson};
use crate::app::run::{self, RunOptions};
use crate::io::RunFolder;
use crate::membrane::Mesh;
use crate::report::plot::{Plot, Series};
use crate::scene::Scene;
use crate::sim::Simulation;
use crate::Real;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Which study.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tier {
    /// A coarse copy of the study that runs in about a minute.
    Quick,
    /// The paper's study (levels 3, 4, 5 at a = 12.5; a = 7.5, 10, 12.5, 15 at level 4).
    Full,
}

/// One run of a study.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StudyPoint {
    pub(crate) radius: Real,
    pub(crate) mesh_level: u32,
    /// The refinement parameter: 1/a for the lattice study, 2^−level for the mesh study.
    pub h: Real,
    /// D_xy at the stop of the shear, the quantity that converges.
    pub d_stop: Real,
    pub(crate) theta_stop: Real,
    pub(crate) steps: Real,
    pub(crate) cell_updates: Real,
    /// Wall seconds the run took, as recorded in its summary (across resumes; includes the
    /// slowdown from whatever else the machine ran meanwhile).
    pub wall_seconds: Real,
    /// Milliseconds per coupled step on this machine with this build, the fastest of five
    /// rounds of twenty steps timed when the report is written.
    pub(crate) step_ms: Real,
    /// `steps × step_ms`: the cost of the run on an otherwise idle machine; the error-vs-cost
    /// plot uses it.
    pub(crate) idle_seconds: Real,
}

/// One refinement study, mesh or lattice, with its observed order where the runs allow one.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Study {
    /// `mesh (fixed lattice)` or `lattice (fixed mesh)`.
    pub name: String,
    /// The runs, coarsest first.
    pub points: Vec<StudyPoint>,
    /// `None` where the differences are not monotone (not in the asymptotic range); `note`
    /// says so.
    pub richardson: Option<Richardson>,
    /// How the order was obtained, or why there is none.
    pub note: String,
}

fn scene(radius: Real, level: u32, tau: Real, shear_kt: Real) -> Scene {
    let text = format!(
        "[capsule]\nradius = {radius}\nmesh_level = {level}\n[physics]\nCa = 0.05\nV = 1.0\neta = 10.0\nG = 50.0\n[protocol]\nshear_kt = {shear_kt}\nrecovery_kt = 0.0\n[numerics]\ntau = {tau}\n[output]\ncheckpoint_every_kt = 0.5\n"
    );
    Scene::from_toml(&text).expect("the convergence scenes are valid")
}

/// The folder of one run of a study.
fn point_dir(out: &Path, radius: Real, level: u32) -> std::path::PathBuf {
    out.join(format!("a{radius}_level{level}"))
}

fn point(
    out: &Path,
    radius: Real,
    level: u32,
    h: Real,
    tau: Real,
    kt: Real,
    quiet: bool,
) -> Result<StudyPoint, String> {
    let dir = RunFolder::new(point_dir(out, radius, level));
    if !dir.is_finished() {
        let opts = RunOptions {
            quiet,
            ..Default::default()
        };
        let sc = scene(radius, level, tau, kt);
        let res = if dir.checkpoint().exists() {
            run::resume(dir.dir(), &opts)
        } else {
            run::run(&sc, dir.dir(), &opts)
        };
        res.map_err(|e| format!("{}: {e}", dir.dir().display()))?;
    }
    let summary = dir.summary();
    let v = dir.read_summary()?;
    let f = |p: &str| {
        v.pointer(p)
            .and_then(|x| x.as_f64())
            .ok_or(format!("{}: no {p}", summary.display()))
    };
    Ok(StudyPoint {
        radius,
        mesh_level: level,
        h,
        d_stop: f("/at_stop/D_xy")?,
        theta_stop: f("/at_stop/theta")?,
        steps: f("/cost/steps")?,
        cell_updates: f("/cost/cell_updates")?,
        wall_seconds: f("/cost/wall_seconds")?,
        step_ms: Real::NAN,
        idle_seconds: Real::NAN,
    })
}

/// Times the point's scene (see [`StudyPoint::step_ms`]): one at a time, after all runs are done,
/// so that the runs' own wall times (often shared with other work) do not set the cost axis.
fn time_point(p: &mut StudyPoint, tau: Real, kt: Real) -> Result<(), String> {
    let sc = scene(p.radius, p.mesh_level, tau, kt);
    let mut sim = Simulation::new(&sc).map_err(|e| e.to_string())?;
    p.step_ms = 1e3 * sim.seconds_per_step(5, 20).map_err(|e| e.to_string())?;
    Ok(())
}

fn study(name: &str, points: Vec<StudyPoint>) -> Study {
    let n = points.len();
    let (richardson, note) = if n >= 3 {
        let h = [points[n - 3].h, points[n - 2].h, points[n - 1].h];
        let d = [
            points[n - 3].d_stop,
            points[n - 2].d_stop,
            points[n - 1].d_stop,
        ];
        match richardson(h, d) {
            Some(r) => (
                Some(r),
                "Richardson fit through the three finest runs".to_string(),
            ),
            None => {
                let (d12, d23) = (d[1] - d[0], d[2] - d[1]);
                let why = if d12.signum() != d23.signum() {
                    format!("are not monotone in h (differences {d12:+.2e}, {d23:+.2e})")
                } else {
                    format!(
                        "are monotone but their differences do not shrink ({d12:+.2e}, then {d23:+.2e})"
                    )
                };
                (
                    None,
                    format!("the three finest runs {why}: not in the asymptotic range, no order"),
                )
            }
        }
    } else {
        (None, format!("{n} runs: an order needs three"))
    };
    Study {
        name: name.into(),
        points,
        richardson,
        note,
    }
}

/// The runs of a tier: (mesh levels at the fixed radius, that radius, radii at the fixed
/// level, that level, τ, kt).
#[allow(clippy::type_complexity)]
fn plan(tier: Tier) -> (Vec<u32>, Real, Vec<Real>, u32, Real, Real) {
    match tier {
        Tier::Full => (
            vec![3u32, 4, 5],
            12.5,
            vec![7.5, 10.0, 12.5, 15.0],
            4u32,
            // τ = 2 (ν = 1/2): three times fewer steps than τ = 1 at the paper's Re; the
            // steady D was measured τ-independent at a = 6 (0.2872, 0.2872, 0.2874 for
            // τ = 1, 1.5, 2), so the time step is not what this study resolves.
            2.0,
            5.0,
        ),
        Tier::Quick => (vec![1u32, 2, 3], 4.0, vec![4.0, 5.0, 6.0], 2u32, 1.5, 1.0),
    }
}

/// Runs (or reads) both studies and writes `convergence.json`, `convergence.md` and the plots
/// into `out`.
pub fn report(tier: Tier, out: &Path, quiet: bool) -> Result<Vec<Study>, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let (levels, fixed_a, radii, fixed_level, tau, kt) = plan(tier);
    let mut mesh = Vec::new();
    for &l in &levels {
        mesh.push(point(
            out,
            fixed_a,
            l,
            0.5f64.powi(l as i32),
            tau,
            kt,
            quiet,
        )?);
    }
    let mut lattice = Vec::new();
    for &a in &radii {
        lattice.push(point(out, a, fixed_level, 1.0 / a, tau, kt, quiet)?);
    }
    // The scene shared by both studies (the fixed radius at the fixed level) is timed once.
    let mut timed: Vec<(Real, u32, Real)> = Vec::new();
    for p in mesh.iter_mut().chain(lattice.iter_mut()) {
        match timed
            .iter()
            .find(|t| t.0 == p.radius && t.1 == p.mesh_level)
        {
            Some(t) => p.step_ms = t.2,
            None => {
                time_point(p, tau, kt)?;
                timed.push((p.radius, p.mesh_level, p.step_ms));
            }
        }
        p.idle_seconds = 1e-3 * p.step_ms * p.steps;
    }
    let studies = vec![
        study("mesh (fixed lattice)", mesh),
        study("lattice (fixed mesh)", lattice),
    ];
    let mut md =
        String::from("# Convergence (paper Fig. 3): Ca = 0.05, eta = 10, G = 50, V = 1\n\n");
    md.push_str(&format!(
        "Tier: {tier:?}; D at the end of the shear phase (kt = {kt}), tau = {tau}, {} threads. \
         'ms/step (timed)' is the fastest of five rounds of twenty coupled steps, timed one \
         scene at a time when this report was written; 'idle s' = steps x that; 'recorded \
         wall s' is what the run took, shared with whatever else the machine ran.\n\n",
        rayon::current_num_threads()
    ));
    for s in &studies {
        md.push_str(&format!("## {}\n\n| radius | level | D_xy | theta | steps | cell updates | ms/step (timed) | idle s | recorded wall s |\n|---|---|---|---|---|---|---|---|---|\n", s.name));
        for p in &s.points {
            md.push_str(&format!(
                "| {} | {} | {:.5} | {:.4} | {} | {:.3e} | {:.2} | {:.1} | {:.1} |\n",
                p.radius,
                p.mesh_level,
                p.d_stop,
                p.theta_stop,
                p.steps,
                p.cell_updates,
                p.step_ms,
                p.idle_seconds,
                p.wall_seconds
            ));
        }
        match &s.richardson {
            Some(r) => md.push_str(&format!(
                "\nObserved order {:.2}; Richardson estimate D = {:.5}. {}\n\n",
                r.order, r.d_extrapolated, s.note
            )),
            None => md.push_str(&format!("\n{}\n\n", s.note)),
        }
    }
    figures(out, &studies, tau, kt)?;
    std::fs::write(out.join("convergence.md"), md).map_err(|e| e.to_string())?;
    std::fs::write(
        out.join("convergence.json"),
        serde_json::to_string_pretty(&studies).map_err(|e| e.to_string())?,
    )
    .map_err(|e| e.to_string())?;
    Ok(studies)
}

/// The figures of a report from its studies: D at the stop against h and the error against
/// the cost for both studies, and (paper Fig. 3) D_xy(kt) of each run where its folder is
/// under `out` (a committed report keeps `convergence.json`, not the runs' time series).
/// Returns the files written.
pub fn figures(out: &Path, studies: &[Study], tau: Real, kt: Real) -> Result<Vec<String>, String> {
    let mut written = Vec::new();
    let mut cost_plot = Plot::new(
        format!("Error against cost: |D − D_Richardson| at kt = {kt} against idle wall time"),
        "idle wall seconds (steps x timed ms/step)",
        "|D - D_Richardson|",
    )
    .caption(format!(
        "Ca = 0.05, η = 10, G = 50, V = 1, τ = {tau}; a and N of each run beside its point"
    ))
    .log_log();
    for s in studies {
        let slug = if s.name.starts_with("mesh") {
            "mesh"
        } else {
            "lattice"
        };
        let mut conv = Plot::new(format!("Convergence, {}: D_xy at the stop against h", s.name), "h", "D_xy at the stop")
            .caption(format!("Ca = 0.05, η = 10, G = 50, V = 1, τ = {tau}, D at kt = {kt}; a and N of each run beside its point"))
            .with(
                Series::points("runs", s.points.iter().map(|p| (p.h, p.d_stop)).collect())
                    .labels(s.points.iter().map(label).collect()),
            );
        if let Some(r) = &s.richardson {
            let (h0, h1) = s
                .points
                .iter()
                .fold((Real::INFINITY, 0.0 as Real), |(a, b), p| {
                    (a.min(p.h), b.max(p.h))
                });
            conv = conv.with(
                Series::fit(
                    format!(
                        "Richardson limit D = {:.5} (order {:.2})",
                        r.d_extrapolated, r.order
                    ),
                    vec![(0.0, r.d_extrapolated), (h1.max(h0), r.d_extrapolated)],
                )
                .color(6),
            );
        }
        conv.write_svg(&out.join(format!("convergence_{slug}.svg")))?;
        written.push(format!("convergence_{slug}.svg"));
        // Paper Fig. 3: D_xy(kt) of every run of the study, where the runs' time series are
        // here.
        let runs: Vec<RunFolder> = s
            .points
            .iter()
            .map(|p| RunFolder::new(point_dir(out, p.radius, p.mesh_level)))
            .collect();
        if !runs.iter().all(|r| r.timeseries().is_file()) {
            continue;
        }
        // Laid out as the paper's Fig. 3: (a) the mesh study labelled by N at a fixed
        // lattice, (b) the lattice study labelled by dx = 1/a (in units of the radius) at a
        // fixed mesh; the fixed resolution goes in the caption.
        let (panel, fixed) = match slug {
            "mesh" => (
                "(a)",
                format!(
                    "a = {} (dx = {})",
                    s.points[0].radius,
                    dx(s.points[0].radius)
                ),
            ),
            _ => (
                "(b)",
                format!("N = {}", Mesh::icosphere_triangles(s.points[0].mesh_level)),
            ),
        };
        let mut curves = Plot::new(
            format!("Paper Fig. 3{panel}: D_xy(kt), {}", s.name),
            "strain kt",
            "D_xy",
        )
        .caption(format!(
            "Ca = 0.05, η = 10, G = 50, V = 1, {fixed}, τ = {tau}; shear from rest to kt = {kt}"
        ));
        for (p, run) in s.points.iter().zip(&runs) {
            let h = run.read_history();
            let name = match slug {
                "mesh" => format!("N = {}", Mesh::icosphere_triangles(p.mesh_level)),
                _ => format!("dx = {} (a = {})", dx(p.radius), p.radius),
            };
            curves = curves.with(Series::line(
                name,
                h.iter().map(|r| (r.kt, r.d_xy)).collect(),
            ));
        }
        curves.write_svg(&out.join(format!("d_xy_{slug}.svg")))?;
        written.push(format!("d_xy_{slug}.svg"));
    }
    for s in studies {
        if let Some(r) = &s.richardson {
            cost_plot = cost_plot.with(
                Series::line_points(
                    s.name.clone(),
                    s.points
                        .iter()
                        .map(|p| (p.idle_seconds, (p.d_stop - r.d_extrapolated).abs()))
                        .collect(),
                )
                .labels(s.points.iter().map(label).collect()),
            );
        }
    }
    cost_plot.write_svg(&out.join("error_vs_cost.svg"))?;
    written.push("error_vs_cost.svg".to_string());
    Ok(written)
}

/// The lattice spacing in units of the radius, 1/a, to three decimals as the paper's Fig. 3
/// gives it (0.133, 0.1, 0.08, 0.067).
fn dx(radius: Real) -> String {
    let s = format!("{:.3}", 1.0 / radius);
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// A run's radius and triangle count, beside its point in the figures.
fn label(p: &StudyPoint) -> String {
    format!(
        "a = {}, N = {}",
        p.radius,
        Mesh::icosphere_triangles(p.mesh_level)
    )
}

/// `capsule report convergence --replot --out DIR`: the figures again from `convergence.json`
/// in `DIR`, without running anything. The tier (hence τ and kt of the captions) is the one
/// whose plan the mesh study's runs are.
pub fn replot(out: &Path) -> Result<Vec<String>, String> {
    let p = out.join("convergence.json");
    let text = std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))?;
    let studies: Vec<Study> =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))?;
    let mesh: Vec<(Real, u32)> = studies
        .first()
        .map(|s| s.points.iter().map(|p| (p.radius, p.mesh_level)).collect())
        .unwrap_or_default();
    let tier = [Tier::Quick, Tier::Full]
        .into_iter()
        .find(|&t| {
            let (levels, a, ..) = plan(t);
            mesh == levels.iter().map(|&l| (a, l)).collect::<Vec<_>>()
        })
        .ok_or_else(|| {
            format!(
                "{}: its mesh study {mesh:?} is not the plan of either tier",
                p.display()
            )
        })?;
    let (.., tau, kt) = plan(tier);
    figures(out, &studies, tau, kt)
}
