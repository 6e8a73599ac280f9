//! Lattice storage, its geometry and boundaries. This is the only place that knows how
//! populations are laid out in memory ([`Lattice::idx`]).
//!
//! Layout: structure of arrays, population `i` of cell `c` at `i * stride + c`, cell
//! `c = x + nx (y + ny z)`, with the population stride padded past the cell count (see
//! [`population_stride`]) and the second array offset by half a page, so that the 19 read and
//! 19 write streams of a sweep never fall on the same 4 KiB offset (4K aliasing stalls). The arrays hold **post-collision** populations; one step pulls them
//! from the neighbours (streaming), collides, and writes the next post-collision state to the
//! second array ([`super::sweep`]), so streaming and collision are one pass over memory.
//!
//! Boundaries: x and z are periodic. In y either periodic too, or halfway bounce-back walls
//! behind the first and last rows (at y = −½ and y = ny − ½ in node coordinates) moving with
//! the given velocities (Ladd 1994: f_i = f*_ī + 6 w_i ρ₀ c_i·u_w, ρ₀ = 1). With walls moving at
//! ∓kH/2 (H = ny) this gives the simple shear u = k(y − H/2) of paper eq. 3.1, with the node j at
//! y = j + ½.

use super::d3q19::{self, C, OPP, Q, W};
use super::mrt::{self, Forcing, Rates};
use crate::Real;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Largest wall speed accepted: Mach 0.1 of the lattice sound speed 1/√3.
pub const MAX_WALL_SPEED: Real = 0.1 / 1.732_050_807_568_877_2;
/// Largest relaxation time accepted. The collision is linearly stable for any τ > ½; large τ is
/// stable but inaccurate (the Poiseuille wall slip C grows with τ, measured C = 0.216 at τ = 10), so τ beyond
/// this is refused as a likely unit error.
pub const MAX_TAU: Real = 100.0;
/// Smallest accepted τ − ½: closer to ½ the viscosity is below 3e-6 and a lattice of any size
/// this code runs is under-resolved.
pub const MIN_TAU_EXCESS: Real = 1e-5;

/// Invalid lattice input, naming the parameter and the bound it broke.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LbmError {
    #[error("lattice parameter `{name}` = {value} is invalid: {bound}")]
    Parameter {
        name: &'static str,
        value: String,
        bound: String,
    },
}

fn param_err(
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
pub fn checked_rate(name: &'static str, tau: Real) -> Result<Real, LbmError> {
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

/// Lattice size in nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Dims {
    pub nx: usize,
    pub ny: usize,
    pub nz: usize,
}

impl Dims {
    pub fn new(nx: usize, ny: usize, nz: usize) -> Self {
        Dims { nx, ny, nz }
    }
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
    Walls { bottom: [Real; 3], top: [Real; 3] },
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
    pub dims: Dims,
    /// Relaxation time of the viscous moments where no viscosity field is set.
    pub tau: Real,
    pub rates: Rates,
    pub forcing: Forcing,
    pub boundary: Boundary,
}

impl LatticeParams {
    pub fn new(dims: Dims, tau: Real, boundary: Boundary) -> Self {
        LatticeParams {
            dims,
            tau,
            rates: Rates::PAPER,
            forcing: Forcing::LallemandLuo,
            boundary,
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
        } = self.rates;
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

/// Where a row of cells takes population `i` from: the row `base` (an offset into the
/// population array) read at x − `shift`, plus `corr` (the moving-wall term, else 0).
#[derive(Clone, Copy, Debug)]
pub(crate) struct RowSources {
    pub base: [usize; Q],
    pub shift: [isize; Q],
    pub corr: [Real; Q],
}

/// Where row (y, z) pulls each population from (periodic wrap in y and z, bounce-back at
/// walls), shared by the sweep and by [`Lattice::pre_collision`].
pub(crate) fn row_sources(params: &LatticeParams, y: usize, z: usize) -> RowSources {
    let d = params.dims;
    let stride = population_stride(d);
    let idx = |i: usize, c: usize| i * stride + c;
    let mut rs = RowSources {
        base: [0; Q],
        shift: [0; Q],
        corr: [0.0; Q],
    };
    for i in 0..Q {
        let zs = (z as isize - C[i][2] as isize).rem_euclid(d.nz as isize) as usize;
        let ys = y as isize - C[i][1] as isize;
        let wall = match params.boundary {
            Boundary::Periodic => None,
            Boundary::Walls { bottom, top } => {
                if ys < 0 {
                    Some(bottom)
                } else if ys >= d.ny as isize {
                    Some(top)
                } else {
                    None
                }
            }
        };
        match wall {
            None => {
                let ys = ys.rem_euclid(d.ny as isize) as usize;
                rs.base[i] = idx(i, d.cell(0, ys, zs));
                rs.shift[i] = C[i][0] as isize;
            }
            Some(uw) => {
                // Halfway bounce-back: the population that left this cell towards the wall
                // comes back reversed, with Ladd's momentum term for the moving wall.
                rs.base[i] = idx(OPP[i], d.cell(0, y, z));
                rs.shift[i] = 0;
                let cu =
                    C[i][0] as Real * uw[0] + C[i][1] as Real * uw[1] + C[i][2] as Real * uw[2];
                rs.corr[i] = 6.0 * W[i] * cu;
            }
        }
    }
    rs
}

impl RowSources {
    /// Source offset of population `i` for cell `x` of the row, wrapping periodically in x.
    #[inline(always)]
    pub(crate) fn at(&self, i: usize, x: usize, nx: usize) -> usize {
        let xs = x as isize - self.shift[i];
        let xs = if xs < 0 {
            xs + nx as isize
        } else if xs >= nx as isize {
            xs - nx as isize
        } else {
            xs
        };
        self.base[i] + xs as usize
    }
}

/// Distance between populations in the arrays: the cell count rounded up to 8, plus a row and
/// 72 values, which puts consecutive populations on different 4 KiB offsets (the C reference
/// kernel of `../shared/tools/perf` pads the same way).
pub fn population_stride(d: Dims) -> usize {
    d.cells().div_ceil(8) * 8 + d.nx.div_ceil(8) * 8 + 72
}

/// One population array: `Q * stride` values starting `off` values into the allocation.
struct Pops {
    data: Vec<Real>,
    off: usize,
    len: usize,
}

impl Pops {
    /// `len` values starting `off` values (plus up to 7 to reach a 64-byte boundary: vector
    /// loads of a row then never straddle more lines than needed) into the allocation.
    fn new(len: usize, off: usize) -> Self {
        let data = alloc_array(len + off + 8);
        let mis = (data.as_ptr() as usize % 64) / std::mem::size_of::<Real>();
        let align = (8 - mis) % 8;
        Pops {
            data,
            off: off + align,
            len,
        }
    }
    fn get(&self) -> &[Real] {
        &self.data[self.off..self.off + self.len]
    }
    fn get_mut(&mut self) -> &mut [Real] {
        &mut self.data[self.off..self.off + self.len]
    }
}

/// A lattice: parameters, populations, and the optional per-cell force and viscosity.
pub struct Lattice {
    params: LatticeParams,
    n: usize,
    stride: usize,
    s_nu: Real,
    f: Pops,
    next: Pops,
    force: Option<[Vec<Real>; 3]>,
    /// Per row (y + ny z): may the row's force be non-zero? Rows marked false are swept as
    /// force-free (bitwise the same result when their force is zero, without reading it).
    force_rows: Vec<bool>,
    s_nu_field: Option<Vec<Real>>,
    time: u64,
}

/// Allocates a zeroed array and asks for transparent huge pages on it before first touch
/// (opt-in on these machines, worth ~19 % to a bandwidth-bound kernel).
fn alloc_array(len: usize) -> Vec<Real> {
    let v = vec![0.0; len];
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let start = v.as_ptr() as usize;
        let end = start + len * std::mem::size_of::<Real>();
        let a = start.div_ceil(HUGE) * HUGE;
        if end > a + HUGE {
            // SAFETY: the range lies inside the allocation; madvise only sets a paging hint.
            unsafe {
                libc::madvise(
                    a as *mut libc::c_void,
                    (end - a) / HUGE * HUGE,
                    libc::MADV_HUGEPAGE,
                );
            }
        }
    }
    v
}

impl Lattice {
    /// A lattice at rest with unit density.
    pub fn new(params: LatticeParams) -> Result<Self, LbmError> {
        params.validate()?;
        let n = params.dims.cells();
        let stride = population_stride(params.dims);
        let mut lat = Lattice {
            params,
            n,
            stride,
            s_nu: 1.0 / params.tau,
            f: Pops::new(Q * stride, 0),
            // Half a page plus a cache line away from the first array's 4 KiB offsets.
            next: Pops::new(Q * stride, 264),
            force: None,
            force_rows: vec![true; params.dims.ny * params.dims.nz],
            s_nu_field: None,
            time: 0,
        };
        lat.set_equilibrium(|_, _, _| (1.0, [0.0; 3]));
        Ok(lat)
    }

    pub fn params(&self) -> &LatticeParams {
        &self.params
    }
    pub fn dims(&self) -> Dims {
        self.params.dims
    }
    /// Steps taken.
    pub fn time(&self) -> u64 {
        self.time
    }
    pub fn set_time(&mut self, t: u64) {
        self.time = t;
    }
    /// The uniform viscous rate s_ν = 1/τ.
    pub fn s_nu(&self) -> Real {
        self.s_nu
    }

    /// Offset of population `i` of cell `cell`: the one indexing function.
    #[inline(always)]
    pub fn idx(&self, i: usize, cell: usize) -> usize {
        i * self.stride + cell
    }

    /// Sets every cell's post-collision populations to the equilibrium of `init(x, y, z)`.
    pub fn set_equilibrium(&mut self, init: impl Fn(usize, usize, usize) -> (Real, [Real; 3])) {
        let d = self.params.dims;
        for z in 0..d.nz {
            for y in 0..d.ny {
                for x in 0..d.nx {
                    let (rho, u) = init(x, y, z);
                    let feq = d3q19::equilibrium(rho, u);
                    let c = d.cell(x, y, z);
                    for (i, v) in feq.iter().enumerate() {
                        let k = self.idx(i, c);
                        self.f.get_mut()[k] = *v;
                    }
                }
            }
        }
    }

    /// Turns on the per-cell force field (zero) and returns its components (fx, fy, fz).
    pub fn force_mut(&mut self) -> &mut [Vec<Real>; 3] {
        let n = self.n;
        self.force
            .get_or_insert_with(|| [alloc_array(n), alloc_array(n), alloc_array(n)])
    }
    pub fn force(&self) -> Option<&[Vec<Real>; 3]> {
        self.force.as_ref()
    }
    /// Removes the force field: later steps run the force-free sweep.
    pub fn clear_force(&mut self) {
        self.force = None;
    }
    /// Marks which rows (y, z) may carry a non-zero force; the caller promises the force is
    /// zero on every other row (the immersed boundary knows its box). Default: all rows.
    pub fn set_force_rows(&mut self, active: impl Fn(usize, usize) -> bool) {
        let ny = self.params.dims.ny;
        for (r, a) in self.force_rows.iter_mut().enumerate() {
            *a = active(r % ny, r / ny);
        }
    }
    pub fn force_rows(&self) -> &[bool] {
        &self.force_rows
    }

    /// Turns on the per-cell viscous rate field (filled with the uniform s_ν) and returns it.
    /// Values must lie in (0, 2); [`Lattice::check_rate_field`] verifies that.
    pub fn s_nu_field_mut(&mut self) -> &mut Vec<Real> {
        let (n, s) = (self.n, self.s_nu);
        self.s_nu_field.get_or_insert_with(|| {
            let mut v = alloc_array(n);
            v.iter_mut().for_each(|x| *x = s);
            v
        })
    }
    pub fn s_nu_field(&self) -> Option<&[Real]> {
        self.s_nu_field.as_deref()
    }
    pub fn clear_s_nu_field(&mut self) {
        self.s_nu_field = None;
    }
    /// Refuses a viscosity field with a rate outside the stable range, naming the cell.
    pub fn check_rate_field(&self) -> Result<(), LbmError> {
        if let Some(field) = &self.s_nu_field {
            let lo = 1.0 / MAX_TAU;
            let hi = 1.0 / (0.5 + MIN_TAU_EXCESS);
            if let Some((c, v)) = field
                .iter()
                .enumerate()
                .find(|(_, v)| !(**v >= lo && **v <= hi))
            {
                return Err(param_err(
                    "s_nu field",
                    format!("{v} at cell {c}"),
                    format!("must lie in [{lo}, {hi}]"),
                ));
            }
        }
        Ok(())
    }

    /// Where row (y, z) pulls each population from; see [`row_sources`].
    pub(crate) fn row_sources(&self, y: usize, z: usize) -> RowSources {
        row_sources(&self.params, y, z)
    }

    /// The pre-collision populations of node (x, y, z) at the current time (streamed from the
    /// stored post-collision state).
    pub fn pre_collision(&self, x: usize, y: usize, z: usize) -> [Real; Q] {
        let rs = self.row_sources(y, z);
        let nx = self.params.dims.nx;
        let mut f = [0.0; Q];
        for i in 0..Q {
            f[i] = self.f.get()[rs.at(i, x, nx)] + rs.corr[i];
        }
        f
    }

    /// Density and velocity of node (x, y, z) with the half-force correction u = (j + F/2)/ρ.
    pub fn density_velocity(&self, x: usize, y: usize, z: usize) -> (Real, [Real; 3]) {
        let f = self.pre_collision(x, y, z);
        let (rho, j) = mrt::density_momentum(&f);
        let c = self.params.dims.cell(x, y, z);
        let fc = match &self.force {
            Some(fo) => [fo[0][c], fo[1][c], fo[2][c]],
            None => [0.0; 3],
        };
        let inv = 1.0 / rho;
        (
            rho,
            [
                (j[0] + 0.5 * fc[0]) * inv,
                (j[1] + 0.5 * fc[1]) * inv,
                (j[2] + 0.5 * fc[2]) * inv,
            ],
        )
    }

    /// Velocity u = (j + F/2)/ρ on a box of nodes starting at `origin` (wrapped periodically in
    /// x and z, and in y when the lattice is periodic; rows outside the walls give zero), of
    /// `size` nodes, x fastest, written into `u` (each of length size[0]·size[1]·size[2]).
    /// This is what the immersed boundary reads: only the nodes near the membrane.
    pub fn velocity_box(&self, origin: [i64; 3], size: [usize; 3], u: [&mut [Real]; 3]) {
        let d = self.params.dims;
        let [ux, uy, uz] = u;
        let wrap = |v: i64, n: usize| v.rem_euclid(n as i64) as usize;
        let f = self.f.get();
        let mut o = 0;
        for k in 0..size[2] {
            let z = wrap(origin[2] + k as i64, d.nz);
            for j in 0..size[1] {
                let yy = origin[1] + j as i64;
                let y = match self.params.boundary {
                    Boundary::Periodic => Some(wrap(yy, d.ny)),
                    Boundary::Walls { .. } => (0..d.ny as i64).contains(&yy).then_some(yy as usize),
                };
                let Some(y) = y else {
                    for _ in 0..size[0] {
                        (ux[o], uy[o], uz[o]) = (0.0, 0.0, 0.0);
                        o += 1;
                    }
                    continue;
                };
                let rs = self.row_sources(y, z);
                for i in 0..size[0] {
                    let x = wrap(origin[0] + i as i64, d.nx);
                    let mut g = [0.0; Q];
                    for (q, gq) in g.iter_mut().enumerate() {
                        *gq = f[rs.at(q, x, d.nx)] + rs.corr[q];
                    }
                    let (rho, jm) = mrt::density_momentum(&g);
                    let c = d.cell(x, y, z);
                    let fc = match &self.force {
                        Some(fo) => [fo[0][c], fo[1][c], fo[2][c]],
                        None => [0.0; 3],
                    };
                    let inv = 1.0 / rho;
                    ux[o] = (jm[0] + 0.5 * fc[0]) * inv;
                    uy[o] = (jm[1] + 0.5 * fc[1]) * inv;
                    uz[o] = (jm[2] + 0.5 * fc[2]) * inv;
                    o += 1;
                }
            }
        }
    }

    /// Changes the wall velocities (starting or stopping the shear); validated like
    /// [`LatticeParams::validate`].
    pub fn set_boundary(&mut self, boundary: Boundary) -> Result<(), LbmError> {
        let p = LatticeParams {
            boundary,
            ..self.params
        };
        p.validate()?;
        self.params = p;
        Ok(())
    }

    /// Density and velocity fields (each of length nx·ny·nz, cell order).
    pub fn macroscopic(&self) -> (Vec<Real>, [Vec<Real>; 3]) {
        use rayon::prelude::*;
        let d = self.params.dims;
        let rows: Vec<(Vec<Real>, [Vec<Real>; 3])> = (0..d.ny * d.nz)
            .into_par_iter()
            .map(|r| {
                let (y, z) = (r % d.ny, r / d.ny);
                let mut out = (
                    vec![0.0; d.nx],
                    [vec![0.0; d.nx], vec![0.0; d.nx], vec![0.0; d.nx]],
                );
                for x in 0..d.nx {
                    let (rho, u) = self.density_velocity(x, y, z);
                    out.0[x] = rho;
                    for k in 0..3 {
                        out.1[k][x] = u[k];
                    }
                }
                out
            })
            .collect();
        let mut rho = Vec::with_capacity(d.cells());
        let mut u = [
            Vec::with_capacity(d.cells()),
            Vec::with_capacity(d.cells()),
            Vec::with_capacity(d.cells()),
        ];
        for (r, v) in rows {
            rho.extend_from_slice(&r);
            for k in 0..3 {
                u[k].extend_from_slice(&v[k]);
            }
        }
        (rho, u)
    }

    /// Total mass Σ f over the lattice (streaming permutes populations, so the stored
    /// post-collision sum is the mass of the next pre-collision state).
    pub fn total_mass(&self) -> Real {
        (0..Q)
            .map(|i| {
                self.f.get()[i * self.stride..i * self.stride + self.n]
                    .iter()
                    .sum::<Real>()
            })
            .sum()
    }

    /// Total momentum Σ c_i f_i of the stored post-collision state, which is the pre-collision
    /// momentum of the next step in a periodic box.
    pub fn total_momentum(&self) -> [Real; 3] {
        let mut p = [0.0; 3];
        for i in 0..Q {
            let s: Real = self.f.get()[i * self.stride..i * self.stride + self.n]
                .iter()
                .sum();
            for d in 0..3 {
                p[d] += C[i][d] as Real * s;
            }
        }
        p
    }

    /// The stored populations (post-collision, `idx` layout): for checkpoints and tests.
    pub fn populations(&self) -> &[Real] {
        self.f.get()
    }
    /// Replaces the stored populations (checkpoint restore); the length must match.
    pub fn set_populations(&mut self, f: &[Real]) -> Result<(), LbmError> {
        let dst = self.f.get_mut();
        if f.len() != dst.len() {
            return Err(param_err(
                "populations",
                f.len(),
                format!("expected {} values", dst.len()),
            ));
        }
        dst.copy_from_slice(f);
        Ok(())
    }

    /// One lattice Boltzmann step: stream, collide with the current force and viscosity
    /// fields, swap.
    pub fn step(&mut self) {
        super::sweep::run(self);
        std::mem::swap(&mut self.f, &mut self.next);
        self.time += 1;
    }

    pub(crate) fn sweep_parts(
        &mut self,
    ) -> (
        &LatticeParams,
        &[Real],
        &mut [Real],
        Option<&[Vec<Real>; 3]>,
        Option<&[Real]>,
        Real,
        usize,
        &[bool],
    ) {
        (
            &self.params,
            self.f.get(),
            self.next.get_mut(),
            self.force.as_ref(),
            self.s_nu_field.as_deref(),
            self.s_nu,
            self.stride,
            &self.force_rows,
        )
    }

    /// A plain reference step: one cell at a time with [`Lattice::pre_collision`] and the
    /// scalar kernel. The fast sweep is tested against it.
    pub fn step_reference(&mut self) {
        let d = self.params.dims;
        let mut next = vec![0.0; self.f.get().len()];
        for z in 0..d.nz {
            for y in 0..d.ny {
                for x in 0..d.nx {
                    let c = d.cell(x, y, z);
                    let mut f = self.pre_collision(x, y, z);
                    let force = self
                        .force
                        .as_ref()
                        .map_or([0.0; 3], |fo| [fo[0][c], fo[1][c], fo[2][c]]);
                    let s = self.s_nu_field.as_ref().map_or(self.s_nu, |v| v[c]);
                    mrt::collide_cell(&mut f, force, s, &self.params.rates, self.params.forcing);
                    for i in 0..Q {
                        next[self.idx(i, c)] = f[i];
                    }
                }
            }
        }
        self.f.get_mut().copy_from_slice(&next);
        self.time += 1;
    }
}
