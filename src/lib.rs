//! # capsule-lbm
//!
//! A deformable capsule (a thin elastic or viscoelastic membrane around a fluid drop) in simple
//! shear flow, after *Response and recovery times of elastic and viscoelastic capsules in shear
//! flow* (the spec, `../shared/paper.txt`). One time step, in the paper's order:
//!
//! 1. interpolate the fluid velocity to the membrane nodes with the 4-point cosine kernel
//!    (eqs. 2.4–2.6, [`ibm`]);
//! 2. move the nodes by forward Euler (eq. 2.7);
//! 3. membrane forces: finite elements in a common plane, neo-Hookean elasticity with
//!    standard-linear-solid viscosity (eqs. 2.11–2.16), Helfrich bending (eqs. 2.17–2.21)
//!    ([`membrane`]);
//! 4. spread the nodal forces to the lattice (eq. 2.8, [`ibm`]);
//! 5. when the inner and outer viscosities differ, rebuild the viscosity field from the
//!    smoothed Heaviside of the signed distance (eqs. 2.9–2.10, [`viscosity`]);
//! 6. one D3Q19 multiple-relaxation-time lattice Boltzmann step with the body force added in
//!    moment space (eqs. 2.1–2.3, [`lbm`]).
//!
//! Each physics module knows its own physics only; files ([`io`]) and plots ([`report`]) are
//! leaves. The application ([`app`]: run folders, ensembles, studies) sits on top and nothing
//! in the library imports it.

#![warn(missing_docs)]

pub mod analysis;
pub mod app;
pub mod coupling;
pub mod ibm;
pub mod io;
pub mod lbm;
pub mod membrane;
pub mod report;
pub mod scene;
pub mod sim;
pub mod units;
pub mod viscosity;

/// The one floating-point type of the project.
pub type Real = f64;
