//! Determinism and sweep equivalence. (1) The fast sweep (vector lanes, fused pull streaming,
//! rows in parallel) gives bitwise the same populations as the plain reference step (one cell
//! at a time with the scalar kernel), for both forcing schemes, with and without the force and
//! viscosity fields, with moving walls. (2) One and two threads give bitwise identical results.
//! Both are exact statements: the tolerance is zero.

use crate::lbm_conservation::random_box;
use capsule_lbm::lbm::{Boundary, Dims, Forcing};

/// 25 fast steps and 25 reference steps from two copies of the same lattice: same bits?
fn sweep_matches_reference(make: impl Fn() -> capsule_lbm::lbm::Lattice) -> bool {
    let (mut a, mut b) = (make(), make());
    for _ in 0..25 {
        a.step();
        b.step_reference();
    }
    a.populations()
        .iter()
        .zip(b.populations())
        .all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn fast_sweep_equals_reference_step_bitwise() {
    let dims = Dims::new(23, 9, 5);
    for forcing in [Forcing::LallemandLuo, Forcing::Guo] {
        for (force, field) in [(false, false), (true, false), (false, true), (true, true)] {
            let make = || {
                let mut l = random_box(dims, forcing, field, Boundary::shear(0.003, dims.ny), 5);
                if !force {
                    l.clear_force();
                }
                l
            };
            assert!(
                sweep_matches_reference(make),
                "{forcing:?} force={force} field={field}: sweep differs from the reference"
            );
        }
    }
}

#[test]
fn one_and_two_threads_are_bitwise_identical() {
    // Large enough (>= sweep::PARALLEL_MIN_CELLS) to take the parallel path.
    let dims = Dims::new(40, 36, 30);
    assert!(dims.cells() >= capsule_lbm::lbm::sweep::PARALLEL_MIN_CELLS);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut l = random_box(
                dims,
                Forcing::LallemandLuo,
                true,
                Boundary::shear(0.002, dims.ny),
                9,
            );
            for _ in 0..20 {
                l.step();
            }
            l.populations().to_vec()
        })
    };
    let (a, b) = (run(1), run(2));
    assert!(
        a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
        "1 and 2 threads differ"
    );
}

#[test]
fn force_free_rows_are_swept_bitwise_like_the_reference() {
    // The immersed boundary marks the rows its force box covers; the others are swept without
    // reading the force arrays, which must give the bits of a sweep that reads zeros.
    let dims = Dims::new(23, 9, 5);
    for forcing in [Forcing::LallemandLuo, Forcing::Guo] {
        let make = || {
            let mut l = random_box(dims, forcing, true, Boundary::shear(0.003, dims.ny), 7);
            let f = l.force_mut();
            for z in 0..dims.nz {
                for y in 0..dims.ny {
                    if !((2..5).contains(&y) && (1..3).contains(&z)) {
                        for x in 0..dims.nx {
                            let c = dims.cell(x, y, z);
                            for comp in f.iter_mut() {
                                comp[c] = 0.0;
                            }
                        }
                    }
                }
            }
            l.set_force_rows(|y, z| (2..5).contains(&y) && (1..3).contains(&z));
            l
        };
        assert!(
            sweep_matches_reference(make),
            "{forcing:?}: sparse-row sweep differs from the reference"
        );
    }
}
