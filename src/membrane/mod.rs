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
    /// A modulus, viscosity or curvature that is not positive and finite (c₀ need only be
    /// finite).
    #[error("parameter {name} must be positive and finite, got {value}")]
    BadParameter {
        /// The parameter (`E_s`, `E_m`, `mu_s`, `E_B`, `c0`, ...).
        name: &'static str,
        /// Its value.
        value: Real,
    },
    /// An element whose area ratio J = A/A₀ is not positive: flipped, collapsed, or degenerate
    /// already in the reference shape.
    #[error("element {element} is inverted or degenerate (area ratio J = {area_ratio:e})")]
    InvertedElement {
        /// The element (triangle index).
        element: usize,
        /// Its area ratio J (0 for a degenerate reference triangle).
        area_ratio: Real,
    },
    /// Bending (eqs. 2.17–2.21) was asked of a mesh with a boundary.
    #[error("bending needs a closed mesh")]
    OpenMesh,
    /// A vertex with fewer than three neighbours, too few for the curvature fit.
    #[error("vertex {vertex} has fewer than three neighbours")]
    SmallRing {
        /// The vertex.
        vertex: usize,
    },
    /// The curvature fit gave a non-finite κ or κ_g, or a non-positive mixed area.
    #[error("the curvature fit at vertex {vertex} failed (degenerate one ring)")]
    BadCurvature {
        /// The vertex.
        vertex: usize,
    },
    /// A position or force array whose length is not the mesh's vertex count.
    #[error("array length {got} does not match the mesh ({expected})")]
    Length {
        /// The mesh's vertex count.
        expected: usize,
        /// The array's length.
        got: usize,
    },
    /// A restored viscoelastic history whose length is not the membrane's element count.
    #[error("history of {got} elements does not match the membrane ({expected})")]
    HistoryLength {
        /// The membrane's element count.
        expected: usize,
        /// The history's length.
        got: usize,
    },
    /// The mesh itself is invalid.
    #[error(transparent)]
    Mesh(#[from] MeshError),
}
