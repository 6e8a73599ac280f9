//! Lattice Boltzmann (paper §2.1): D3Q19, multiple relaxation times in d'Humières' moment
//! basis (eq. 2.1), body force in moment space (eqs. 2.2–2.3, or Guo's as an alternative),
//! moving halfway bounce-back walls for simple shear (eq. 3.1), an optional per-cell viscosity.
//!
//! Parameter bounds (refused by [`LatticeParams::validate`] with the parameter's name):
//! τ ∈ (½ + 1e-5, 100], relaxation rates in (0, 2), sizes positive, wall speed ≤ Mach 0.1 of
//! c_s = 1/√3 (0.0577 lattice units), wall-normal wall velocity zero.
//!
//! Modules in dependency order: `d3q19` (velocities, moment basis), `lanes` and `mrt` (the
//! one-cell kernel), `params` (what defines a lattice), `storage` (arrays, f64 or f32),
//! `rows` (periodic wrap and walls), `stream_collide` (the passes over the lattice),
//! `lattice` (the state and its readers), `analytic` (exact solutions).

pub mod analytic;
pub(crate) mod d3q19;
pub mod lanes;
pub mod lattice;
pub(crate) mod mrt;
pub(crate) mod params;
pub(crate) mod rows;
pub mod storage;
pub mod stream_collide;

pub use lattice::Lattice;
pub use mrt::{rate_of_viscosity, viscosity_of_rate, Forcing, Rates};
pub use params::{Boundary, Dims, LatticeParams, LbmError, Precision, StreamPattern};
