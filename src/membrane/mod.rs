//! The capsule membrane (paper §2.4–2.5): mesh, geometry, elasticity, viscosity, bending.
