//! The capsule membrane (paper §2.4–2.5): the icosahedral mesh ([`mesh`]), global geometry and
//! the Taylor deformation ([`geometry`]), constitutive laws with membrane viscosity
//! ([`laws`], eqs. 2.11–2.15), finite elements in a common plane (`charrier`, eq. 2.16) and
//! Helfrich bending ([`helfrich`], eqs. 2.17–2.21).
//!
//! Nodal forces everywhere are the forces the membrane exerts on its nodes (restoring: minus
//! the energy gradient for the elastic part), ready to be spread to the fluid.
//!
//! Use: build a [`Mesh`] (e.g. [`Mesh::icosphere`]), then
//! `Membrane::new(mesh, Law::StandardLinearSolid { e_s, e_m, mu_s }, Some(Bending::new(e_b, c0)))`;
//! each step call [`Membrane::forces`] with the node positions and the time step (it advances
//! the viscoelastic history once). `Membrane::elastic_forces` and
//! [`Membrane::bending_forces`] give the contributions, [`Membrane::forces_no_update`] a pure
//! evaluation, [`Membrane::history`]/`Membrane::set_history` the checkpointable state.
//! [`VolumeMoments::of`] gives volume, centroid, inertia and the Taylor deformation.

pub(crate) mod charrier;
pub mod geometry;
pub mod helfrich;
pub mod laws;
pub mod mesh;

pub use charrier::Membrane;
pub use geometry::VolumeMoments;
pub use helfrich::{Bending, Helfrich};
pub use laws::{ElementHistory, Law, Recurrence};
pub use mesh::{Mesh, MeshError};

use crate::Real;

/// Errors of the membrane model. Each names the parameter, element or vertex at fault.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum MembraneError {
    #[error("parameter {name} must be positive and finite, got {value}")]
    BadParameter { name: &'static str, value: Real },
    #[error("element {element} is inverted or degenerate (area ratio J = {area_ratio:e})")]
    InvertedElement { element: usize, area_ratio: Real },
    #[error("bending needs a closed mesh")]
    OpenMesh,
    #[error("vertex {vertex} has fewer than three neighbours")]
    SmallRing { vertex: usize },
    #[error("the curvature fit at vertex {vertex} failed (degenerate one ring)")]
    BadCurvature { vertex: usize },
    #[error("array length {got} does not match the mesh ({expected})")]
    Length { expected: usize, got: usize },
    #[error("history of {got} elements does not match the membrane ({expected})")]
    HistoryLength { expected: usize, got: usize },
    #[error(transparent)]
    Mesh(#[from] MeshError),
}
