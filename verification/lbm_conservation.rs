//! Mass and momentum: in a periodic box with a random, steady per-cell force field, the total
//! mass is conserved to round-off and the total momentum grows by exactly the total force each
//! step (P(t) = P(0) + t ΣF), for both forcing schemes, with and without a viscosity field.
//! Tolerances: accumulated round-off, measured (see the assertions).

use crate::common::{out_dir, sig};
use capsule_lbm::lbm::{Boundary, Dims, Forcing, Lattice, LatticeParams, Precision, StreamPattern};
use capsule_lbm::report::plot::{Plot, Series};

pub fn random_box(
    dims: Dims,
    forcing: Forcing,
    field: bool,
    boundary: Boundary,
    seed: u64,
) -> Lattice {
    random_box_stored(
        dims,
        forcing,
        field,
        boundary,
        seed,
        Precision::F64,
        StreamPattern::InPlace,
    )
}

/// [`random_box`] with the given population storage and stream pattern.
pub fn random_box_stored(
    dims: Dims,
    forcing: Forcing,
    field: bool,
    boundary: Boundary,
    seed: u64,
    precision: Precision,
    stream: StreamPattern,
) -> Lattice {
    random_box_rates(
        dims,
        forcing,
        field,
        boundary,
        seed,
        (precision, stream),
        false,
    )
}

/// [`random_box_stored`] with the MRT's s_q, s_m following the viscosity field (`follow`,
/// `Rates::following` at the box's τ) or fixed.
pub fn random_box_rates(
    dims: Dims,
    forcing: Forcing,
    field: bool,
    boundary: Boundary,
    seed: u64,
    (precision, stream): (Precision, StreamPattern),
    follow: bool,
) -> Lattice {
    let mut s = seed.wrapping_mul(0x9E3779B97F4A7C15) | 1;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut p = LatticeParams::new(dims, 0.7, boundary);
    if follow {
        p.rates = p.rates.following(0.7);
    }
    p.forcing = forcing;
    p.precision = precision;
    p.stream = stream;
    let mut lat = Lattice::new(p).unwrap();
    let init: Vec<(f64, [f64; 3])> = (0..dims.cells())
        .map(|_| {
            (
                1.0 + 0.01 * rnd(),
                [0.01 * rnd(), 0.01 * rnd(), 0.01 * rnd()],
            )
        })
        .collect();
    lat.set_equilibrium(|x, y, z| init[dims.cell(x, y, z)]);
    let n = dims.cells();
    let f = lat.force_mut();
    for c in 0..n {
        for d in 0..3 {
            f[d][c] = 1e-5 * rnd();
        }
    }
    if field {
        let v = lat.s_nu_field_mut();
        for x in v.iter_mut() {
            *x = 1.0 / (0.6 + 0.8 * (rnd() + 0.5));
        }
    }
    lat
}

#[test]
fn mass_and_momentum_balance() {
    let dims = Dims::new(20, 12, 10);
    let steps = 2000;
    let mut out = Vec::new();
    let mut plot = Plot::new(
        "Conservation in a periodic box",
        "step",
        "log10 relative error",
    );
    for (forcing, field) in [
        (Forcing::LallemandLuo, false),
        (Forcing::Guo, false),
        (Forcing::LallemandLuo, true),
        (Forcing::Guo, true),
    ] {
        let mut lat = random_box(dims, forcing, field, Boundary::Periodic, 3);
        let m0 = lat.total_mass();
        let p0 = lat.total_momentum();
        let ftot: [f64; 3] = std::array::from_fn(|d| lat.force().unwrap()[d].iter().sum());
        let scale = m0 * 0.01;
        let (mut em, mut ep) = (0.0f64, 0.0f64);
        let mut hist = Vec::new();
        for t in 1..=steps {
            lat.step();
            let dm = (lat.total_mass() - m0).abs() / m0;
            let p = lat.total_momentum();
            let dp = (0..3)
                .map(|d| (p[d] - p0[d] - t as f64 * ftot[d]).abs())
                .fold(0.0, f64::max)
                / scale;
            em = em.max(dm);
            ep = ep.max(dp);
            if t % 50 == 0 {
                hist.push((t as f64, dm.max(dp).max(1e-18).log10()));
            }
        }
        eprintln!("{forcing:?} field={field}: mass {em:e} momentum {ep:e}");
        // Measured over 2000 steps: mass ≤ 3.4e-14, momentum ≤ 7.2e-14 (relative to 1 % of the
        // mass, the velocity scale): round-off accumulating like √t. Bounds: 1e-13 and 2e-13.
        assert!(em < 1e-13, "mass drift {em:e}");
        assert!(ep < 2e-13, "momentum error {ep:e}");
        plot = plot.with(Series::line(format!("{forcing:?}, field={field}"), hist));
        out.push(format!(
            "{forcing:?} field={field}: mass to 1e-13, momentum to 2e-13 over {steps} steps"
        ));
    }
    plot.write_svg(&out_dir("conservation").join("errors.svg"))
        .unwrap();
    let _ = sig;
    insta::assert_snapshot!("conservation", out.join("\n"));
}

#[test]
fn mass_and_momentum_balance_in_f32_storage() {
    // f32 storage rounds every stored deviation once per step: mass and momentum are no
    // longer conserved to f64 round-off but to the accumulated f32 rounding of the deviations.
    let dims = Dims::new(20, 12, 10);
    let steps = 2000;
    let cases = [
        (Forcing::LallemandLuo, false, Precision::F32),
        (Forcing::Guo, true, Precision::F32),
        (Forcing::LallemandLuo, false, Precision::F32Math),
        (Forcing::Guo, true, Precision::F32Math),
    ];
    for (forcing, field, precision) in cases {
        let mut lat = random_box_stored(
            dims,
            forcing,
            field,
            Boundary::Periodic,
            3,
            precision,
            StreamPattern::InPlace,
        );
        let m0 = lat.total_mass();
        let p0 = lat.total_momentum();
        let ftot: [f64; 3] = std::array::from_fn(|d| lat.force().unwrap()[d].iter().sum());
        let scale = m0 * 0.01;
        let (mut em, mut ep) = (0.0f64, 0.0f64);
        for t in 1..=steps {
            lat.step();
            em = em.max((lat.total_mass() - m0).abs() / m0);
            let p = lat.total_momentum();
            ep = ep.max(
                (0..3)
                    .map(|d| (p[d] - p0[d] - t as f64 * ftot[d]).abs())
                    .fold(0.0, f64::max)
                    / scale,
            );
        }
        eprintln!("{precision:?} {forcing:?} field={field}: mass {em:e} momentum {ep:e}");
        // Measured over 2000 steps, f32: mass ≤ 5.5e-12 (Guo with the field), momentum
        // ≤ 2.5e-10 (paper forcing): the f32 rounding of the deviations (~6e-8 of ~1e-3)
        // accumulating. f32_math (collided in f32): mass ≤ 3.8e-12, momentum ≤ 7.1e-10 (paper
        // forcing; Guo with the field 2.4e-12, 6.7e-10). Bounds: 2x.
        let (mass, momentum) = match precision {
            Precision::F32Math => (F32_MATH_MASS_BOUND, F32_MATH_MOMENTUM_BOUND),
            _ => (F32_MASS_BOUND, F32_MOMENTUM_BOUND),
        };
        assert!(em < mass, "{precision:?} mass drift {em:e}");
        assert!(ep < momentum, "{precision:?} momentum error {ep:e}");
    }
}
const F32_MASS_BOUND: f64 = 1.1e-11;
const F32_MOMENTUM_BOUND: f64 = 5e-10;
const F32_MATH_MASS_BOUND: f64 = 7.6e-12;
const F32_MATH_MOMENTUM_BOUND: f64 = 1.4e-9;
