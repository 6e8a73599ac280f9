//! Resources known before a run (issue 15): the memory and disk estimate of
//! `capsule_lbm::app::resources` held to what a real run of the `capsule` binary takes, and the
//! refusal of scenes that do not fit, by name, before anything is allocated or written.
//!
//! Claims:
//! - **Memory**: the estimated peak is an upper bound of the measured peak resident memory of
//!   a run (the run's own `VmHWM`, which it writes to `summary.json` after its last large
//!   buffer, the final-state fingerprint), and not a loose one: within 25 % of it on a run
//!   where the lattice is most of the memory (a = 8, 80 × 80 × 64 cells, with checkpoints and
//!   VTK frames, so every transient buffer occurs); the same run resumed from a checkpoint stays
//!   below the estimate too. Not `wait4`'s `ru_maxrss` of the child:
//!   Linux raises a child's `ru_maxrss` to the high-water mark of the image it replaces at
//!   exec, which for a child of this test process is the test process's own peak (the suite's
//!   in-process lattices: 284-295 MB read for a 137 MB run in the full suite; with 250 MB held
//!   by this process, 496-529 MB against the run's own 135.7-137.3 MB).
//! - **Disk**: the bytes the run left in its folder (everything but the checkpoint, which a
//!   finished run deletes) lie within 10 % of the estimate for those items.
//! - **Refusal**: a = 64 under a 6 GiB address-space limit (the report: an abort with
//!   exit 134 and a backtrace) is refused by `check` and `run` with exit 1, naming
//!   `capsule.radius` and the estimate; `run` creates no folder. A VTK cadence of one frame a
//!   step at a = 12.5 (about 14 TB) is refused naming `output.vtk_every_kt`.

use capsule_lbm::app::resources::{estimate, Storage};
use capsule_lbm::scene::Scene;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_capsule");

fn case_dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("target/verification/resources")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// a = 8 in the default box (80 × 80 × 64), Re = 0.2 so that 0.1 kt of shear and 0.04 of
/// recovery take about 270 steps, a checkpoint and a VTK frame every 0.04 kt.
const MEASURED: &str = "[capsule]\nradius = 8.0\nmesh_level = 3\n[physics]\nRe = 0.2\n[protocol]\nshear_kt = 0.1\nrecovery_kt = 0.04\n[numerics]\ntau = 1.0\n[output]\ncheckpoint_every_kt = 0.04\nvtk_every_kt = 0.04\n";

/// Runs the binary and returns (exit code, stderr, peak resident bytes of the child).
fn run_measured(args: &[&str], limit_as: Option<u64>) -> (i32, String, u64) {
    use std::os::unix::process::CommandExt;
    let mut cmd = Command::new(BIN);
    cmd.args(args)
        .env("RAYON_NUM_THREADS", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    if let Some(lim) = limit_as {
        // SAFETY: setrlimit is async-signal-safe; it only lowers this child's own limit.
        unsafe {
            cmd.pre_exec(move || {
                let r = libc::rlimit {
                    rlim_cur: lim as libc::rlim_t,
                    rlim_max: lim as libc::rlim_t,
                };
                if libc::setrlimit(libc::RLIMIT_AS, &r) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
    }
    let mut child = cmd.spawn().expect("capsule binary starts");
    let mut err = String::new();
    {
        use std::io::Read;
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
    }
    let mut status = 0;
    // SAFETY: an all-zero rusage is valid; wait4 fills it for this child.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = child.id() as libc::pid_t;
    // SAFETY: `pid` is our unwaited child; wait4 writes status and rusage.
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut ru) };
    assert_eq!(r, pid, "wait4");
    let code = if libc::WIFEXITED(status) {
        libc::WEXITSTATUS(status)
    } else {
        128 + libc::WTERMSIG(status)
    };
    (code, err, ru.ru_maxrss as u64 * 1024)
}

fn dir_bytes(d: &Path) -> u64 {
    std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().metadata().unwrap().len())
        .sum()
}

/// Measured: 144.12 MB estimated against the run's own peak of 135.7-137.5 MB (ratio
/// 1.048-1.062) over five runs, alone and two side by side in one test process; wait4's
/// ru_maxrss equals that peak to the byte when this process is small, so nothing after the
/// summary raises it.
#[test]
fn estimate_bounds_the_peak_memory_and_the_written_bytes() {
    let dir = case_dir("measured");
    let scene_path = dir.join("scene.toml");
    std::fs::write(&scene_path, MEASURED).unwrap();
    let out = dir.join("run");
    let (code, err, peak) = run_measured(
        &[
            "run",
            scene_path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ],
        None,
    );
    assert_eq!(code, 0, "{err}");
    let scene = Scene::from_toml(MEASURED).unwrap();
    let u = scene.lattice_units().unwrap();
    let e = estimate(&scene, &u, storage(&scene));
    let est = e.memory();
    // The run's own peak (VmHWM of its process image, in summary.json) and this test
    // process's peak so far: wait4's ru_maxrss of a child started by posix_spawn (vfork) is at
    // least the parent's VmHWM, because exec records the shared old image's high-water mark.
    let own = own_peak(&out);
    let parent = capsule_lbm::app::resources::self_status_bytes("VmHWM").unwrap_or(0);
    eprintln!(
        "memory: estimated {est} B, measured peak RSS {peak} B (ratio {:.3}); the run's own VmHWM {own} B (ratio {:.3}); this test process's VmHWM {parent} B",
        est as f64 / peak as f64,
        est as f64 / own.max(1) as f64
    );
    assert!(own > 0, "no peak_resident_bytes in the run's summary.json");
    assert!(
        est >= own,
        "the estimate {est} is below the run's measured peak {own}"
    );
    // 25 %: the estimate counts the transients at their full size and the process at a
    // round 12 MiB; measured ratio 1.048-1.062 (above).
    assert!(
        (est as f64) < 1.25 * own as f64,
        "the estimate {est} is more than 25 % above the run's measured peak {own}"
    );
    let written = dir_bytes(&out);
    let expected: u64 = e
        .disk
        .iter()
        .filter(|i| !i.what.starts_with("checkpoint"))
        .map(|i| i.bytes)
        .sum();
    eprintln!(
        "disk: estimated {expected} B (without the checkpoint), written {written} B (ratio {:.3})",
        expected as f64 / written as f64
    );
    let rel = (expected as f64 / written as f64 - 1.0).abs();
    assert!(rel < 0.10, "disk estimate {expected} vs written {written}");
}

/// The run's own peak resident memory (`cost.peak_resident_bytes` of its `summary.json`; 0 when
/// missing, which the callers refuse).
fn own_peak(run: &Path) -> u64 {
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    summary["cost"]["peak_resident_bytes"].as_u64().unwrap_or(0)
}

fn storage(scene: &Scene) -> Storage {
    capsule_lbm::app::run::storage_of(scene)
}

#[test]
fn a_scene_that_does_not_fit_is_refused_by_name() {
    let dir = case_dir("refused");
    let big = dir.join("a64.toml");
    std::fs::write(&big, "[capsule]\nradius = 64.0\n").unwrap();
    let six_gib = 6u64 << 30;
    let (code, err, _) = run_measured(
        &["check", big.to_str().unwrap(), "--time-steps", "0"],
        Some(six_gib),
    );
    assert_eq!(code, 1, "check must refuse, not abort: {err}");
    assert!(
        err.contains("capsule.radius") && err.contains("memory"),
        "{err}"
    );
    assert!(
        !err.contains("panicked") && !err.contains("allocation"),
        "{err}"
    );
    let out = dir.join("never");
    let (code, err, _) = run_measured(
        &[
            "run",
            big.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ],
        Some(six_gib),
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("capsule.radius"), "{err}");
    assert!(!out.exists(), "a refused run must not create its folder");

    // One frame a step at a = 12.5: 375 000 lattice frames of ~37 MB.
    let vtk = dir.join("vtk.toml");
    std::fs::write(
        &vtk,
        "[capsule]\nradius = 12.5\nmesh_level = 4\n[output]\nvtk_every_kt = 0.0001\n",
    )
    .unwrap();
    let (code, err, _) = run_measured(
        &[
            "check",
            vtk.to_str().unwrap(),
            "--time-steps",
            "0",
            "--out",
            dir.to_str().unwrap(),
        ],
        None,
    );
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("output.vtk_every_kt") && err.contains("disk"),
        "{err}"
    );
}

const RESUMED: &str = "[capsule]\nradius = 5.0\nmesh_level = 3\n[physics]\nRe = 0.2\n[protocol]\nshear_kt = 0.1\nrecovery_kt = 0.04\n[numerics]\ntau = 1.0\n[output]\ncheckpoint_every_kt = 0.04\n";

/// A resumed run stays inside the same estimate: it reads and decodes its checkpoint before it
/// allocates the lattice, so the file's bytes and the decoded state never sit beside the lattice
/// (measured at a = 5 before that order: a resume of the default scene peaked at 50.3 MB against
/// its run's 38.2 MB and the estimate's 40.6 MiB; after: 38.1 MB. This case: 51.6 MB before,
/// 39.4 MB after, against its estimate's 42.6 MB).
#[test]
fn a_resumed_run_stays_inside_the_estimate() {
    let dir = case_dir("resumed");
    let out = dir.join("run");
    // a = 5 (50 × 50 × 40), a quarter of MEASURED's lattice: the old order's extra state
    // (14.5 MiB) is still a third of the estimate here.
    let scene = Scene::from_toml(RESUMED).unwrap();
    let u = scene.lattice_units().unwrap();
    // Stopped half-way between the first and the second checkpoint (the library's test hook,
    // as if killed there), then resumed by the binary.
    let every = (scene.output.checkpoint_every_kt / u.k).round() as u64;
    let e = capsule_lbm::app::run::run(
        &scene,
        &out,
        &capsule_lbm::app::run::RunOptions {
            stop_after: Some(every + every / 2),
            quiet: true,
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("stopped after"), "{e}");
    assert!(out.join("checkpoint.bin").exists());
    let (code, err, _) = run_measured(&["resume", out.to_str().unwrap(), "--quiet"], None);
    assert_eq!(code, 0, "{err}");
    let own = own_peak(&out);
    let est = estimate(&scene, &u, storage(&scene)).memory();
    eprintln!(
        "resume: estimated {est} B, the resumed process's VmHWM {own} B (ratio {:.3})",
        est as f64 / own.max(1) as f64
    );
    assert!(
        own > 0,
        "no peak_resident_bytes in the resumed run's summary.json"
    );
    assert!(
        est >= own,
        "the estimate {est} is below the resumed run's measured peak {own}"
    );
}
