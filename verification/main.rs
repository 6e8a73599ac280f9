//! The verification suite: one test binary, one module per case. Each case has a quick tier
//! (the gate, `cargo test --release`) and a full tier (`#[ignore]`d; `cargo test --release --
//! --ignored`). Each writes its plots to `target/verification/<case>/` and snapshots its key
//! numbers with insta (rounded, so round-off stays out of the snapshots).

mod capsule_bending;
mod capsule_common;
mod capsule_convergence;
mod capsule_elastic;
mod capsule_ladders;
mod capsule_observer;
mod capsule_protocol;
mod capsule_restart;
mod capsule_sls;
mod capsule_small_deformation;
mod capsule_viscosity_ratio;
mod cli;
mod cluster;
mod common;
mod ensemble;
mod extremes;
mod faults;
mod figures;
mod fits_reference;
mod helfrich;
mod ibm_hydrodynamic_radius;
mod ibm_identities;
mod ibm_moment_radii;
mod ibm_normal_mobility;
mod lbm_bad_input;
mod lbm_conservation;
mod lbm_couette;
mod lbm_determinism;
mod lbm_layered_couette;
mod lbm_poiseuille;
mod lbm_shear_wave;
mod membrane_geometry;
mod membrane_invariants;
mod membrane_stretch;
mod resources;
mod scene_fuzz;
mod sls;
mod soak;
mod tradeoff;
