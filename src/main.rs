//! `capsule`: the command-line tool over [`capsule_lbm::app`]: `check`, `run`, `resume`,
//! `sweep` (or `sweep --plan slurm` and `collect`), `report convergence|tradeoff|extremes`, and the lattice-only `poiseuille` demo.

use capsule_lbm::app::check;
use capsule_lbm::app::run::{self, RunOptions};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "capsule",
    version,
    about = "Capsules in shear flow: D3Q19 MRT lattice Boltzmann + immersed boundary"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Runs a scene: shear, then recovery; writes the time series, checkpoints, summary and
    /// the D_xy(kt) plot into the output folder, which must be new or empty (a folder that
    /// holds other files, or a run, is refused; `resume` continues an unfinished run).
    Run {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
    },
    /// Reports: `convergence` (paper Fig. 3: mesh and lattice studies), `tradeoff` (the
    /// speed-accuracy map `check` reads), `extremes` (the corners of the parameter space:
    /// complete or refused by `check`), `hydrodynamic_radius` (the immersed boundary's
    /// length scale), `moment_radii` (its stresslet and rotlet radii), `normal_mobility` (the
    /// shape velocity of a marker shell under a normal load), `bias` (the error
    /// budget of D against R&P 1998), `small_deformation` (the slope dD/dCa against the exact
    /// 25/4 over radius and mesh), `ladders` (resolution ladders with observed orders and GCIs); each at
    /// `--tier quick` or `full`.
    Report {
        /// Which report.
        what: Report,
        /// `quick` (coarse, minutes) or `full` (the paper's resolutions, many hours).
        #[arg(long, default_value = "quick")]
        tier: String,
        /// Output folder (finished runs in it are reused). Default: `runs/<report>-<tier>`,
        /// e.g. `runs/convergence-quick` (the curated copies in `reports/` are refreshed
        /// by naming them).
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        quiet: bool,
        /// Redraw the figures from the report's saved data without running anything
        /// (`tradeoff`: from `OUT/tradeoff.json`; `convergence`: from `OUT/convergence.json`).
        #[arg(long)]
        replot: bool,
        /// `ladders` only: leave out the radii above this one (a first pass of a long study;
        /// a second invocation without it reuses every finished run).
        #[arg(long)]
        max_radius: Option<f64>,
        /// `ladders` only: leave out the radii below this one (with `--max-radius`, one
        /// radius added to a study).
        #[arg(long)]
        min_radius: Option<f64>,
        /// `ladders` only: run nothing; write the scene of every unfinished run (inside the
        /// radius window) into its folder `OUT/runs/<run>/` and list the folders, each to be
        /// run with `capsule run DIR/scene.toml --out DIR`.
        #[arg(long)]
        plan: bool,
        /// `ladders` only: run nothing, report from the runs already finished and name the
        /// others (a run whose folder is gone is taken from the folder's earlier
        /// `ladders.json` when that holds it, and named so).
        #[arg(long)]
        finished_only: bool,
    },
    /// Runs an ensemble (the sweep file names a base scene and the keys to vary) several runs
    /// at a time, then fits and reports (paper §4: Table 1, Figs. 5-9) into the output folder.
    /// Finished runs are reused, interrupted ones resumed; a failed run does not stop the others.
    ///
    /// With `--plan slurm` nothing is run: each member's resolved scene goes into its own
    /// folder `OUT/runs/<member>/` and Slurm job-array scripts into `OUT/slurm/` (task i runs
    /// member i, or resumes it from its checkpoint); submit them with
    /// `OUT/slurm/submit-members.sh` and build the report with `capsule collect OUT`.
    /// Each task requests `--time` = time factor x `capsule check`'s time estimate of that
    /// member, `--mem` = memory factor x its memory estimate, `--cpus-per-task` = its threads.
    Sweep {
        /// Sweep file (TOML; see `capsule_lbm::app::ensemble`).
        sweep: PathBuf,
        /// Output folder (runs go in `OUT/runs/`, the report in `OUT/ensemble.md`).
        #[arg(long)]
        out: PathBuf,
        #[arg(long)]
        quiet: bool,
        /// Plan the members for a scheduler instead of running them here: `slurm`.
        #[arg(long, value_name = "SCHEDULER")]
        plan: Option<String>,
        /// Slurm partition of the tasks (default: the cluster's default).
        #[arg(long, requires = "plan")]
        partition: Option<String>,
        /// Slurm account the tasks are charged to.
        #[arg(long, requires = "plan")]
        account: Option<String>,
        /// A module the tasks load before running (`module load M`); repeatable.
        #[arg(long = "module", value_name = "M", requires = "plan")]
        modules: Vec<String>,
        /// A further sbatch option, verbatim (e.g. `--sbatch=--qos=short`); repeatable.
        #[arg(
            long = "sbatch",
            value_name = "OPTION",
            requires = "plan",
            allow_hyphen_values = true
        )]
        sbatch: Vec<String>,
        /// Safety factor on the time estimate.
        #[arg(long, default_value_t = 3.0, requires = "plan")]
        time_factor: f64,
        /// Safety factor on the memory estimate.
        #[arg(long, default_value_t = 1.5, requires = "plan")]
        mem_factor: f64,
        /// The shortest --time requested, minutes.
        #[arg(long, default_value_t = 5, requires = "plan")]
        min_minutes: u64,
        /// Lattice threads per member = --cpus-per-task (default: the sweep's
        /// threads_per_run, else 1).
        #[arg(long, requires = "plan")]
        threads: Option<usize>,
        /// Coupled steps timed per member for its time estimate.
        #[arg(long, default_value_t = 10, requires = "plan")]
        time_steps: u64,
        /// The capsule binary the tasks run (default: this binary's path).
        #[arg(long, requires = "plan")]
        capsule_bin: Option<PathBuf>,
    },
    /// Collects a sweep planned with `capsule sweep --plan slurm`: lists every member as
    /// finished, failed (with its error), running, interrupted or not started, and builds the
    /// same report as the local `capsule sweep` from a complete set. An incomplete set is
    /// refused (exit 1) unless `--allow-incomplete`, when the report names the missing runs.
    /// With `twins = true` the first complete collect plans the twins (submit
    /// `OUT/slurm/submit-twins.sh`, then collect again).
    Collect {
        /// The sweep's output folder (the `--out` of the plan).
        dir: PathBuf,
        /// Fit and report from the members that have finished, naming the others.
        #[arg(long)]
        allow_incomplete: bool,
        #[arg(long)]
        quiet: bool,
    },
    /// Continues an interrupted run from its last checkpoint.
    Resume {
        /// The run's output folder.
        dir: PathBuf,
        #[arg(long)]
        quiet: bool,
    },
    /// Draws a run's D_xy(kt) figure (`d_xy.svg`, with the fits of eqs. 4.1-4.2) again from
    /// its folder's `scene.toml` and `timeseries.csv`, in the current plotting style; runs
    /// nothing.
    Replot {
        /// The run's output folder.
        dir: PathBuf,
    },
    /// Scales a finished run's kτ_s and kτ_r by its own marker shell's normal mobility
    /// (measured now in two periodic boxes: seconds at a ≤ 8, about 1.5 min of one core at
    /// a = 12.5; at the run's τ and viscosity ratio; `reports/normal_mobility/`): kτ · r∞ · a/a_m.
    /// It removes kτ_r's resolution error at Ca ≤ 0.05 without bending for V = 1, η = 0 and for
    /// V = 0.2; the `tested` column and `mobility.json`'s note say where it does not. Writes
    /// `mobility.json` into each run folder.
    Mobility {
        /// Finished run folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
    },
    /// Validates a scene and prints the derived lattice parameters and the cost of the run.
    Check {
        /// Scene file (TOML; see `capsule_lbm::scene` for every key).
        scene: PathBuf,
        /// Coupled steps timed to estimate the wall time, in each of three rounds whose fastest
        /// counts (0: no timing).
        #[arg(long, default_value_t = 10)]
        time_steps: u64,
        /// The speed-accuracy map (`capsule report tradeoff`) for the expected error.
        /// Default: the map built into the binary (`reports/tradeoff/tradeoff.json` of its
        /// source tree), so `check` finds one wherever it runs.
        #[arg(long)]
        map: Option<PathBuf>,
        /// Relative D error to reach: prints the radius the map's law needs and the cheapest
        /// mapped run that reached it.
        #[arg(long)]
        target_error: Option<f64>,
        /// Where the run would write: the disk whose free space the output volume is set
        /// against.
        #[arg(long, default_value = ".")]
        out: PathBuf,
    },
    /// Lattice-only demo: plane Poiseuille flow between resting walls, against the exact
    /// parabola with the scheme's slip constant.
    Poiseuille {
        /// Output folder (created; an existing summary.json is not overwritten).
        #[arg(long, default_value = "runs/poiseuille")]
        out: PathBuf,
        /// Channel width H in lattice nodes.
        #[arg(long, default_value_t = 32)]
        width: usize,
        /// Relaxation time τ of the viscous moments (> 1/2).
        #[arg(long, default_value_t = 0.8)]
        tau: f64,
        /// Forcing scheme: paper (Lallemand–Luo, eqs. 2.2–2.3) or guo.
        #[arg(long, default_value = "paper")]
        forcing: String,
    },
}

/// Runs `f` on a worker of a rayon pool of the default size (`RAYON_NUM_THREADS`, else the
/// cores), so that the step's parallel loops are split by a thread that takes part in them
/// instead of being handed from the main thread to the pool and waited for at every loop: on
/// one thread (a = 4, V = 2, 4480 steps) that hand-over was about a fifth of the run's profile
/// (waking the worker, futex waits). The result does not depend on it: the split is the same
/// and every loop is thread-count independent.
fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    match rayon::ThreadPoolBuilder::new().build() {
        Ok(pool) => pool.install(f),
        Err(_) => f(),
    }
}

fn main() {
    // Arrays of 1 MiB and more always get their own mapping, returned to the kernel when
    // freed. glibc's default threshold rises to 32 MiB after the first large free, after which
    // a VTK frame's per-field arrays come from the heap and stay resident after the frame
    // (measured: 32-37.5 B per cell kept, a = 8 and 11); with a fixed threshold the peak is
    // what the run holds plus its largest transient, as `resources` estimates it.
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets an allocator parameter, before any thread exists.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 20);
    }
    // A closed pipe ends the program quietly, as it does any Unix tool (`capsule check S | head`
    // panicked with "failed printing to stdout: Broken pipe"). Rust ignores SIGPIPE by default,
    // which turns the closed pipe into an error on the next print.
    #[cfg(unix)]
    // SAFETY: resets one signal's disposition to the default, before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let res = on_pool(move || match cli.cmd {
        Cmd::Check {
            scene,
            time_steps,
            map,
            target_error,
            out,
        } => check::check(&scene, time_steps, map.as_deref(), target_error, &out),
        Cmd::Run { scene, out, quiet } => check::read_scene(&scene).and_then(|s| {
            let opts = RunOptions {
                quiet,
                ..Default::default()
            };
            run::run(&s, &out, &opts)
                .map(|plot| println!("plot: {}", plot.display()))
                .map_err(|e| e.to_string())
        }),
        Cmd::Report {
            what,
            tier,
            out,
            quiet,
            replot: false,
            max_radius,
            min_radius,
            plan,
            finished_only,
        } => report(
            what,
            &tier,
            out,
            quiet,
            (min_radius, max_radius),
            plan,
            finished_only,
        ),
        Cmd::Report {
            what,
            out,
            replot: true,
            ..
        } => replot(what, out),
        Cmd::Mobility { dirs } => {
            println!(
                "| run | a | a_m | r_inf | factor | k tau_s | scaled | k tau_r | scaled | tested |"
            );
            println!("|---|---|---|---|---|---|---|---|---|---|");
            let pair = |v: Option<[f64; 2]>| {
                v.map_or("– | –".to_string(), |[r, s]| format!("{r:.4} | {s:.4}"))
            };
            for dir in &dirs {
                let m = capsule_lbm::app::normal_mobility::scale_run(dir)?;
                println!(
                    "| {} | {} | {:.3} | {:.5} | {:.5} | {} | {} | {} |",
                    dir.display(),
                    m.radius,
                    m.marker_radius,
                    m.r_inf,
                    m.factor,
                    pair(m.k_tau_s),
                    pair(m.k_tau_r),
                    if m.tested { "yes" } else { "no" }
                );
            }
            Ok(())
        }
        Cmd::Replot { dir } => run::replot(&dir)
            .map(|plot| println!("plot: {}", plot.display()))
            .map_err(|e| e.to_string()),
        Cmd::Resume { dir, quiet } => {
            let opts = RunOptions {
                quiet,
                ..Default::default()
            };
            run::resume(&dir, &opts)
                .map(|plot| println!("plot: {}", plot.display()))
                .map_err(|e| e.to_string())
        }
        Cmd::Sweep {
            sweep,
            out,
            quiet,
            plan: None,
            ..
        } => capsule_lbm::app::ensemble::sweep(&sweep, &out, quiet)
            .map_err(|e| e.to_string())
            .and_then(|o| {
                println!("report: {}", out.join("ensemble.md").display());
                if o.failed > 0 {
                    Err(format!(
                        "{} of {} runs failed (see the report)",
                        o.failed, o.runs
                    ))
                } else {
                    Ok(())
                }
            }),
        Cmd::Sweep {
            sweep,
            out,
            quiet,
            plan: Some(scheduler),
            partition,
            account,
            modules,
            sbatch,
            time_factor,
            mem_factor,
            min_minutes,
            threads,
            time_steps,
            capsule_bin,
        } => {
            use capsule_lbm::app::ensemble::cluster;
            if scheduler != "slurm" {
                Err(format!(
                    "--plan `{scheduler}`: the scheduler planned for is `slurm`"
                ))
            } else {
                let o = cluster::SlurmOptions {
                    partition,
                    account,
                    modules,
                    sbatch,
                    time_factor,
                    mem_factor,
                    min_minutes,
                    threads,
                    time_steps,
                    capsule: capsule_bin,
                };
                cluster::plan(&sweep, &out, &o, quiet)
                    .map(|p| {
                        let n = p.plan.stages[0].members.len();
                        println!("plan: {n} members in {}", out.join("plan.json").display());
                        println!("submit: {}", p.submit.display());
                        println!("then: capsule collect {}", out.display());
                    })
                    .map_err(|e| e.to_string())
            }
        }
        Cmd::Collect {
            dir,
            allow_incomplete,
            quiet,
        } => {
            use capsule_lbm::app::ensemble::cluster;
            cluster::collect(&dir, allow_incomplete, quiet)
                .map_err(|e| e.to_string())
                .and_then(|c| {
                    print!("{}", cluster::listing(&c));
                    for n in &c.next {
                        println!("next: {n}");
                    }
                    println!("report: {}", dir.join("ensemble.md").display());
                    if !c.missing.is_empty() {
                        println!(
                            "INCOMPLETE: {} run(s) missing from the report (named on it)",
                            c.missing.len()
                        );
                    }
                    if c.failed > 0 {
                        Err(format!(
                            "{} of {} runs failed (see the report)",
                            c.failed, c.runs
                        ))
                    } else {
                        Ok(())
                    }
                })
        }
        Cmd::Poiseuille {
            out,
            width,
            tau,
            forcing,
        } => capsule_lbm::app::poiseuille::demo(out, width, tau, &forcing),
    });
    if let Err(e) = res {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}

/// `capsule report WHAT --replot --out DIR`: the figures again from the saved data.
fn replot(what: Report, out: Option<PathBuf>) -> Result<(), String> {
    let Some(out) = out else {
        return Err("--replot needs --out DIR, the folder of the report to redraw".into());
    };
    match what {
        Report::Convergence => {
            for f in capsule_lbm::app::convergence::replot(&out)? {
                println!("figure: {}", out.join(f).display());
            }
            Ok(())
        }
        Report::Tradeoff => {
            let p = out.join("tradeoff.json");
            let text = std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))?;
            let map: capsule_lbm::app::tradeoff::Map =
                serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))?;
            for f in capsule_lbm::app::tradeoff::plot_work_precision(&out, &map)? {
                println!("figure: {}", out.join(f).display());
            }
            Ok(())
        }
        _ => Err(format!(
            "--replot: only `tradeoff` and `convergence` keep the data of their figures in their report folder; run `capsule report {}` again",
            what.name()
        )),
    }
}

/// The reports of `capsule report`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Report {
    /// Paper Fig. 3: mesh and lattice convergence of the steady deformation.
    Convergence,
    /// The speed-accuracy map (error against cost of each numerical knob).
    Tradeoff,
    /// The corners of the parameter space: complete, or refused by `check`.
    Extremes,
    /// The immersed boundary's hydrodynamic radius: a_h - a of a translating marker shell
    /// against Hasimoto's periodic drag, per kernel.
    #[value(name = "hydrodynamic_radius", alias = "hydrodynamic-radius")]
    HydrodynamicRadius,
    /// The stresslet and rotlet radii: a_S - a and a_R - a of a marker shell loaded with a
    /// rigid sphere's straining or rotating traction, per kernel.
    #[value(name = "moment_radii", alias = "moment-radii")]
    MomentRadii,
    /// The normal mobility of a marker shell: the shape velocity a normal l = 2 traction
    /// gives it, against the continuum's (4/35), and its order in a.
    #[value(name = "normal_mobility", alias = "normal-mobility")]
    NormalMobility,
    /// The error budget of the elastic capsule's D against Ramanujan & Pozrikidis 1998, with
    /// and without the radius correction (capillary and radius ladders).
    Bias,
    /// The elastic capsule's slope dD/dCa at small Ca against the small-deformation limit
    /// 25/4 (Barthes-Biesel & Rallison 1981) over radius and mesh, with and without the
    /// correction.
    #[value(name = "small_deformation", alias = "small-deformation")]
    SmallDeformation,
    /// Resolution ladders of D, θ, kτ_s and kτ_r (elastic Ca = 0.05 and 0.2, V = 5, η = 10)
    /// with observed orders, Richardson limits and grid convergence indices.
    Ladders,
}

impl Report {
    fn name(self) -> &'static str {
        match self {
            Report::Convergence => "convergence",
            Report::Tradeoff => "tradeoff",
            Report::Extremes => "extremes",
            Report::HydrodynamicRadius => "hydrodynamic_radius",
            Report::MomentRadii => "moment_radii",
            Report::NormalMobility => "normal_mobility",
            Report::Bias => "bias",
            Report::SmallDeformation => "small_deformation",
            Report::Ladders => "ladders",
        }
    }
}

fn report(
    what: Report,
    tier: &str,
    out: Option<PathBuf>,
    quiet: bool,
    radii: (Option<f64>, Option<f64>),
    plan: bool,
    finished_only: bool,
) -> Result<(), String> {
    use capsule_lbm::app::convergence::{self, Tier};
    if plan && !matches!(what, Report::Ladders) {
        return Err("--plan is for `report ladders` only".to_string());
    }
    let tier = match tier {
        "quick" => Tier::Quick,
        "full" => Tier::Full,
        t => return Err(format!("--tier `{t}`: expected `quick` or `full`")),
    };
    let out = out.unwrap_or_else(|| {
        let t = if tier == Tier::Full { "full" } else { "quick" };
        PathBuf::from("runs").join(format!("{}-{t}", what.name()))
    });
    let out = out.as_path();
    match what {
        Report::Convergence => {
            let studies = convergence::report(tier, out, quiet)?;
            for s in &studies {
                match &s.richardson {
                    Some(r) => println!(
                        "{}: order {:.2}, Richardson D = {:.5}",
                        s.name, r.order, r.d_extrapolated
                    ),
                    None => println!("{}: {}", s.name, s.note),
                }
            }
            println!("report: {}", out.join("convergence.md").display());
            Ok(())
        }
        Report::Tradeoff => {
            let map = capsule_lbm::app::tradeoff::report(out, tier == Tier::Quick, quiet)?;
            for r in &map.references {
                println!("{}: reference D = {:.5} ({})", r.case, r.d_stop, r.how);
            }
            println!("report: {}", out.join("tradeoff.md").display());
            Ok(())
        }
        Report::Extremes => {
            // quick: a = 4, 320 triangles (the gate's); full: a = 6, 1280 triangles.
            let (a, level) = if tier == Tier::Full {
                (6.0, 3)
            } else {
                (4.0, 2)
            };
            let rows = capsule_lbm::app::extremes::report(out, a, level)?;
            let bad = rows
                .iter()
                .filter(|(c, o)| !capsule_lbm::app::extremes::as_expected(c, o))
                .count();
            println!("report: {}", out.join("extremes.md").display());
            if bad > 0 {
                return Err(format!(
                    "{bad} corners did not do what they were expected to"
                ));
            }
            Ok(())
        }
        Report::HydrodynamicRadius => {
            let ms = capsule_lbm::app::hydrodynamic_radius::report(out, tier == Tier::Full, quiet)?;
            println!(
                "{} runs; report: {}",
                ms.len(),
                out.join("hydrodynamic_radius.md").display()
            );
            Ok(())
        }
        Report::MomentRadii => {
            let ms = capsule_lbm::app::moment_radii::report(out, tier == Tier::Full, quiet)?;
            println!(
                "{} runs; report: {}",
                ms.len(),
                out.join("moment_radii.md").display()
            );
            Ok(())
        }
        Report::NormalMobility => {
            let r = capsule_lbm::app::normal_mobility::report(out, tier == Tier::Full, quiet)?;
            println!(
                "{} shells; report: {}",
                r.convergence.len() + r.capsules.len(),
                out.join("normal_mobility.md").display()
            );
            Ok(())
        }
        Report::Ladders if plan => {
            let full = tier == Tier::Full;
            let dirs = capsule_lbm::app::ladders::plan(out, full, radii)?;
            for d in &dirs {
                println!("{}", d.display());
            }
            println!(
                "{} run(s) planned: capsule run DIR/scene.toml --out DIR for each, then capsule report ladders --tier {} --out {} --finished-only",
                dirs.len(),
                if full { "full" } else { "quick" },
                out.display()
            );
            Ok(())
        }
        Report::Ladders => {
            let s = capsule_lbm::app::ladders::report(
                out,
                tier == Tier::Full,
                radii,
                finished_only,
                quiet,
            )?;
            println!(
                "{} runs; report: {}",
                s.runs.len(),
                out.join("ladders.md").display()
            );
            Ok(())
        }
        Report::SmallDeformation => {
            let s = capsule_lbm::app::small_deformation::report(out, tier == Tier::Full, quiet)?;
            for g in &s.ladders {
                if let Some(x) = &g.gci {
                    println!(
                        "{}, {}: dD/dCa -> {:.4} at order {:.2} (25/4 = 6.25), GCI {:.2} %",
                        g.series,
                        g.correction,
                        x.extrapolated,
                        x.order,
                        100.0 * x.gci
                    );
                }
            }
            println!(
                "{} runs; report: {}",
                s.runs.len(),
                out.join("small_deformation.md").display()
            );
            Ok(())
        }
        Report::Bias => {
            let s = capsule_lbm::app::bias::report(out, tier == Tier::Full, quiet)?;
            if let Some(b) = &s.budget {
                println!(
                    "a = {}: total {:+.4} against R&P, remainder {:+.4}",
                    b.radius, b.total, b.remainder
                );
            }
            println!(
                "{} runs; report: {}",
                s.runs.len(),
                out.join("bias.md").display()
            );
            Ok(())
        }
    }
}
