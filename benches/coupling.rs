//! What each part of one coupled step costs at the paper's full resolution (125 × 125 × 100,
//! a = 12.5, 5120 triangles) with every optional physics on (V = 5, η = 10, G = 50,
//! Eb = 0.025): the immersed-boundary work on its box (interpolation, spreading, viscosity
//! field), the membrane forces, and the lattice step, so the optional physics can be stated
//! as a fraction of a step.

use capsule_lbm::scene::Scene;
use capsule_lbm::sim::Simulation;
use criterion::{criterion_group, criterion_main, Criterion};

fn sim() -> Simulation {
    let text = "[capsule]\nradius = 12.5\nmesh_level = 4\n[physics]\nCa = 0.05\nV = 5.0\neta = 10.0\nG = 50.0\nEb = 0.025\n";
    let mut s = Simulation::new(&Scene::from_toml(text).unwrap()).unwrap();
    for _ in 0..3 {
        s.advance().unwrap();
    }
    s
}

fn bench(c: &mut Criterion) {
    let mut s = sim();
    let mut g = c.benchmark_group("coupled_step_paper_resolution");
    g.sample_size(10);
    g.bench_function("interpolate_box", |b| {
        b.iter(|| s.coupling.interpolate(&s.lattice, &mut s.capsule).unwrap())
    });
    g.bench_function("membrane_forces_sls_bending", |b| {
        b.iter(|| {
            s.capsule
                .membrane
                .forces_no_update(&s.capsule.positions, 1.0, &mut s.capsule.forces)
                .unwrap()
        })
    });
    g.bench_function("spread_box", |b| {
        b.iter(|| s.coupling.spread(&mut s.lattice, &s.capsule).unwrap())
    });
    g.bench_function("viscosity_field_box", |b| {
        b.iter(|| {
            s.coupling
                .viscosity(&mut s.lattice, &s.capsule.positions)
                .unwrap()
        })
    });
    g.bench_function("lattice_step_force_and_viscosity", |b| {
        b.iter(|| s.lattice.step())
    });
    g.bench_function("whole_coupled_step", |b| b.iter(|| s.advance().unwrap()));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
