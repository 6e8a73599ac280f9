//! Viscosity field from the smoothed Heaviside of the signed distance (paper eqs. 2.9–2.10).
