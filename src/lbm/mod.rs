//! Lattice Boltzmann (paper §2.1).
