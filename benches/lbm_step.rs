//! Lattice updates per second of one MRT step on the paper's full lattice (125 × 125 × 100),
//! shear walls, with a per-cell force field, for the three precisions (f64; f32 deviations
//! with f64 arithmetic; f32 deviations collided in f32, `f32_math`) and both stream patterns
//! (in place with the AA pattern, two arrays; `f32_math` in place only), on 1 and 2 threads;
//! plus the in-place step with the viscosity field (f64 and `f32_math`), with Guo's forcing
//! and without force (f64). Criterion reports throughput in cells/s: MLUPS = Melem/s. Compare with
//! `../shared/tools/perf/` (STREAM, lbmpy) run in the same session.
//!
//! An in-place step alternates two passes (neighbour, local), so each measured iteration is
//! two steps and the throughput counts two lattice updates.

use capsule_lbm::lbm::{Boundary, Dims, Forcing, Lattice, LatticeParams, Precision, StreamPattern};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::time::Duration;

fn lattice(field: bool, forcing: Forcing, precision: Precision, stream: StreamPattern) -> Lattice {
    let dims = Dims::new(125, 125, 100);
    let mut p = LatticeParams::new(dims, 0.8, Boundary::shear(1e-4, dims.ny));
    p.forcing = forcing;
    p.precision = precision;
    p.stream = stream;
    let mut lat = Lattice::new(p).unwrap();
    let n = dims.cells();
    let f = lat.force_mut();
    for c in 0..n {
        let s = (c as f64 * 0.618).fract() - 0.5;
        f[0][c] = 1e-6 * s;
        f[1][c] = -1e-6 * s;
        f[2][c] = 5e-7 * s;
    }
    if field {
        let v = lat.s_nu_field_mut();
        for (c, x) in v.iter_mut().enumerate() {
            *x = if c % 7 < 3 { 1.0 / 0.8 } else { 1.0 / 2.0 };
        }
    }
    lat
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("lbm_step_125x125x100");
    // Two steps per iteration (both in-place passes).
    g.throughput(Throughput::Elements(2 * 125 * 125 * 100));
    g.sample_size(10);
    g.warm_up_time(Duration::from_secs(1));
    g.measurement_time(Duration::from_secs(4));
    let two_steps = |lat: &mut Lattice| {
        lat.step();
        lat.step();
    };
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        for (precision, stream) in [
            (Precision::F64, StreamPattern::InPlace),
            (Precision::F64, StreamPattern::TwoArray),
            (Precision::F32, StreamPattern::InPlace),
            (Precision::F32, StreamPattern::TwoArray),
            (Precision::F32Math, StreamPattern::InPlace),
        ] {
            let mut lat = lattice(false, Forcing::LallemandLuo, precision, stream);
            pool.install(|| two_steps(&mut lat));
            let name = format!(
                "mrt_force/{}_{}/{threads}t",
                precision.name(),
                stream.name()
            );
            g.bench_function(name, |b| b.iter(|| pool.install(|| two_steps(&mut lat))));
            drop(lat);
        }
        for (name, field, forcing, force, precision) in [
            (
                "mrt_force_viscosity_field",
                true,
                Forcing::LallemandLuo,
                true,
                Precision::F64,
            ),
            (
                "mrt_force_viscosity_field",
                true,
                Forcing::LallemandLuo,
                true,
                Precision::F32Math,
            ),
            ("mrt_force_guo", false, Forcing::Guo, true, Precision::F64),
            (
                "mrt_no_force",
                false,
                Forcing::LallemandLuo,
                false,
                Precision::F64,
            ),
        ] {
            let mut lat = lattice(field, forcing, precision, StreamPattern::InPlace);
            if !force {
                lat.clear_force();
            }
            pool.install(|| two_steps(&mut lat));
            g.bench_function(
                format!("{name}/{}_in_place/{threads}t", precision.name()),
                |b| b.iter(|| pool.install(|| two_steps(&mut lat))),
            );
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
