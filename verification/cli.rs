//! The tool as a new user meets it: `capsule check` finds its speed–accuracy map wherever it
//! is run and says which map it used; the help lists every report; `run` refuses a folder
//! that holds other files or a run of another scene, naming it and changing nothing;
//! `resume` on a folder without a run says so in words; `replot` draws a run's figure again from
//! its folder, byte for byte; a closed output pipe (`capsule check S | head -1`) ends it quietly.
//! Each check runs the binary and
//! asserts the exit code and the words of its message (exact contracts, no tolerances).

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_capsule");

/// A small valid scene (a = 4, 320 triangles, a 20³ box).
const SCENE: &str = "[capsule]\nradius = 4.0\nmesh_level = 2\n[physics]\nCa = 0.1\n[protocol]\nshear_kt = 0.05\nrecovery_kt = 0.0\n[domain]\nsize_radii = [5.0, 5.0, 5.0]\n";

fn case_dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("target/verification/cli")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs the binary in `cwd`; (exit code, stdout, stderr). One lattice thread: these runs
/// share the machine with the other cases.
fn capsule<S: AsRef<OsStr>>(cwd: &Path, args: &[S]) -> (Option<i32>, String, String) {
    let out = Command::new(BIN)
        .args(args)
        .current_dir(cwd)
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .expect("run capsule");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn listing(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap_or_default(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn check_finds_its_map_outside_the_repository() {
    // A folder outside the source tree: the old default, a path relative to the current
    // folder, found no map here.
    let cwd = std::env::temp_dir().join(format!("capsule-cli-check-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&cwd);
    std::fs::create_dir_all(&cwd).unwrap();
    std::fs::write(cwd.join("s.toml"), SCENE).unwrap();
    let (code, out, err) = capsule(&cwd, &["check", "s.toml", "--time-steps", "0"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        out.contains("speed-accuracy map built into this binary")
            && out.contains("expected D error"),
        "{out}"
    );
    // An explicit map is named as the one used.
    let map = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("reports/tradeoff/tradeoff.json");
    let (code, out, err) = capsule(
        &cwd,
        &[
            OsStr::new("check"),
            OsStr::new("s.toml"),
            OsStr::new("--time-steps"),
            OsStr::new("0"),
            OsStr::new("--map"),
            map.as_os_str(),
        ],
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(
        out.contains(&format!("speed-accuracy map {}", map.display())),
        "{out}"
    );
    let _ = std::fs::remove_dir_all(&cwd);
}

#[test]
fn a_closed_pipe_ends_check_quietly() {
    let d = case_dir("pipe");
    std::fs::write(d.join("s.toml"), SCENE).unwrap();
    // The reading end is closed before `check` prints a line (as `| head -1` closes it after
    // one): the process ends by SIGPIPE, as any Unix tool, with nothing on stderr. Before the
    // fix it panicked ("failed printing to stdout: Broken pipe", a backtrace, exit 101).
    let mut fds = [0; 2];
    // SAFETY: pipe() fills two fresh descriptors; each is owned by exactly one OwnedFd below.
    let (read, write) = unsafe {
        assert_eq!(libc::pipe(fds.as_mut_ptr()), 0);
        use std::os::fd::FromRawFd;
        (
            std::os::fd::OwnedFd::from_raw_fd(fds[0]),
            std::os::fd::OwnedFd::from_raw_fd(fds[1]),
        )
    };
    drop(read);
    let out = Command::new(BIN)
        .args(["check", "s.toml", "--time-steps", "0"])
        .current_dir(&d)
        .env("RAYON_NUM_THREADS", "1")
        .stdout(std::process::Stdio::from(write))
        .output()
        .expect("run capsule");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(
        out.status.signal(),
        Some(libc::SIGPIPE),
        "{:?} {err}",
        out.status
    );
}

#[test]
fn help_lists_every_report() {
    let cwd = case_dir("help");
    let (code, out, _) = capsule(&cwd, &["report", "--help"]);
    assert_eq!(code, Some(0));
    for r in [
        "convergence",
        "tradeoff",
        "extremes",
        "hydrodynamic_radius",
        "moment_radii",
        "normal_mobility",
        "bias",
        "small_deformation",
        "ladders",
    ] {
        assert!(out.contains(r), "`capsule report --help` lacks {r}: {out}");
    }
    let (code, _, err) = capsule(&cwd, &["report", "nonsense"]);
    assert_eq!(code, Some(2));
    for r in [
        "convergence",
        "tradeoff",
        "extremes",
        "hydrodynamic_radius",
        "bias",
    ] {
        assert!(err.contains(r), "the refusal lacks {r}: {err}");
    }
}

#[test]
fn run_refuses_a_folder_that_is_not_a_run_of_this_scene() {
    let d = case_dir("run-into-foreign");
    std::fs::write(d.join("s.toml"), SCENE).unwrap();
    // A folder of someone's notes.
    let notes = d.join("notes");
    std::fs::create_dir_all(&notes).unwrap();
    std::fs::write(notes.join("thesis.tex"), "draft").unwrap();
    let before = listing(&notes);
    let (code, _, err) = capsule(&d, &["run", "s.toml", "--out", "notes", "--quiet"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("notes") && err.contains("thesis.tex") && err.contains("nothing was changed"),
        "{err}"
    );
    assert_eq!(before, listing(&notes), "the folder changed");
    // A folder holding a run of another scene.
    let other = d.join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("scene.toml"), "[physics]\nCa = 0.2\n").unwrap();
    let (code, _, err) = capsule(&d, &["run", "s.toml", "--out", "other", "--quiet"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("other") && err.contains("another scene"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(other.join("scene.toml")).unwrap(),
        "[physics]\nCa = 0.2\n"
    );
    // A new folder runs.
    let (code, out, err) = capsule(&d, &["run", "s.toml", "--out", "fresh", "--quiet"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("d_xy.svg"), "{out}");
}

#[test]
fn resume_without_a_run_says_so() {
    let d = case_dir("resume-nothing");
    std::fs::create_dir_all(d.join("empty")).unwrap();
    let (code, _, err) = capsule(&d, &["resume", "empty"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("empty holds no run to resume") && err.contains("capsule run"),
        "{err}"
    );
    assert!(!err.contains("No such file"), "{err}");
    let (code, _, err) = capsule(&d, &["resume", "missing"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("missing is not a folder"), "{err}");
}

#[test]
fn replot_draws_the_runs_figure_again_from_its_folder() {
    let d = case_dir("replot");
    let scene = SCENE.replace("recovery_kt = 0.0", "recovery_kt = 0.02");
    std::fs::write(d.join("s.toml"), scene).unwrap();
    let (code, _, err) = capsule(&d, &["run", "s.toml", "--out", "r", "--quiet"]);
    assert_eq!(code, Some(0), "{err}");
    let drawn = std::fs::read(d.join("r/d_xy.svg")).unwrap();
    std::fs::remove_file(d.join("r/d_xy.svg")).unwrap();
    // From scene.toml and timeseries.csv alone: the same figure, byte for byte (the time
    // series holds every sample at full precision, so the fits are the run's).
    let (code, out, err) = capsule(&d, &["replot", "r"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("d_xy.svg"), "{out}");
    assert_eq!(std::fs::read(d.join("r/d_xy.svg")).unwrap(), drawn);
    std::fs::create_dir_all(d.join("empty")).unwrap();
    let (code, _, err) = capsule(&d, &["replot", "empty"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("scene.toml") && err.contains("not a run folder"),
        "{err}"
    );
    // `mobility` measures the finished run's shell (a = 4, level 2: a second) and writes its
    // file; on a folder with no run it says so.
    let (code, out, err) = capsule(&d, &["mobility", "r"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("| r | 4 |"), "{out}");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("r/mobility.json")).unwrap()).unwrap();
    let r = m["r_inf"].as_f64().unwrap();
    assert!(r > 0.5 && r < 1.0, "r_inf {r}");
    let (code, _, err) = capsule(&d, &["mobility", "empty"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("not a run folder"), "{err}");
}
