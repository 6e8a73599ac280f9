//! Lagrangian-side costs at the paper's resolution: membrane forces for the level-4 icosphere
//! (5120 triangles, 2562 nodes), interpolation and spreading of its nodes on the 125 × 125 × 100
//! lattice, and the viscosity field of a sphere of radius 12.5 on that lattice.
//! `cargo bench -p capsule-lbm-benches --bench membrane -- --warm-up-time 1 --measurement-time 3`

use capsule_lbm::ibm::{interpolate, spread, Cosine4, Grid};
use capsule_lbm::membrane::helfrich::CurvatureFit;
use capsule_lbm::membrane::{Bending, Law, Membrane, Mesh};
use capsule_lbm::viscosity::ViscosityField;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::Vector3;
use std::hint::black_box;

fn setup() -> (Mesh, Vec<Vector3<f64>>) {
    let mesh = Mesh::icosphere(4, 12.5).unwrap();
    let c = Vector3::new(62.3, 62.1, 49.7);
    // A mildly deformed capsule so no branch is trivially the reference one.
    let x = mesh
        .vertices
        .iter()
        .map(|v| Vector3::new(1.1 * v.x + 0.1 * v.y, 0.95 * v.y, v.z / 1.045) + c)
        .collect();
    (mesh, x)
}

fn membrane(c: &mut Criterion) {
    let (mesh, x) = setup();
    let n = mesh.n_vertices();
    let mut out = vec![Vector3::zeros(); n];
    let mut g = c.benchmark_group("membrane_level4");
    g.throughput(Throughput::Elements(n as u64));
    let mut nh = Membrane::new(mesh.clone(), Law::NeoHookean { e_s: 1.0 }, None).unwrap();
    g.bench_function("elastic_neo_hookean", |b| {
        b.iter(|| nh.forces(black_box(&x), 0.1, &mut out).unwrap())
    });
    let mut sls = Membrane::new(
        mesh.clone(),
        Law::StandardLinearSolid {
            e_s: 1.0,
            e_m: 10.0,
            mu_s: 5.0,
        },
        None,
    )
    .unwrap();
    g.bench_function("elastic_sls", |b| {
        b.iter(|| sls.forces(black_box(&x), 0.1, &mut out).unwrap())
    });
    for (name, fit) in [
        ("bending_quadratic", CurvatureFit::OneRingQuadratic),
        ("bending_quartic", CurvatureFit::TwoRingQuartic),
    ] {
        let mut m = Membrane::new(
            mesh.clone(),
            Law::NeoHookean { e_s: 1.0 },
            Some(Bending {
                e_b: 0.1,
                c0: 0.0,
                fit,
            }),
        )
        .unwrap();
        g.bench_function(name, |b| {
            b.iter(|| m.bending_forces(black_box(&x), &mut out).unwrap())
        });
    }
    g.finish();
}

fn ibm(c: &mut Criterion) {
    let (mesh, x) = setup();
    let n = mesh.n_vertices();
    let grid = Grid::new(125, 125, 100, [true, false, true]);
    let u: Vec<Vec<f64>> = (0..3)
        .map(|k| {
            (0..grid.len())
                .map(|i| ((i * (k + 3)) % 17) as f64 * 1e-3)
                .collect()
        })
        .collect();
    let (mut fx, mut fy, mut fz) = (
        vec![0.0; grid.len()],
        vec![0.0; grid.len()],
        vec![0.0; grid.len()],
    );
    let mut vel = vec![Vector3::zeros(); n];
    let forces: Vec<Vector3<f64>> = (0..n)
        .map(|i| Vector3::new(1e-4 * i as f64, -1e-4, 2e-4))
        .collect();
    let mut g = c.benchmark_group("ibm_level4_on_125x125x100");
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function("interpolate", |b| {
        b.iter(|| interpolate::<Cosine4>(&grid, [&u[0], &u[1], &u[2]], black_box(&x), &mut vel))
    });
    g.bench_function("spread", |b| {
        b.iter(|| spread::<Cosine4>(&grid, black_box(&x), &forces, [&mut fx, &mut fy, &mut fz]))
    });
    g.finish();
    let mut vf = ViscosityField::new(grid, &mesh);
    let mut mu = vec![0.0; grid.len()];
    let sphere: Vec<_> = mesh
        .vertices
        .iter()
        .map(|v| v + Vector3::new(62.3, 62.1, 49.7))
        .collect();
    c.bench_function("viscosity_field_sphere_r12.5_on_125x125x100", |b| {
        b.iter(|| vf.update(black_box(&sphere), 5.0, 1.0, &mut mu))
    });
}

criterion_group!(benches, membrane, ibm);
criterion_main!(benches);
