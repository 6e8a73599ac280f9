//! The application: what the `capsule` binary does with the library. A scene checked and
//! costed ([`check`]), a run folder driven to its end or resumed ([`run`]), an ensemble of
//! runs and its paper-§4 report ([`ensemble`]), the lattice-only demo ([`poiseuille`]), and
//! the studies built from runs: mesh and lattice convergence ([`convergence`], paper
//! Fig. 3), the speed–accuracy map ([`tradeoff`]) and the corners of the parameter space
//! ([`extremes`]), the error budget against the published answer ([`bias`]), the small-deformation limit
//! ([`small_deformation`]) and the resolution ladders ([`ladders`]); the immersed boundary's own length scales and mobility
//! ([`hydrodynamic_radius`], [`moment_radii`], [`normal_mobility`]).
//!
//! This layer sits on top: it calls the physics library (`lbm`, `ibm`, `membrane`,
//! `viscosity`, `coupling`, `sim`, `analysis`) and the leaves (`io`, `report`); nothing below
//! imports it.

pub mod bias;
pub mod check;
pub mod convergence;
pub mod ensemble;
pub mod extremes;
pub mod hydrodynamic_radius;
pub mod ladders;
pub mod moment_radii;
pub mod normal_mobility;
pub mod poiseuille;
pub mod resources;
pub mod run;
mod shell;
pub mod small_deformation;
pub mod tradeoff;
