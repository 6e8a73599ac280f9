//! Lattice updates per second of one MRT step on the paper's full lattice (125 × 125 × 100),
//! shear walls, with a per-cell force field, with and without the per-cell viscosity field,
//! f64, on 1 and 2 threads. Criterion reports throughput in cells/s: MLUPS = Melem/s.
//! Compare with `../shared/tools/perf/` (STREAM, lbmpy, C reference) run in the same session.

use capsule_lbm::lbm::{Boundary, Dims, Forcing, Lattice, LatticeParams};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn lattice(field: bool, forcing: Forcing) -> Lattice {
    let dims = Dims::new(125, 125, 100);
    let mut p = LatticeParams::new(dims, 0.8, Boundary::shear(1e-4, dims.ny));
    p.forcing = forcing;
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
    g.throughput(Throughput::Elements(125 * 125 * 100));
    g.sample_size(10);
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        for (name, field, forcing) in [
            ("mrt_force", false, Forcing::LallemandLuo),
            ("mrt_force_viscosity_field", true, Forcing::LallemandLuo),
            ("mrt_force_guo", false, Forcing::Guo),
        ] {
            let mut lat = lattice(field, forcing);
            pool.install(|| lat.step());
            g.bench_function(format!("{name}/{threads}t"), |b| {
                b.iter(|| pool.install(|| lat.step()))
            });
        }
        let mut lat = lattice(false, Forcing::LallemandLuo);
        lat.clear_force();
        g.bench_function(format!("mrt_no_force/{threads}t"), |b| {
            b.iter(|| pool.install(|| lat.step()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
