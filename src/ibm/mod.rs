//! Immersed-boundary operators (paper §2.2): delta kernels, interpolation, spreading.
