//! What each part of one coupled step costs at the paper's full resolution (125 × 125 × 100,
//! a = 12.5, 5120 triangles) with every optional physics on (V = 5, η = 10, G = 50,
//! Eb = 0.025): the immersed-boundary work on its box (interpolation, spreading, viscosity
//! field), the membrane forces, and the lattice step, so the optional physics can be stated
//! as a fraction of a step.

use capsule_lbm::scene::Scene;
use capsule_lbm::sim::Simulation;
use criterion::{criterion_group, criterion_main, Criterion};
use std::time::{Duration, Instant};

fn sim() -> Simulation {
    let text = "[capsule]\nradius = 12.5\nmesh_level = 4\n[physics]\nCa = 0.05\nV = 5.0\neta = 10.0\nG = 50.0\nEb = 0.025\n";
    let mut s = Simulation::new(&Scene::from_toml(text).unwrap()).unwrap();
    s.run(3, None, &mut Vec::new(), &mut []).unwrap();
    s
}

fn bench(c: &mut Criterion) {
    let mut whole = sim();
    let mut part = sim();
    let (lattice, capsule, coupling) = part.parts_mut();
    let mut g = c.benchmark_group("coupled_step_paper_resolution");
    g.sample_size(10);
    g.bench_function("interpolate_box", |b| {
        b.iter(|| coupling.interpolate(lattice, capsule).unwrap())
    });
    g.bench_function("membrane_forces_sls_bending", |b| {
        b.iter(|| {
            capsule
                .membrane
                .forces_no_update(&capsule.positions, 1.0, &mut capsule.forces)
                .unwrap()
        })
    });
    g.bench_function("spread_box", |b| {
        b.iter(|| coupling.spread(lattice, capsule).unwrap())
    });
    g.bench_function("viscosity_field_box", |b| {
        b.iter(|| coupling.viscosity(lattice, &capsule.positions).unwrap())
    });
    g.bench_function("lattice_step_force_and_viscosity", |b| {
        b.iter(|| lattice.step())
    });
    g.bench_function("whole_coupled_step", |b| {
        b.iter(|| whole.advance().unwrap())
    });
    g.finish();
}

/// The scene of the overhead group: the paper's base capsule (Ca = 0.05, η = 0, Eb = 0) at
/// radius `a` with viscosity ratio `v`, after `warm` coupled steps.
fn base(a: f64, level: u32, v: f64, warm: u64) -> Simulation {
    let text =
        format!("[capsule]\nradius = {a}\nmesh_level = {level}\n[physics]\nCa = 0.05\nV = {v}\n");
    let mut s = Simulation::new(&Scene::from_toml(&text).unwrap()).unwrap();
    s.run(warm, None, &mut Vec::new(), &mut []).unwrap();
    s
}

/// Issue 12 item 4: the coupled step of the base scene against its own lattice step (the
/// lattice with the force field on the box's rows, as in a run), and the V ≠ 1 surcharge:
/// the coupled step at V = 5 (band rebuild of the viscosity field, the default, and the full
/// rebuild beside it) against V = 1, at a = 5 (default scene) and a = 12.5 (paper).
/// `CAPSULE_BENCH_RADII=5` restricts it to one radius.
fn overhead(c: &mut Criterion) {
    let radii: Vec<(f64, u32)> = match std::env::var("CAPSULE_BENCH_RADII").as_deref() {
        Ok("5") => vec![(5.0, 3)],
        Ok("12.5") => vec![(12.5, 4)],
        _ => vec![(5.0, 3), (12.5, 4)],
    };
    let mut g = c.benchmark_group("coupling_overhead");
    g.sample_size(10);
    g.warm_up_time(std::time::Duration::from_secs(1));
    g.measurement_time(std::time::Duration::from_secs(4));
    for (a, level) in radii {
        let warm = if a < 10.0 { 300 } else { 60 };
        let mut v1 = base(a, level, 1.0, warm);
        let mut v5 = base(a, level, 5.0, warm);
        let mut v5_full = base(a, level, 5.0, warm);
        v5_full.parts_mut().2.set_incremental_viscosity(false);
        let mut lat = base(a, level, 1.0, warm);
        g.bench_function(format!("a{a}/V1/coupled_step"), |b| {
            b.iter(|| v1.advance().unwrap())
        });
        g.bench_function(format!("a{a}/V1/lattice_step"), |b| {
            b.iter(|| lat.parts_mut().0.step())
        });
        g.bench_function(format!("a{a}/V5/coupled_step"), |b| {
            b.iter(|| v5.advance().unwrap())
        });
        g.bench_function(format!("a{a}/V5/coupled_step_full_rebuild"), |b| {
            b.iter(|| v5_full.advance().unwrap())
        });
        g.bench_function(format!("a{a}/V1/coupled_step_again"), |b| {
            b.iter(|| v1.advance().unwrap())
        });
        // The surcharge measured step by step: a V = 1 and a V = 5 coupled step one after
        // the other (which goes first alternates), so the machine's drift, which moves the
        // separate figures above by up to 50 % between rounds here, falls on both alike.
        // Criterion times the V = 5 step's excess over its V = 1 neighbour; the ratio of the
        // sums over every paired step it ran (warm-up included) is printed after it.
        let sums = std::cell::Cell::new((0u64, Duration::ZERO, Duration::ZERO));
        g.bench_function(format!("a{a}/V5_minus_V1/paired"), |b| {
            b.iter_custom(|iters| {
                let (mut n, mut t1, mut t5) = sums.get();
                let (mut sum1, mut sum5) = (Duration::ZERO, Duration::ZERO);
                for i in 0..iters {
                    let (d1, d5) = paired_steps(&mut v1, &mut v5, (n + i) % 2 == 0);
                    sum1 += d1;
                    sum5 += d5;
                }
                n += iters;
                t1 += sum1;
                t5 += sum5;
                sums.set((n, t1, t5));
                sum5.saturating_sub(sum1)
            })
        });
        let (n, t1, t5) = sums.get();
        eprintln!(
            "a{a}: V = 5 / V = 1 coupled step, paired step by step over {n} pairs: {:.3} (means: V = 1 {:.3} ms, V = 5 {:.3} ms)",
            t5.as_secs_f64() / t1.as_secs_f64(),
            1e3 * t1.as_secs_f64() / n as f64,
            1e3 * t5.as_secs_f64() / n as f64,
        );
        // Where the coupling's time goes inside a run: every iteration is a whole coupled
        // step (the lattice step in between leaves the caches as in a run) and only the
        // named phase is timed.
        for phase in [
            Phase::Couple,
            Phase::Interpolate,
            Phase::Forces,
            Phase::Spread,
        ] {
            g.bench_function(format!("a{a}/V1/phase/{}", phase.name()), |b| {
                b.iter_custom(|iters| timed_phase(&mut v1, phase, iters))
            });
        }
        // The V = 5 surcharge split: the viscosity rebuild (eqs. 2.9–2.10, the band tracker)
        // and the lattice step that reads the rate field on the box's rows.
        for phase in [Phase::Viscosity, Phase::Lattice] {
            g.bench_function(format!("a{a}/V5/phase/{}", phase.name()), |b| {
                b.iter_custom(|iters| timed_phase(&mut v5, phase, iters))
            });
        }
    }
    g.finish();
}

/// A part of the coupled step (issue 12 item 4).
#[derive(Clone, Copy, PartialEq)]
enum Phase {
    /// Steps 1–5 together: everything but the lattice step.
    Couple,
    /// Eq. 2.6 (the box's velocity in the kernels' support, then the kernel sums).
    Interpolate,
    /// Eq. 2.7 and the membrane forces.
    Forces,
    /// Eq. 2.8 (the force box cleared and refilled).
    Spread,
    /// Eqs. 2.9–2.10 (nothing when V = 1).
    Viscosity,
    /// Step 6, the lattice Boltzmann step with the force and the rate field.
    Lattice,
}

impl Phase {
    fn name(self) -> &'static str {
        match self {
            Phase::Couple => "couple_all_but_lattice",
            Phase::Interpolate => "interpolate",
            Phase::Forces => "move_and_forces",
            Phase::Spread => "spread",
            Phase::Viscosity => "viscosity",
            Phase::Lattice => "lattice_step",
        }
    }
}

/// One coupled step of `v1` and one of `v5`, `v1` first if `v1_first`: their times.
fn paired_steps(v1: &mut Simulation, v5: &mut Simulation, v1_first: bool) -> (Duration, Duration) {
    let step = |s: &mut Simulation| {
        let t0 = Instant::now();
        s.advance().unwrap();
        t0.elapsed()
    };
    if v1_first {
        let d1 = step(v1);
        (d1, step(v5))
    } else {
        let d5 = step(v5);
        (step(v1), d5)
    }
}

/// `iters` whole coupled steps of `s`, of which only `phase` is timed.
fn timed_phase(s: &mut Simulation, phase: Phase, iters: u64) -> Duration {
    let mut t = Duration::ZERO;
    for _ in 0..iters {
        let (lattice, capsule, coupling) = s.parts_mut();
        let t0 = Instant::now();
        coupling.interpolate(lattice, capsule).unwrap();
        let t1 = Instant::now();
        coupling.move_nodes(capsule);
        capsule
            .membrane
            .forces(&capsule.positions, 1.0, &mut capsule.forces)
            .unwrap();
        let t2 = Instant::now();
        coupling.spread(lattice, capsule).unwrap();
        let t3 = Instant::now();
        coupling.viscosity(lattice, &capsule.positions).unwrap();
        let t4 = Instant::now();
        lattice.step();
        let t5 = Instant::now();
        t += match phase {
            Phase::Couple => t4 - t0,
            Phase::Interpolate => t1 - t0,
            Phase::Forces => t2 - t1,
            Phase::Spread => t3 - t2,
            Phase::Viscosity => t4 - t3,
            Phase::Lattice => t5 - t4,
        };
    }
    t
}

criterion_group!(benches, bench);
criterion_group!(overhead_benches, overhead);
criterion_main!(benches, overhead_benches);
