//! Soak (issue 15, full tier only): a long run of the real binary at a = 5 (kt = 200: 150 of
//! shear, 50 of recovery; 6·10^5 steps at the default τ = 1, about 40 minutes a run here) with a
//! checkpoint every kt and VTK frames every 5 kt.
//!
//! The membrane is the 320-triangle icosphere (mesh level 2, edge ≈ 1.5 lattice spacings), not
//! the default 1280 (edge 0.75): a mesh finer than the 4-point kernel resolves degrades over a
//! long shear and folded an element at kt = 137.6 in the first soak, while at edge 1.5 the
//! element area ratios held 0.95–1.17 to kt = 60 (`reports/soak/README.md`). The soak judges
//! the run's resources and its resume, so it runs on the mesh that the long shear allows.
//!
//! Claims:
//! - **Flat memory**: the median resident memory (sampled every half second) over the last
//!   quarter of the run, before its final 2 % (the summary's fingerprint buffer), exceeds that
//!   of the second quarter by at most 2 % + 1 MiB. By the second quarter the run has written
//!   every kind of output several times (checkpoints, samples, at kt = 200 ten VTK frames), so
//!   what the allocator keeps of them is in both windows; a leak of any per-step or per-output
//!   buffer would show as growth between them.
//! - **No leaked files**: the largest count of open file descriptors in the second half is
//!   at most that of the first half.
//! - **Resume at a random moment**: the same scene killed with SIGKILL at a seeded
//!   pseudo-random moment and resumed ends with a byte-identical `timeseries.csv` and the same
//!   `final_state_xxh64` as the uninterrupted run.
//!
//! `SOAK_KT=20 cargo test --release soak -- --ignored` runs a shorter soak (same claims).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_capsule");

fn scene(kt: f64) -> String {
    format!(
        "[capsule]\nradius = 5.0\nmesh_level = 2\n[protocol]\nshear_kt = {}\nrecovery_kt = {}\n[output]\ncheckpoint_every_kt = 1.0\nvtk_every_kt = 5.0\n",
        0.75 * kt,
        0.25 * kt
    )
}

fn dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("target/verification/soak")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.parent().unwrap()).unwrap();
    d
}

fn status_kb(pid: u32, key: &str) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines().find_map(|l| {
        l.strip_prefix(key)?
            .trim()
            .trim_end_matches("kB")
            .trim()
            .parse()
            .ok()
    })
}

fn open_fds(pid: u32) -> Option<usize> {
    Some(std::fs::read_dir(format!("/proc/{pid}/fd")).ok()?.count())
}

/// `capsule run SCENE --out OUT --quiet` in the background, its standard error kept in
/// `NAME.stderr` under `base` (so a failed run says why).
fn spawn_run(scene: &Path, out: &Path, base: &Path, name: &str) -> Child {
    Command::new(BIN)
        .args([
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(base.join(format!("{name}.stderr"))).unwrap())
        .spawn()
        .unwrap()
}

/// What a child wrote to its standard error (kept in `NAME.stderr` beside the runs).
fn stderr_of(base: &Path, name: &str) -> String {
    std::fs::read_to_string(base.join(format!("{name}.stderr"))).unwrap_or_default()
}

fn fingerprint(out: &Path) -> String {
    let s = std::fs::read_to_string(out.join("summary.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&s).unwrap();
    v["final_state_xxh64"]
        .as_str()
        .or_else(|| v["cost"]["final_state_xxh64"].as_str())
        .map(str::to_string)
        .unwrap_or_else(|| panic!("no final_state_xxh64 in {}", out.display()))
}

#[test]
#[ignore]
fn soak_memory_flat_files_closed_resume_identical() {
    let kt: f64 = std::env::var("SOAK_KT")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200.0);
    let base = dir("case");
    std::fs::create_dir_all(&base).unwrap();
    let sc = base.join("scene.toml");
    std::fs::write(&sc, scene(kt)).unwrap();
    let full = base.join("uninterrupted");
    let t0 = Instant::now();
    let mut child = spawn_run(&sc, &full, &base, "uninterrupted");
    let pid = child.id();
    // The trace goes to rss_fds.csv as it is sampled, so that a run that fails keeps it.
    let mut trace_file = std::fs::File::create(base.join("rss_fds.csv")).unwrap();
    writeln!(trace_file, "seconds,rss_kb,open_fds").unwrap();
    let mut trace: Vec<(f64, u64, usize)> = Vec::new();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            assert!(
                st.success(),
                "the soak run failed: {st}: {}",
                stderr_of(&base, "uninterrupted")
            );
            break;
        }
        if let (Some(rss), Some(fds)) = (status_kb(pid, "VmRSS:"), open_fds(pid)) {
            let t = t0.elapsed().as_secs_f64();
            writeln!(trace_file, "{t:.1},{rss},{fds}").unwrap();
            trace.push((t, rss, fds));
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    let wall = t0.elapsed().as_secs_f64();
    assert!(
        trace.len() >= 20,
        "too few samples ({}) to judge",
        trace.len()
    );
    let window = |lo: f64, hi: f64| -> Vec<(f64, u64, usize)> {
        trace
            .iter()
            .filter(|t| t.0 >= lo * wall && t.0 < hi * wall)
            .copied()
            .collect()
    };
    let median = |w: &[(f64, u64, usize)]| {
        let mut r: Vec<u64> = w.iter().map(|t| t.1).collect();
        r.sort_unstable();
        r[r.len() / 2]
    };
    let rss0 = median(&window(0.25, 0.5));
    let rss1 = median(&window(0.75, 0.98));
    let fds0 = window(0.0, 0.5).iter().map(|t| t.2).max().unwrap();
    let fds1 = window(0.5, 1.0).iter().map(|t| t.2).max().unwrap();
    eprintln!(
        "soak kt = {kt}: {wall:.0} s, {} samples; median RSS second quarter {rss0} kB, last quarter {rss1} kB; open fds {fds0} -> {fds1}",
        trace.len()
    );
    assert!(
        rss1 as f64 <= rss0 as f64 * 1.02 + 1024.0,
        "resident memory grew: median {rss0} kB in the second quarter, {rss1} kB in the last"
    );
    assert!(fds1 <= fds0, "open files grew: {fds0} -> {fds1}");

    // The same scene killed at a seeded moment inside the run, then resumed.
    let cut = base.join("interrupted");
    let frac = {
        // xorshift of a fixed seed: the moment reproduces.
        let mut x: u64 = 0x50A4_2026;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        0.2 + 0.6 * (x % 1000) as f64 / 1000.0
    };
    let mut child = spawn_run(&sc, &cut, &base, "interrupted");
    std::thread::sleep(Duration::from_secs_f64(frac * wall));
    // SAFETY: kill(2) on our own child.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGKILL);
    }
    let _ = child.wait();
    assert!(
        !cut.join("summary.json").exists(),
        "the run finished before the kill at {frac:.2} of its wall time"
    );
    let st = Command::new(BIN)
        .args(["resume", cut.to_str().unwrap(), "--quiet"])
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(base.join("resume.stderr")).unwrap())
        .status()
        .unwrap();
    assert!(
        st.success(),
        "resume failed: {st}: {}",
        stderr_of(&base, "resume")
    );
    assert_eq!(
        std::fs::read(full.join("timeseries.csv")).unwrap(),
        std::fs::read(cut.join("timeseries.csv")).unwrap(),
        "time series differs after a kill at {frac:.2} of the run and a resume"
    );
    assert_eq!(fingerprint(&full), fingerprint(&cut));
}
