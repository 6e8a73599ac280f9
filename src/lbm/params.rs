//! What defines a lattice and the bounds it is held to: size, relaxation, forcing, walls, and
//! how the populations are stored and streamed ([`Precision`], [`StreamPattern`]).
//! [`LatticeParams::validate`] refuses invalid input naming the parameter and the bound.

use super::d3q19::Q;
use super::mrt::{Forcing, Rates};
use crate::Real;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Largest wall speed accepted: Mach 0.1 of the lattice sound speed 1/√3.
pub const MAX_WALL_SPEED: Real = 0.1 / 1.732_050_807_568_877_2;
/// Largest relaxation time accepted. The collision is linearly stable for any τ > ½; large τ is
/// stable but inaccurate (the Poiseuille wall slip C grows with τ, measured C = 0.216 at τ = 10), so τ beyond
/// this is refused as a likely unit error.
pub(crate) const MAX_TAU: Real = 100.0;
/// Smallest accepted τ − ½: closer to ½ the viscosity is below 3e-6 and a lattice of any size
/// this code runs is under-resolved.
pub(crate) const MIN_TAU_EXCESS: Real = 1e-5;

/// Invalid lattice input, naming the parameter and the bound it broke.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LbmError {
    /// A parameter outside its valid range.
    #[error("lattice parameter `{name}` = {value} is invalid: {bound}")]
    Parameter {
        /// The parameter (`nx`, `tau`, `s_e`, a wall speed, ...).
        name: &'static str,
        /// Its value as given.
        value: String,
        /// The bound it broke and why the bound exists.
        bound: String,
    },
    /// The allocator refused an array (another process may hold the memory the estimate
    /// counted on): which array and how large, never an abort.
    #[error("could not allocate the {what} ({size}): out of memory")]
    Allocation {
        /// The array (populations, force field, viscosity field).
        what: &'static str,
        /// Its size in bytes, human-readable.
        size: String,
    },
}

pub(crate) fn param_err(
    name: &'static str,
    value: impl std::fmt::Display,
    bound: impl Into<String>,
) -> LbmError {
    LbmError::Parameter {
        name,
        value: value.to_string(),
        bound: bound.into(),
    }
}

/// Checks that τ is a valid relaxation time and returns s_ν = 1/τ.
pub(crate) fn checked_rate(name: &'static str, tau: Real) -> Result<Real, LbmError> {
    if !tau.is_finite() {
        return Err(param_err(name, tau, "must be finite"));
    }
    if tau <= 0.5 + MIN_TAU_EXCESS {
        return Err(param_err(
            name,
            tau,
            format!("must exceed 1/2 + {MIN_TAU_EXCESS:e} (stability: s_nu = 1/tau < 2)"),
        ));
    }
    if tau > MAX_TAU {
        return Err(param_err(
            name,
            tau,
            format!("must not exceed {MAX_TAU} (accuracy: the wall slip C g/nu grows with tau)"),
        ));
    }
    Ok(1.0 / tau)
}

/// How populations are held in memory between steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Precision {
    /// 8 bytes per population, the populations themselves (the reference path).
    #[default]
    F64,
    /// 4 bytes per population, the deviation f − w_i ρ₀ from the rest equilibrium (ρ₀ = 1), so
    /// the f32 digits go to what varies at low Mach; all arithmetic stays f64 in registers.
    F32,
    /// The storage of [`Precision::F32`] with the collision's arithmetic in f32 as well, on the
    /// deviations themselves (`mrt::collide` with `dev`), 8 cells per AVX2 register instead of
    /// 4: the peer's float32 (lbmpy computes in its storage type). A departure from issue 12's
    /// "arithmetic in f64", for speed where the sweep is bound by the cores; what it moves is
    /// measured in the README. Everything outside the sweep (moments, velocity, checkpoints)
    /// still widens to f64.
    F32Math,
}

impl Precision {
    /// Every precision, the default first.
    pub const ALL: [Precision; 3] = [Precision::F64, Precision::F32, Precision::F32Math];

    /// The precision of a [`Precision::name`].
    pub fn from_name(name: &str) -> Option<Precision> {
        Precision::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The name in scenes, summaries and benchmark labels: `f64`, `f32` or `f32_math`.
    pub fn name(self) -> &'static str {
        match self {
            Precision::F64 => "f64",
            Precision::F32 => "f32",
            Precision::F32Math => "f32_math",
        }
    }
}

/// How a step moves populations through memory. Both give the same bits: the collision sees
/// the same inputs in the same order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum StreamPattern {
    /// One array, updated in place with the AA pattern (Bailey et al. 2009): steps alternate
    /// between a neighbour pass (pull from the neighbours, push back into the slots it read)
    /// and a local pass. 2·19 values move per cell and step, with no write-allocate traffic.
    #[default]
    InPlace,
    /// Two arrays: pull from the post-collision array, write the other, swap (3·19 values move
    /// per cell and step with write-allocate, and twice the memory).
    TwoArray,
}

impl StreamPattern {
    /// The name in scenes, summaries and benchmark labels: `in_place` or `two_array`.
    pub fn name(self) -> &'static str {
        match self {
            StreamPattern::InPlace => "in_place",
            StreamPattern::TwoArray => "two_array",
        }
    }
}

/// Lattice size in nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Dims {
    /// Nodes along x, the flow direction (periodic).
    pub nx: usize,
    /// Nodes along y, the velocity-gradient direction (walls or periodic): H = `ny`.
    pub ny: usize,
    /// Nodes along z, the vorticity direction (periodic).
    pub nz: usize,
}

impl Dims {
    /// A lattice of `nx` × `ny` × `nz` nodes.
    pub fn new(nx: usize, ny: usize, nz: usize) -> Self {
        Dims { nx, ny, nz }
    }
    /// Number of nodes, nx·ny·nz.
    pub fn cells(&self) -> usize {
        self.nx * self.ny * self.nz
    }
    /// Cell index of node (x, y, z).
    #[inline(always)]
    pub fn cell(&self, x: usize, y: usize, z: usize) -> usize {
        x + self.nx * (y + self.ny * z)
    }
}

/// What bounds the lattice in y (x and z are always periodic).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Boundary {
    /// Periodic in all three directions.
    Periodic,
    /// Halfway bounce-back walls below row 0 and above row ny − 1, moving with these velocities.
    Walls {
        /// Velocity of the wall below row 0 (lattice units).
        bottom: [Real; 3],
        /// Velocity of the wall above row ny − 1 (lattice units).
        top: [Real; 3],
    },
}

impl Boundary {
    /// Resting walls (Poiseuille).
    pub const RESTING_WALLS: Boundary = Boundary::Walls {
        bottom: [0.0; 3],
        top: [0.0; 3],
    };

    /// Walls moving with ∓kH/2 along x: simple shear of rate `k` over H = `ny` (eq. 3.1).
    pub fn shear(k: Real, ny: usize) -> Boundary {
        let u = 0.5 * k * ny as Real;
        Boundary::Walls {
            bottom: [-u, 0.0, 0.0],
            top: [u, 0.0, 0.0],
        }
    }
}

/// Everything that defines a lattice, validated by [`LatticeParams::validate`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatticeParams {
    /// Lattice size in nodes.
    pub dims: Dims,
    /// Relaxation time of the viscous moments where no viscosity field is set.
    pub tau: Real,
    /// Relaxation rates of the non-viscous moments (default the paper's, [`Rates::PAPER`]).
    pub rates: Rates,
    /// How the body force enters the collision (default Lallemand & Luo, the paper's eqs. 2.2–2.3).
    pub forcing: Forcing,
    /// Walls in y or periodic.
    pub boundary: Boundary,
    /// Population storage (default f64).
    #[serde(default)]
    pub precision: Precision,
    /// Streaming through memory (default in place).
    #[serde(default)]
    pub stream: StreamPattern,
}

impl LatticeParams {
    /// A lattice of `dims` with relaxation time `tau` and `boundary`, the paper's rates and
    /// forcing, f64 populations streamed in place.
    pub fn new(dims: Dims, tau: Real, boundary: Boundary) -> Self {
        LatticeParams {
            dims,
            tau,
            rates: Rates::PAPER,
            forcing: Forcing::LallemandLuo,
            boundary,
            precision: Precision::F64,
            stream: StreamPattern::InPlace,
        }
    }

    /// Refuses invalid input with an error naming the parameter and the bound.
    pub fn validate(&self) -> Result<(), LbmError> {
        for (name, v) in [
            ("nx", self.dims.nx),
            ("ny", self.dims.ny),
            ("nz", self.dims.nz),
        ] {
            if v == 0 {
                return Err(param_err(name, v, "must be positive"));
            }
        }
        if self
            .dims
            .cells()
            .checked_mul(2 * Q * 8)
            .is_none_or(|b| b > (1usize << 40))
        {
            return Err(param_err(
                "nx*ny*nz",
                self.dims.cells(),
                "lattice needs more than 1 TiB",
            ));
        }
        checked_rate("tau", self.tau)?;
        let Rates {
            s_e,
            s_eps,
            s_q,
            s_pi,
            s_m,
            follow,
        } = self.rates;
        // Following rates: Λ > 0 keeps every cell's s_q, s_m inside (0, 2).
        for (name, l) in follow
            .iter()
            .flat_map(|[q, m]| [("lambda_q", *q), ("lambda_m", *m)])
        {
            if !(l.is_finite() && l > 0.0) {
                return Err(param_err(name, l, "the ghost rates' Λ must be positive"));
            }
        }
        for (name, s) in [
            ("s_e", s_e),
            ("s_eps", s_eps),
            ("s_q", s_q),
            ("s_pi", s_pi),
            ("s_m", s_m),
        ] {
            if !(s.is_finite() && s > 0.0 && s < 2.0) {
                return Err(param_err(name, s, "relaxation rate must lie in (0, 2)"));
            }
        }
        if let Boundary::Walls { bottom, top } = self.boundary {
            for (name, u) in [
                ("wall velocity (bottom)", bottom),
                ("wall velocity (top)", top),
            ] {
                let speed = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
                if !speed.is_finite() {
                    return Err(param_err(name, format!("{u:?}"), "must be finite"));
                }
                if speed > MAX_WALL_SPEED {
                    return Err(param_err(
                        name,
                        speed,
                        format!(
                            "exceeds Mach 0.1 of the lattice sound speed ({MAX_WALL_SPEED:.5})"
                        ),
                    ));
                }
                if u[1] != 0.0 {
                    return Err(param_err(name, u[1], "wall-normal velocity must be zero"));
                }
            }
        }
        Ok(())
    }
}
