//! Invalid lattice input is refused with an error that names the parameter and the bound,
//! never a panic: τ ≤ ½ (the collision's stability bound s_ν < 2), τ above the accuracy bound,
//! non-finite values, non-positive sizes, relaxation rates outside (0, 2), a wall speed above
//! Mach 0.1 of the lattice sound speed, a viscosity field outside the stable range. The
//! extremes τ = 0.51 and τ = 10 themselves run (Couette and Poiseuille cases).

use capsule_lbm::lbm::{Boundary, Dims, Lattice, LatticeParams, Precision};

fn refused(p: LatticeParams, name: &str) -> String {
    match Lattice::new(p) {
        Ok(_) => panic!("accepted invalid {name}"),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains(name), "error `{msg}` does not name `{name}`");
            msg
        }
    }
}

#[test]
fn invalid_lattice_parameters_are_refused_by_name() {
    // The same refusals, with the same messages, whatever the population storage.
    let msgs = refusals(Precision::F64);
    assert_eq!(msgs, refusals(Precision::F32));
    assert_eq!(msgs, refusals(Precision::F32Math));
    insta::assert_snapshot!("bad_input_messages", msgs.join("\n"));
}

fn refusals(precision: Precision) -> Vec<String> {
    let mut ok = LatticeParams::new(Dims::new(4, 8, 4), 0.8, Boundary::shear(0.001, 8));
    ok.precision = precision;
    assert!(Lattice::new(ok).is_ok());
    let mut msgs = Vec::new();
    for tau in [0.5, 0.49, 0.500001, f64::NAN, f64::INFINITY, 1e6, -1.0] {
        msgs.push(refused(LatticeParams { tau, ..ok }, "tau"));
    }
    for (d, name) in [
        (Dims::new(0, 8, 4), "nx"),
        (Dims::new(4, 0, 4), "ny"),
        (Dims::new(4, 8, 0), "nz"),
    ] {
        msgs.push(refused(LatticeParams { dims: d, ..ok }, name));
    }
    let mut p = ok;
    p.rates.s_e = 2.0;
    msgs.push(refused(p, "s_e"));
    p.rates.s_e = f64::NAN;
    msgs.push(refused(p, "s_e"));
    let fast = Boundary::Walls {
        bottom: [0.0; 3],
        top: [0.06, 0.0, 0.0],
    };
    msgs.push(refused(
        LatticeParams {
            boundary: fast,
            ..ok
        },
        "wall velocity (top)",
    ));
    let nan = Boundary::Walls {
        bottom: [f64::NAN, 0.0, 0.0],
        top: [0.0; 3],
    };
    msgs.push(refused(
        LatticeParams {
            boundary: nan,
            ..ok
        },
        "wall velocity (bottom)",
    ));
    // Exactly at the Mach bound is accepted.
    let edge = Boundary::Walls {
        bottom: [0.0; 3],
        top: [capsule_lbm::lbm::lattice::MAX_WALL_SPEED, 0.0, 0.0],
    };
    assert!(Lattice::new(LatticeParams {
        boundary: edge,
        ..ok
    })
    .is_ok());

    let mut lat = Lattice::new(ok).unwrap();
    lat.s_nu_field_mut()[5] = 2.5;
    let e = lat.check_rate_field().unwrap_err().to_string();
    assert!(e.contains("s_nu field") && e.contains("cell 5"), "{e}");
    let e = lat.set_populations(&[1.0; 7]).unwrap_err().to_string();
    assert!(e.contains("populations"), "{e}");
    msgs
}
