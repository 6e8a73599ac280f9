//! What a run will need before it takes its first step: memory (the lattice, the force and
//! viscosity fields, the membrane, the transient buffers of checkpoints, fingerprints and VTK
//! frames) and disk (time series, checkpoints, VTK frames), set beside what this machine has
//! (available memory within every limit the process runs under, free space on the output
//! folder's disk). A scene that does not fit is refused naming the scene fields that set the
//! largest part, the estimate and what is available, before anything is allocated or written.
//!
//! The estimate is arithmetic on the scene's lattice units; the per-item sizes follow the data
//! structures (population arrays of `Q × stride` values, three force components and one rate
//! per cell, base64 VTK arrays at 4/3 of their bytes). `verification/resources.rs` holds it to
//! the measured peak resident memory and the bytes a run actually wrote.

use crate::lbm::d3q19::Q;
use crate::lbm::lattice::population_stride;
use crate::lbm::Dims;
use crate::scene::Scene;
use crate::units::LatticeUnits;
use crate::Real;
use std::path::Path;

/// How the populations are stored: how many arrays of `Q × stride` values, of how many bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Storage {
    /// 2 for the two-array pull sweep, 1 for in-place streaming.
    pub arrays: u64,
    /// 8 for f64, 4 for f32 storage.
    pub(crate) bytes_per_value: u64,
}

impl Storage {
    /// Two f64 arrays: the pull sweep in double precision.
    #[cfg(test)]
    pub(crate) const TWO_ARRAY_F64: Storage = Storage {
        arrays: 2,
        bytes_per_value: 8,
    };
}

/// One part of an estimate: what it is, its size, and the scene fields that set it.
#[derive(Clone, Debug, PartialEq)]
pub struct Item {
    /// What is held or written (`population arrays`, `VTK lattice frames`, ...).
    pub what: &'static str,
    /// Bytes.
    pub bytes: u64,
    /// The scene fields that set its size, the most direct first.
    pub(crate) set_by: &'static [&'static str],
}

/// Memory and disk a run needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Held for the whole run.
    pub resident: Vec<Item>,
    /// Held for a moment on top of the resident part (only the largest counts at once).
    pub transient: Vec<Item>,
    /// Written to the output folder (the peak: a checkpoint counts twice, old and new, while
    /// it is replaced atomically).
    pub disk: Vec<Item>,
}

/// Bytes of process overhead beside the data: the binary, the thread pool's stacks, the
/// allocator. Measured: `capsule check` of a 12 × 12 × 12 lattice peaks at 3.6–3.8 MB
/// resident (1 and 2 threads); 8 MiB bounds it.
const PROCESS_BYTES: u64 = 8 << 20;
/// Bytes per time-series row: measured 160 on average over the 601 rows of
/// `reports/default_scene/timeseries.csv` (shortest round-trip floats); 200 bounds it.
const ROW_BYTES: u64 = 200;
/// Bytes per membrane node held by the coupling and the membrane (positions, velocities,
/// forces, reference geometry, one-ring, curvature fit): a bound from the data structures.
const NODE_BYTES: u64 = 1024;
/// Bytes per triangle (reference shape, Charrier coefficients, SLS history, viscosity balls).
const TRIANGLE_BYTES: u64 = 512;

const SIZE: &[&str] = &["capsule.radius", "domain.size_radii"];
const SIZE_STORAGE: &[&str] = &[
    "capsule.radius",
    "domain.size_radii",
    "numerics.precision",
    "numerics.stream",
];
const VISCOSITY: &[&str] = &["capsule.radius", "domain.size_radii", "physics.V"];
const MESH: &[&str] = &["capsule.mesh_level"];
const CHECKPOINT: &[&str] = &[
    "capsule.radius",
    "domain.size_radii",
    "output.checkpoint_every_kt",
];
const VTK: &[&str] = &["output.vtk_every_kt", "capsule.radius", "domain.size_radii"];
const SAMPLES: &[&str] = &[
    "output.sample_every_kt",
    "protocol.shear_kt",
    "protocol.recovery_kt",
];

/// The estimate for `scene` with the lattice units it derives and its population storage.
pub fn estimate(scene: &Scene, u: &LatticeUnits, storage: Storage) -> Estimate {
    let dims = Dims::new(u.nx, u.ny, u.nz);
    let n = dims.cells() as u64;
    let q = Q as u64;
    let stride = population_stride(dims) as u64;
    let level = scene.capsule.mesh_level;
    let triangles = crate::membrane::Mesh::icosphere_triangles(level);
    let nodes = triangles / 2 + 2;
    let steps = u.steps_shear + u.steps_recovery;
    let every = |kt: Real| u.steps_every(kt);
    let (sample, ckpt, vtk) = (
        every(scene.output.sample_every_kt),
        every(scene.output.checkpoint_every_kt),
        every(scene.output.vtk_every_kt),
    );
    let has_field = scene.physics.v != 1.0;
    // Time series: one row per sample, plus the stop and the last step.
    let rows = steps.checked_div(sample).map_or(3, |r| r + 3);

    let mut resident = vec![
        Item {
            what: "population arrays",
            // Each array is padded by 8 values plus up to 264 of offset (lbm::lattice).
            bytes: storage.arrays * (q * stride + 280) * storage.bytes_per_value,
            set_by: SIZE_STORAGE,
        },
        Item {
            what: "force field",
            bytes: 3 * n * 8,
            set_by: SIZE,
        },
        Item {
            what: "membrane",
            bytes: nodes * NODE_BYTES + triangles * TRIANGLE_BYTES,
            set_by: MESH,
        },
        Item {
            what: "time series in memory",
            bytes: rows.saturating_mul(120),
            set_by: SAMPLES,
        },
        Item {
            what: "process",
            bytes: PROCESS_BYTES,
            set_by: &[],
        },
    ];
    if has_field {
        resident.push(Item {
            what: "viscosity field",
            bytes: n * 8,
            set_by: VISCOSITY,
        });
    }
    // The logical f64 post-collision state, copied once by a checkpoint's capture and once
    // as bytes by the final fingerprint (not at the same time).
    let state = q * n * 8;
    let mut transient = vec![Item {
        what: "final-state fingerprint",
        bytes: state,
        set_by: SIZE,
    }];
    if ckpt > 0 && ckpt < steps {
        transient.push(Item {
            what: "checkpoint capture",
            bytes: state + 3 * nodes * 3 * 8,
            set_by: CHECKPOINT,
        });
    }
    if vtk > 0 {
        // macroscopic(): per-row vectors and the assembled density and velocity (2 × 4 per
        // cell), then the interleaved velocity and the viscosity beside them.
        transient.push(Item {
            what: "VTK lattice frame",
            bytes: n * 8 * (8 + 4),
            set_by: VTK,
        });
    }

    let mut disk = vec![Item {
        what: "time series",
        bytes: rows.saturating_mul(ROW_BYTES),
        set_by: SAMPLES,
    }];
    if ckpt > 0 && ckpt < steps {
        disk.push(Item {
            what: "checkpoint (old and new while replaced)",
            bytes: 2 * (state + nodes * 4 * 3 * 8 + triangles * 200 + 4096)
                + rows.saturating_mul(240),
            set_by: CHECKPOINT,
        });
    }
    if let Some(frames) = steps.checked_div(vtk) {
        let arrays = if has_field { 5 } else { 4 };
        let b64 = |bytes: u64| (bytes + 8).div_ceil(3) * 4;
        let vti = arrays * b64(n * 8) + 2048;
        let vtp_arrays = 3 * 3 + if scene.physics.eb > 0.0 { 2 } else { 0 };
        let vtp = vtp_arrays * b64(nodes * 8) + 3 * b64(triangles * 8) + 4096;
        disk.push(Item {
            what: "VTK lattice frames",
            bytes: frames.saturating_mul(vti),
            set_by: VTK,
        });
        disk.push(Item {
            what: "VTK capsule frames",
            bytes: frames.saturating_mul(vtp),
            set_by: &["output.vtk_every_kt", "capsule.mesh_level"],
        });
    }
    disk.push(Item {
        what: "summary and plot",
        bytes: 256 << 10,
        set_by: &[],
    });
    Estimate {
        resident,
        transient,
        disk,
    }
}

impl Estimate {
    /// Peak memory: everything resident plus the largest transient.
    pub fn memory(&self) -> u64 {
        let resident = self
            .resident
            .iter()
            .fold(0u64, |a, i| a.saturating_add(i.bytes));
        resident.saturating_add(self.transient.iter().map(|i| i.bytes).max().unwrap_or(0))
    }
    /// Peak disk use of the output folder.
    pub fn disk(&self) -> u64 {
        self.disk
            .iter()
            .fold(0u64, |a, i| a.saturating_add(i.bytes))
    }
    fn largest(items: &[Item]) -> &Item {
        items
            .iter()
            .max_by_key(|i| i.bytes)
            .expect("an estimate has items")
    }
    /// Refuses the run when it does not fit what is available, naming the fields that set
    /// the largest part.
    pub fn check(&self, avail: &Available) -> Result<(), ResourceError> {
        // Memory first, then disk; the largest item of what does not fit names the fields.
        let fits =
            |resource, need: u64, have: Option<u64>, have_what: &String, items: &[Item]| match have
            {
                Some(have) if need > have => {
                    let top = Self::largest(items);
                    Err(ResourceError {
                        resource,
                        need,
                        have,
                        have_what: have_what.clone(),
                        largest: top.what,
                        largest_bytes: top.bytes,
                        fields: top.set_by,
                    })
                }
                _ => Ok(()),
            };
        fits(
            "memory",
            self.memory(),
            avail.memory,
            &avail.memory_source,
            &self.resident,
        )?;
        fits(
            "disk",
            self.disk(),
            avail.disk,
            &avail.disk_source,
            &self.disk,
        )
    }
}

/// A run that does not fit: which resource, how much it needs and has, and what sets it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "the run needs {} of {resource} but {} is available ({have_what}); the largest part is the {largest} ({}), set by {}",
    human(*need), human(*have), human(*largest_bytes), fields.join(", ")
)]
pub struct ResourceError {
    /// `memory` or `disk`.
    pub(crate) resource: &'static str,
    /// Estimated bytes.
    pub need: u64,
    /// Available bytes.
    pub have: u64,
    /// Where the available figure comes from.
    pub(crate) have_what: String,
    /// The largest item and its size.
    pub largest: &'static str,
    /// Bytes of the largest item.
    pub(crate) largest_bytes: u64,
    /// The scene fields that set it.
    pub fields: &'static [&'static str],
}

/// Bytes in binary units with three digits (`1.23 GiB`).
pub(crate) fn human(b: u64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = b as f64;
    let mut i = 0;
    while v >= 1024.0 && i + 1 < units.len() {
        v /= 1024.0;
        i += 1;
    }
    if i == 0 {
        format!("{b} B")
    } else {
        format!("{v:.3} {}", units[i])
    }
}

/// What this machine gives the process: memory (the smallest of the kernel's available
/// memory, the cgroup's limit less its use, and the address-space limit less what the process
/// has mapped) and free space on the output folder's disk; `None` where it cannot be read.
#[derive(Clone, Debug, PartialEq)]
pub struct Available {
    /// Bytes of memory the run may take.
    pub memory: Option<u64>,
    /// Which limit set it.
    pub(crate) memory_source: String,
    /// Bytes free to an unprivileged writer on the output folder's disk.
    pub disk: Option<u64>,
    /// Which folder's disk.
    pub(crate) disk_source: String,
}

impl Available {
    /// Reads the limits of this process, with the disk of `out` (or of its nearest existing
    /// parent, since a run creates its folder).
    pub fn here(out: &Path) -> Available {
        let mut mem: Option<(u64, String)> = None;
        let mut take = |v: Option<u64>, what: String| {
            if let Some(v) = v {
                if mem.as_ref().is_none_or(|(m, _)| v < *m) {
                    mem = Some((v, what));
                }
            }
        };
        take(
            meminfo("MemAvailable"),
            "MemAvailable in /proc/meminfo".into(),
        );
        take(
            cgroup_room(),
            "the cgroup's memory.max less memory.current".into(),
        );
        take(
            address_space_room(),
            "the address-space limit (ulimit -v) less what is mapped".into(),
        );
        let dir = nearest_existing(out);
        Available {
            memory: mem.as_ref().map(|m| m.0),
            memory_source: mem.map_or("unknown".into(), |m| m.1),
            disk: free_space(&dir),
            disk_source: format!("free on the disk of {}", dir.display()),
        }
    }
}

fn nearest_existing(p: &Path) -> std::path::PathBuf {
    let abs = if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().unwrap_or_default().join(p)
    };
    let mut d = abs.as_path();
    loop {
        if d.exists() {
            return d.to_path_buf();
        }
        match d.parent() {
            Some(parent) => d = parent,
            None => return std::path::PathBuf::from("/"),
        }
    }
}

/// A `kB` field of `/proc/self/status` (`VmSize`, `VmHWM`, ...) in bytes.
pub fn self_status_bytes(key: &str) -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines().find_map(|l| {
        let kb: u64 = l
            .strip_prefix(key)?
            .strip_prefix(':')?
            .trim()
            .trim_end_matches("kB")
            .trim()
            .parse()
            .ok()?;
        Some(kb * 1024)
    })
}

fn meminfo(key: &str) -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    text.lines().find_map(|l| {
        let rest = l.strip_prefix(key)?.strip_prefix(':')?;
        let kb: u64 = rest.trim().trim_end_matches("kB").trim().parse().ok()?;
        Some(kb * 1024)
    })
}

fn cgroup_room() -> Option<u64> {
    // cgroup v2: the process's own group from /proc/self/cgroup ("0::/path").
    let line = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    let rel = line
        .lines()
        .find_map(|l| l.strip_prefix("0::"))?
        .trim()
        .to_string();
    let base = Path::new("/sys/fs/cgroup").join(rel.trim_start_matches('/'));
    let max = std::fs::read_to_string(base.join("memory.max")).ok()?;
    let max: u64 = max.trim().parse().ok()?; // "max" means no limit
    let cur: u64 = std::fs::read_to_string(base.join("memory.current"))
        .ok()?
        .trim()
        .parse()
        .ok()?;
    Some(max.saturating_sub(cur))
}

fn address_space_room() -> Option<u64> {
    #[cfg(target_os = "linux")]
    {
        let mut lim = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        // SAFETY: getrlimit writes the struct it is given.
        if unsafe { libc::getrlimit(libc::RLIMIT_AS, &mut lim) } != 0
            || lim.rlim_cur == libc::RLIM_INFINITY
        {
            return None;
        }
        let status = std::fs::read_to_string("/proc/self/status").ok()?;
        let vm: u64 = status.lines().find_map(|l| {
            let kb = l
                .strip_prefix("VmSize:")?
                .trim()
                .trim_end_matches("kB")
                .trim();
            kb.parse::<u64>().ok()
        })? * 1024;
        // rlim_t is u64 on 64-bit Linux and u32 on 32-bit: the cast is not a no-op there.
        #[allow(clippy::unnecessary_cast)]
        let cur = lim.rlim_cur as u64;
        Some(cur.saturating_sub(vm))
    }
    #[cfg(not(target_os = "linux"))]
    {
        None
    }
}

fn free_space(dir: &Path) -> Option<u64> {
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
        // SAFETY: statvfs writes the struct it is given; `c` is a valid C string.
        let mut s: libc::statvfs = unsafe { std::mem::zeroed() };
        if unsafe { libc::statvfs(c.as_ptr(), &mut s) } != 0 {
            return None;
        }
        Some(s.f_bavail as u64 * s.f_frsize as u64)
    }
    #[cfg(not(unix))]
    {
        None
    }
}

/// The estimate of `scene` against this machine for a run writing into `out`: the one call
/// `check`, `run` and `sweep` make before anything is allocated or written.
pub(crate) fn preflight(
    scene: &Scene,
    storage: Storage,
    out: &Path,
) -> Result<(Estimate, Available), PreflightError> {
    let u = scene.lattice_units().map_err(PreflightError::Scene)?;
    let e = estimate(scene, &u, storage);
    let a = Available::here(out);
    e.check(&a).map_err(PreflightError::Resources)?;
    Ok((e, a))
}

/// Why a scene cannot start: its lattice units are invalid, or it does not fit.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub(crate) enum PreflightError {
    /// The scene does not derive valid lattice units.
    #[error(transparent)]
    Scene(crate::scene::SceneError),
    /// It needs more memory or disk than there is.
    #[error(transparent)]
    Resources(ResourceError),
}

/// The estimate and what is available, as `capsule check` prints them.
pub fn describe(e: &Estimate, a: &Available) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let opt = |v: Option<u64>| v.map_or("unknown".to_string(), human);
    let _ = writeln!(
        s,
        "memory             {} peak ({} resident + largest transient); available {} ({})",
        human(e.memory()),
        human(
            e.resident
                .iter()
                .fold(0u64, |a, i| a.saturating_add(i.bytes))
        ),
        opt(a.memory),
        a.memory_source
    );
    for i in e.resident.iter().chain(&e.transient) {
        let _ = writeln!(s, "  {:<40} {}", i.what, human(i.bytes));
    }
    let _ = writeln!(
        s,
        "disk               {} peak; available {} ({})",
        human(e.disk()),
        opt(a.disk),
        a.disk_source
    );
    for i in &e.disk {
        let _ = writeln!(s, "  {:<40} {}", i.what, human(i.bytes));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(radius: Real) -> (Scene, LatticeUnits) {
        let mut s = Scene::default();
        s.capsule.radius = radius;
        let u = s.lattice_units().unwrap();
        (s, u)
    }

    #[test]
    fn populations_dominate_and_scale_with_the_cells() {
        let (s, u) = scene(40.0);
        let e = estimate(&s, &u, Storage::TWO_ARRAY_F64);
        let pops = e.resident[0].bytes;
        let cells = (u.nx * u.ny * u.nz) as u64;
        // 2 arrays × 19 populations × 8 bytes, to within the stride's padding.
        let per = pops as f64 / cells as f64;
        assert!((per - 304.0).abs() < 3.0, "{per} bytes per cell");
        let one = estimate(
            &s,
            &u,
            Storage {
                arrays: 1,
                bytes_per_value: 4,
            },
        );
        assert_eq!(one.resident[0].bytes * 4, pops);
    }

    #[test]
    fn refusal_names_the_fields_and_the_numbers() {
        let (s, u) = scene(64.0);
        let e = estimate(&s, &u, Storage::TWO_ARRAY_F64);
        let avail = Available {
            memory: Some(6 << 30),
            memory_source: "test".into(),
            disk: Some(1 << 40),
            disk_source: "test".into(),
        };
        let err = e.check(&avail).unwrap_err().to_string();
        assert!(err.contains("capsule.radius"), "{err}");
        assert!(err.contains("domain.size_radii"), "{err}");
        assert!(err.contains("population arrays"), "{err}");
        assert!(err.contains("6.000 GiB"), "{err}");
    }

    #[test]
    fn vtk_volume_is_refused_by_its_cadence() {
        let (mut s, _) = scene(12.5);
        s.output.vtk_every_kt = 0.001;
        let u = s.lattice_units().unwrap();
        let e = estimate(&s, &u, Storage::TWO_ARRAY_F64);
        assert!(e.disk() > 100 << 30, "{}", human(e.disk()));
        let avail = Available {
            memory: Some(1 << 40),
            memory_source: "test".into(),
            disk: Some(80 << 30),
            disk_source: "test".into(),
        };
        let err = e.check(&avail).unwrap_err();
        assert_eq!(err.resource, "disk");
        assert_eq!(err.fields[0], "output.vtk_every_kt");
    }

    #[test]
    fn this_machine_reports_something() {
        let a = Available::here(Path::new("target/some/run/that/does/not/exist"));
        assert!(a.memory.is_some_and(|m| m > 0));
        assert!(a.disk.is_some());
    }
}
