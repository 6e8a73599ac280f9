//! `capsule`: the command-line tool over [`capsule_lbm::app`]: `check`, `run`, `resume`,
//! `sweep`, `report convergence|tradeoff|extremes`, and the lattice-only `poiseuille` demo.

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
    /// complete or refused by `check`); each at `--tier quick` or `full`.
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
    },
    /// Runs an ensemble (the sweep file names a base scene and the keys to vary) several runs
    /// at a time, then fits and reports (paper §4: Table 1, Figs. 5-9) into the output folder.
    /// Finished runs are reused, interrupted ones resumed; a failed run does not stop the others.
    Sweep {
        /// Sweep file (TOML; see `capsule_lbm::app::ensemble`).
        sweep: PathBuf,
        /// Output folder (runs go in `OUT/runs/`, the report in `OUT/ensemble.md`).
        #[arg(long)]
        out: PathBuf,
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
    /// Validates a scene and prints the derived lattice parameters and the cost of the run.
    Check {
        /// Scene file (TOML; see `capsule_lbm::scene` for every key).
        scene: PathBuf,
        /// Coupled steps timed to estimate the wall time (0: no timing).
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
    let cli = Cli::parse();
    let res = match cli.cmd {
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
        } => report(what, &tier, out, quiet),
        Cmd::Resume { dir, quiet } => {
            let opts = RunOptions {
                quiet,
                ..Default::default()
            };
            run::resume(&dir, &opts)
                .map(|plot| println!("plot: {}", plot.display()))
                .map_err(|e| e.to_string())
        }
        Cmd::Sweep { sweep, out, quiet } => capsule_lbm::app::ensemble::sweep(&sweep, &out, quiet)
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
        Cmd::Poiseuille {
            out,
            width,
            tau,
            forcing,
        } => capsule_lbm::app::poiseuille::demo(out, width, tau, &forcing),
    };
    if let Err(e) = res {
        eprintln!("error: {e}");
        std::process::exit(1);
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
    /// The error budget of the elastic capsule's D against Ramanujan & Pozrikidis 1998, with
    /// and without the radius correction (capillary and radius ladders).
    Bias,
}

impl Report {
    fn name(self) -> &'static str {
        match self {
            Report::Convergence => "convergence",
            Report::Tradeoff => "tradeoff",
            Report::Extremes => "extremes",
            Report::HydrodynamicRadius => "hydrodynamic_radius",
            Report::Bias => "bias",
        }
    }
}

fn report(what: Report, tier: &str, out: Option<PathBuf>, quiet: bool) -> Result<(), String> {
    use capsule_lbm::app::convergence::{self, Tier};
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
        Report::Bias => {
            let s = capsule_lbm::app::bias::report(out, tier == Tier::Full, quiet)?;
            if let Some(b) = &s.budget {
                println!(
                    "a = {}: total {:+.4} against R&P, remainder {:+.4}",
                    b.radius, b.total, b.remainder
                );
            }
            println!("{} runs; report: {}", s.runs.len(), out.join("bias.md").display());
            Ok(())
        }
    }
}
