//! Determinism and sweep equivalence. (1) The fast passes (vector lanes, streaming fused with
//! the collision, rows in parallel; in place with the AA pattern or with two arrays; f64 or
//! f32 storage) give bitwise the same logical state as the plain reference step (one cell at a
//! time with the scalar kernel, through the same storage and arithmetic: f64, f32 storage with
//! f64 arithmetic, or f32 arithmetic on the f32 deviations), after every step (so on both
//! parities of the in-place pattern), for both forcing schemes, with and without the force and
//! viscosity fields (the field also with the MRT's ghost rates following it), with moving
//! walls and periodic y. (2) One and two threads give bitwise
//! identical results. (3) The in-place and two-array patterns give the same bits. All are
//! exact statements: the tolerance is zero.

use crate::lbm_conservation::{random_box_rates, random_box_stored};
use capsule_lbm::lbm::{Boundary, Dims, Forcing, Lattice, Precision, StreamPattern};

const STORAGES: [(Precision, StreamPattern); 6] = [
    (Precision::F64, StreamPattern::InPlace),
    (Precision::F64, StreamPattern::TwoArray),
    (Precision::F32, StreamPattern::InPlace),
    (Precision::F32, StreamPattern::TwoArray),
    (Precision::F32Math, StreamPattern::InPlace),
    (Precision::F32Math, StreamPattern::TwoArray),
];

fn same_bits(a: &Lattice, b: &Lattice) -> bool {
    a.populations()
        .iter()
        .zip(b.populations().iter())
        .all(|(x, y)| x.to_bits() == y.to_bits())
}

/// 25 fast steps and 25 reference steps from two copies of the same lattice: same bits after
/// every step?
fn sweep_matches_reference(make: impl Fn() -> Lattice) -> bool {
    let (mut a, mut b) = (make(), make());
    for _ in 0..25 {
        a.step();
        b.step_reference();
        if !same_bits(&a, &b) {
            return false;
        }
    }
    true
}

#[test]
fn fast_sweep_equals_reference_step_bitwise() {
    // Row lengths: the 4-wide vector path's last chunk overlaps the one before by 1, 3, 2 and 0
    // lanes (nx = 23, 25, 10, 8); nx = 5 is shorter than two chunks and goes through the scalar
    // kernel. The 8-wide f32 kernel: 7, 1, 0 lanes (nx = 23, 25, 16), scalar at nx < 16.
    for dims in [23, 25, 10, 8, 5, 16].map(|nx| Dims::new(nx, 9, 5)) {
        fast_sweep_equals_reference_step_at(dims);
    }
}

fn fast_sweep_equals_reference_step_at(dims: Dims) {
    for (precision, stream) in STORAGES {
        for boundary in [Boundary::shear(0.003, dims.ny), Boundary::Periodic] {
            for forcing in [Forcing::LallemandLuo, Forcing::Guo] {
                // With the viscosity field also with the ghost rates following it.
                let variants = [
                    (false, false, false),
                    (true, false, false),
                    (false, true, false),
                    (true, true, false),
                    (true, true, true),
                ];
                for (force, field, follow) in variants {
                    let make = || {
                        let storage = (precision, stream);
                        let mut l =
                            random_box_rates(dims, forcing, field, boundary, 5, storage, follow);
                        if !force {
                            l.clear_force();
                        }
                        l
                    };
                    assert!(
                        sweep_matches_reference(make),
                        "{dims:?} {precision:?} {stream:?} {boundary:?} {forcing:?} \
                         force={force} field={field} follow={follow}: sweep differs from the \
                         reference"
                    );
                }
            }
        }
    }
}

#[test]
fn in_place_and_two_array_streaming_give_the_same_bits() {
    // Rows shorter than two vector chunks take the scalar kernel only: cover both (nx = 5 and
    // 23) and an odd and even number of steps.
    for dims in [Dims::new(23, 9, 5), Dims::new(5, 6, 4)] {
        for precision in [Precision::F64, Precision::F32, Precision::F32Math] {
            let make = |stream| {
                random_box_stored(
                    dims,
                    Forcing::LallemandLuo,
                    true,
                    Boundary::shear(0.003, dims.ny),
                    11,
                    precision,
                    stream,
                )
            };
            let (mut a, mut b) = (make(StreamPattern::InPlace), make(StreamPattern::TwoArray));
            for t in 0..12 {
                a.step();
                b.step();
                assert!(
                    same_bits(&a, &b),
                    "{dims:?} {precision:?}: differ after {t} steps"
                );
                assert_eq!(a.total_mass().to_bits(), b.total_mass().to_bits());
            }
        }
    }
}

#[test]
fn one_and_two_threads_are_bitwise_identical() {
    // Large enough (>= stream_collide::PARALLEL_MIN_CELLS) to take the parallel path.
    let dims = Dims::new(40, 36, 30);
    assert!(dims.cells() >= capsule_lbm::lbm::stream_collide::PARALLEL_MIN_CELLS);
    let run = |threads: usize, steps: usize, precision: Precision| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut l = random_box_stored(
                dims,
                Forcing::LallemandLuo,
                true,
                Boundary::shear(0.002, dims.ny),
                9,
                precision,
                StreamPattern::InPlace,
            );
            for _ in 0..steps {
                l.step();
            }
            l.populations().to_vec()
        })
    };
    // An even and an odd number of in-place steps end on the two layouts.
    for (steps, precision) in [
        (20, Precision::F64),
        (21, Precision::F64),
        (21, Precision::F32),
        (21, Precision::F32Math),
    ] {
        let (a, b) = (run(1, steps, precision), run(2, steps, precision));
        assert!(
            a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
            "{precision:?}, {steps} steps: 1 and 2 threads differ"
        );
    }
}

#[test]
fn force_free_rows_are_swept_bitwise_like_the_reference() {
    // The immersed boundary marks the rows its force box covers; the others are swept without
    // reading the force arrays, which must give the bits of a sweep that reads zeros.
    let dims = Dims::new(23, 9, 5);
    for (forcing, precision, stream) in [
        (
            Forcing::LallemandLuo,
            Precision::F64,
            StreamPattern::InPlace,
        ),
        (Forcing::Guo, Precision::F64, StreamPattern::InPlace),
        (
            Forcing::LallemandLuo,
            Precision::F64,
            StreamPattern::TwoArray,
        ),
        (
            Forcing::LallemandLuo,
            Precision::F32,
            StreamPattern::InPlace,
        ),
        (
            Forcing::LallemandLuo,
            Precision::F32Math,
            StreamPattern::InPlace,
        ),
    ] {
        let make = || {
            let mut l = random_box_stored(
                dims,
                forcing,
                true,
                Boundary::shear(0.003, dims.ny),
                7,
                precision,
                stream,
            );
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
            // The viscosity coupling likewise marks the rows of its box; elsewhere the rate
            // field holds the uniform s_nu and is not read.
            let s = l.s_nu();
            let field = l.s_nu_field_mut();
            for z in 0..dims.nz {
                for y in 0..dims.ny {
                    if !((3..7).contains(&y) && (2..4).contains(&z)) {
                        for x in 0..dims.nx {
                            field[dims.cell(x, y, z)] = s;
                        }
                    }
                }
            }
            l.set_s_nu_rows(|y, z| (3..7).contains(&y) && (2..4).contains(&z));
            l
        };
        assert!(
            sweep_matches_reference(make),
            "{forcing:?} {precision:?} {stream:?}: sparse-row sweep differs from the reference"
        );
    }
}
