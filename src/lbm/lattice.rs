//! The lattice: parameters, populations, the optional per-cell force and viscosity, and one
//! step. This is the only place that knows how populations are laid out in memory
//! (`Lattice::idx` and, for the in-place pattern, where a step has moved them).
//!
//! Layout: structure of arrays, population `i` of cell `c` at `i * stride + c`, cell
//! `c = x + nx (y + ny z)`, with the population stride padded past the cell count (see
//! `population_stride`), so that the 19 read and 19 write streams of a sweep never fall on
//! the same 4 KiB offset (4K aliasing stalls).
//!
//! The **logical state** is the post-collision populations f*_i(c), in that layout: what
//! [`Lattice::populations`] returns and [`Lattice::set_populations`] takes, whatever the stream
//! pattern and its parity, so checkpoints and fingerprints do not depend on them. With
//! [`StreamPattern::TwoArray`] the first array holds it; a step pulls from it, collides and
//! writes the second array, then swaps. With [`StreamPattern::InPlace`] one array holds it in
//! the natural layout after an even number of steps since the state was set, and in the AA
//! pattern's swapped layout after an odd one (f*_i(c) in slot (ī, c + c_i), or in (i, c) when
//! c + c_i is behind a wall; see [`super::stream_collide`]). Both patterns collide the same
//! inputs into the same outputs: the same bits.
//!
//! Boundaries: x and z are periodic. In y either periodic too, or halfway bounce-back walls
//! behind the first and last rows (at y = −½ and y = ny − ½ in node coordinates) moving with
//! the given velocities (Ladd 1994: f_i = f*_ī + 6 w_i ρ₀ c_i·u_w, ρ₀ = 1). With walls moving at
//! ∓kH/2 (H = ny) this gives the simple shear u = k(y − H/2) of paper eq. 3.1, with the node j at
//! y = j + ½ (`super::rows`).

use super::d3q19::{self, C, OPP, Q, W};
use super::mrt;
use super::params::param_err;
pub(crate) use super::params::{checked_rate, MAX_TAU, MIN_TAU_EXCESS};
pub use super::params::{
    Boundary, Dims, LatticeParams, LbmError, Precision, StreamPattern, MAX_WALL_SPEED,
};
use super::rows::{row_table, RowSources};
pub(crate) use super::storage::population_stride;
use super::storage::{alloc_array, Pops, Storage, Stored};
use super::stream_collide::{self, Inputs, Pass};
use crate::Real;
use std::borrow::Cow;

/// A lattice: parameters, populations, and the optional per-cell force and viscosity.
pub struct Lattice {
    params: LatticeParams,
    n: usize,
    stride: usize,
    s_nu: Real,
    storage: Storage,
    /// In place only: the array holds the swapped layout (an odd number of steps since the
    /// state was last set).
    swapped: bool,
    force: Option<[Vec<Real>; 3]>,
    /// Per row (y + ny z): may the row's force be non-zero? Rows marked false are swept as
    /// force-free (bitwise the same result when their force is zero, without reading it).
    force_rows: Vec<bool>,
    s_nu_field: Option<Vec<Real>>,
    /// Per row: may the row's rate field differ from the uniform s_ν? Rows marked false are
    /// swept with s_ν (bitwise the same when their field holds s_ν, without reading it).
    s_nu_rows: Vec<bool>,
    /// Where each row pulls its populations from ([`row_table`] of `params`).
    rows: Vec<RowSources>,
    time: u64,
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
            storage: Storage::new(
                params.dims,
                params.precision != Precision::F64,
                params.stream == StreamPattern::TwoArray,
            )?,
            swapped: false,
            force: None,
            force_rows: vec![true; params.dims.ny * params.dims.nz],
            s_nu_field: None,
            s_nu_rows: vec![true; params.dims.ny * params.dims.nz],
            rows: row_table(&params),
            time: 0,
        };
        lat.set_equilibrium(|_, _, _| (1.0, [0.0; 3]));
        Ok(lat)
    }

    pub(crate) fn params(&self) -> &LatticeParams {
        &self.params
    }
    /// Lattice size in nodes.
    pub fn dims(&self) -> Dims {
        self.params.dims
    }
    /// Steps taken.
    pub fn time(&self) -> u64 {
        self.time
    }
    pub(crate) fn set_time(&mut self, t: u64) {
        self.time = t;
    }
    /// The uniform viscous rate s_ν = 1/τ.
    pub fn s_nu(&self) -> Real {
        self.s_nu
    }

    /// Offset of population `i` of cell `cell` in the logical layout: the one indexing
    /// function.
    #[inline(always)]
    pub(crate) fn idx(&self, i: usize, cell: usize) -> usize {
        i * self.stride + cell
    }

    /// Sets every cell's post-collision populations to the equilibrium of `init(x, y, z)`.
    pub fn set_equilibrium(&mut self, init: impl Fn(usize, usize, usize) -> (Real, [Real; 3])) {
        fn fill<T: Stored>(
            a: &mut [T],
            d: Dims,
            stride: usize,
            init: impl Fn(usize, usize, usize) -> (Real, [Real; 3]),
        ) {
            for z in 0..d.nz {
                for y in 0..d.ny {
                    for x in 0..d.nx {
                        let (rho, u) = init(x, y, z);
                        let feq = d3q19::equilibrium(rho, u);
                        let c = d.cell(x, y, z);
                        for (i, v) in feq.iter().enumerate() {
                            a[i * stride + c] = T::store(*v, W[i]);
                        }
                    }
                }
            }
        }
        let (d, stride) = (self.params.dims, self.stride);
        match &mut self.storage {
            Storage::F64(a, _) => fill(a.get_mut(), d, stride, init),
            Storage::F32(a, _) => fill(a.get_mut(), d, stride, init),
        }
        self.swapped = false;
    }

    /// Turns on the per-cell force field (zero) and returns its components (fx, fy, fz).
    /// Panics if the allocation is refused: `Lattice::try_force_mut` reports it instead.
    pub fn force_mut(&mut self) -> &mut [Vec<Real>; 3] {
        self.try_force_mut().unwrap_or_else(|e| panic!("{e}"))
    }
    /// [`Lattice::force_mut`], with a refused allocation as an error naming the field.
    pub(crate) fn try_force_mut(&mut self) -> Result<&mut [Vec<Real>; 3], LbmError> {
        if self.force.is_none() {
            let n = self.n;
            let what = "force field (one of its three components)";
            self.force = Some([
                alloc_array(n, what)?,
                alloc_array(n, what)?,
                alloc_array(n, what)?,
            ]);
        }
        Ok(self.force.as_mut().expect("set above"))
    }
    /// The body force p per cell (eq. 2.8; x, y, z components, lattice units), if one is set.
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
        // Row r = y + ny z, walked in that order without a division per row.
        for (z, plane) in self.force_rows.chunks_mut(ny).enumerate() {
            for (y, a) in plane.iter_mut().enumerate() {
                *a = active(y, z);
            }
        }
    }

    /// Turns on the per-cell viscous rate field (filled with the uniform s_ν) and returns it.
    /// Values must lie in (0, 2); [`Lattice::check_rate_field`] verifies that.
    /// Panics if the allocation is refused: `Lattice::try_s_nu_field_mut` reports it.
    pub fn s_nu_field_mut(&mut self) -> &mut Vec<Real> {
        self.try_s_nu_field_mut().unwrap_or_else(|e| panic!("{e}"))
    }
    /// [`Lattice::s_nu_field_mut`], with a refused allocation as an error naming the field.
    pub(crate) fn try_s_nu_field_mut(&mut self) -> Result<&mut Vec<Real>, LbmError> {
        if self.s_nu_field.is_none() {
            let mut v = alloc_array(self.n, "viscosity (relaxation-rate) field")?;
            v.iter_mut().for_each(|x| *x = self.s_nu);
            self.s_nu_field = Some(v);
        }
        Ok(self.s_nu_field.as_mut().expect("set above"))
    }
    /// Marks which rows (y, z) of the rate field may hold a value other than the uniform s_ν;
    /// the caller promises every other row holds exactly s_ν (the viscosity coupling knows its
    /// box). Default: all rows.
    pub fn set_s_nu_rows(&mut self, active: impl Fn(usize, usize) -> bool) {
        let ny = self.params.dims.ny;
        for (z, plane) in self.s_nu_rows.chunks_mut(ny).enumerate() {
            for (y, a) in plane.iter_mut().enumerate() {
                *a = active(y, z);
            }
        }
    }
    /// The per-cell viscous relaxation rate s_ν = 1/τ (eq. 2.10's viscosity as a rate), if a
    /// field is set; otherwise every cell relaxes with the uniform rate of `tau`.
    pub fn s_nu_field(&self) -> Option<&[Real]> {
        self.s_nu_field.as_deref()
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

    /// Where row (y, z) pulls each population from; see [`super::rows::row_sources`].
    pub(crate) fn row_sources(&self, y: usize, z: usize) -> &RowSources {
        &self.rows[y + self.params.dims.ny * z]
    }

    /// Pre-collision populations of cell `cell` (at x in the row of `rs`) from the array `a`
    /// in its current layout.
    #[inline(always)]
    fn pre_in<T: Stored>(&self, a: &[T], rs: &RowSources, x: usize, cell: usize) -> [Real; Q] {
        self.pre_slots(a, rs, x, cell, |v, i| T::load(v, W[i]) + rs.corr[i])
    }

    /// `take(stored value, i)` of each population i of cell `cell` before its collision.
    #[inline(always)]
    fn pre_slots<T: Copy, U>(
        &self,
        a: &[T],
        rs: &RowSources,
        x: usize,
        cell: usize,
        take: impl Fn(T, usize) -> U,
    ) -> [U; Q] {
        let nx = self.params.dims.nx;
        std::array::from_fn(|i| {
            let k = if self.swapped {
                self.idx(OPP[i], cell)
            } else {
                rs.at(i, x, nx)
            };
            take(a[k], i)
        })
    }

    /// The pre-collision populations of node (x, y, z) at the current time (streamed from the
    /// post-collision state).
    pub(crate) fn pre_collision(&self, x: usize, y: usize, z: usize) -> [Real; Q] {
        let rs = self.row_sources(y, z);
        let c = self.params.dims.cell(x, y, z);
        match &self.storage {
            Storage::F64(a, _) => self.pre_in(a.get(), &rs, x, c),
            Storage::F32(a, _) => self.pre_in(a.get(), &rs, x, c),
        }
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
    pub(crate) fn velocity_box(&self, origin: [i64; 3], size: [usize; 3], u: [&mut [Real]; 3]) {
        match &self.storage {
            Storage::F64(a, _) => self.velocity_box_in(a.get(), origin, size, None, u),
            Storage::F32(a, _) => self.velocity_box_in(a.get(), origin, size, None, u),
        }
    }

    /// [`Lattice::velocity_box`] on the nodes of the box where `mask` is set only (the
    /// others get zero): the immersed boundary needs the velocity only in its kernels'
    /// support, a shell around the membrane.
    pub(crate) fn velocity_box_masked(
        &self,
        origin: [i64; 3],
        size: [usize; 3],
        mask: &[bool],
        u: [&mut [Real]; 3],
    ) {
        assert_eq!(mask.len(), size[0] * size[1] * size[2]);
        match &self.storage {
            Storage::F64(a, _) => self.velocity_box_in(a.get(), origin, size, Some(mask), u),
            Storage::F32(a, _) => self.velocity_box_in(a.get(), origin, size, Some(mask), u),
        }
    }

    /// The rows of the box (size[0] nodes each) are independent: each is formed by one task
    /// into its own slots with the same arithmetic, so the result does not depend on the
    /// number of threads.
    fn velocity_box_in<T: Stored>(
        &self,
        f: &[T],
        origin: [i64; 3],
        size: [usize; 3],
        mask: Option<&[bool]>,
        u: [&mut [Real]; 3],
    ) {
        use rayon::prelude::*;
        let d = self.params.dims;
        let [ux, uy, uz] = u;
        let n = size[0] * size[1] * size[2];
        assert!(ux.len() == n && uy.len() == n && uz.len() == n);
        if n == 0 {
            return;
        }
        let wrap = |v: i64, n: usize| v.rem_euclid(n as i64) as usize;
        let x0 = wrap(origin[0], d.nx);
        let row_of = |r: usize, ux: &mut [Real], uy: &mut [Real], uz: &mut [Real]| {
            let (j, k) = (r % size[1], r / size[1]);
            let z = wrap(origin[2] + k as i64, d.nz);
            let yy = origin[1] + j as i64;
            let y = match self.params.boundary {
                Boundary::Periodic => Some(wrap(yy, d.ny)),
                Boundary::Walls { .. } => (0..d.ny as i64).contains(&yy).then_some(yy as usize),
            };
            let Some(y) = y else {
                ux.fill(0.0);
                uy.fill(0.0);
                uz.fill(0.0);
                return;
            };
            let m = mask.map(|m| &m[r * size[0]..(r + 1) * size[0]]);
            let rs = self.row_sources(y, z);
            let row = d.cell(0, y, z);
            // The row wraps by comparison, not division.
            let mut x = x0;
            for i in 0..size[0] {
                if i > 0 {
                    x += 1;
                    if x == d.nx {
                        x = 0;
                    }
                }
                if m.is_some_and(|m| !m[i]) {
                    (ux[i], uy[i], uz[i]) = (0.0, 0.0, 0.0);
                    continue;
                }
                let c = row + x;
                let g = self.pre_in(f, &rs, x, c);
                let (rho, jm) = mrt::density_momentum(&g);
                let fc = match &self.force {
                    Some(fo) => [fo[0][c], fo[1][c], fo[2][c]],
                    None => [0.0; 3],
                };
                let inv = 1.0 / rho;
                ux[i] = (jm[0] + 0.5 * fc[0]) * inv;
                uy[i] = (jm[1] + 0.5 * fc[1]) * inv;
                uz[i] = (jm[2] + 0.5 * fc[2]) * inv;
            }
        };
        ux.par_chunks_mut(size[0])
            .zip(uy.par_chunks_mut(size[0]))
            .zip(uz.par_chunks_mut(size[0]))
            .enumerate()
            .with_min_len(4)
            .for_each(|(r, ((ux, uy), uz))| row_of(r, ux, uy, uz));
    }

    /// Changes the wall velocities (starting or stopping the shear); validated like
    /// [`LatticeParams::validate`].
    pub(crate) fn set_boundary(&mut self, boundary: Boundary) -> Result<(), LbmError> {
        let p = LatticeParams {
            boundary,
            ..self.params
        };
        p.validate()?;
        self.params = p;
        self.rows = row_table(&p);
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
                    for (component, uk) in out.1.iter_mut().zip(u) {
                        component[x] = uk;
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

    /// Total mass Σ f over the lattice (streaming permutes populations, so the post-collision
    /// sum is the mass of the next pre-collision state), summed in the logical order.
    pub fn total_mass(&self) -> Real {
        let f = self.populations();
        (0..Q)
            .map(|i| {
                f[i * self.stride..i * self.stride + self.n]
                    .iter()
                    .sum::<Real>()
            })
            .sum()
    }

    /// Total momentum Σ c_i f_i of the post-collision state, which is the pre-collision
    /// momentum of the next step in a periodic box.
    pub fn total_momentum(&self) -> [Real; 3] {
        let f = self.populations();
        let mut p = [0.0; 3];
        for i in 0..Q {
            let s: Real = f[i * self.stride..i * self.stride + self.n].iter().sum();
            for d in 0..3 {
                p[d] += C[i][d] as Real * s;
            }
        }
        p
    }

    /// The logical state in the `idx` layout through `map(stored value, w_i)`.
    fn export<T: Stored>(&self, a: &[T], map: impl Fn(T, Real) -> Real) -> Vec<Real> {
        let d = self.params.dims;
        let mut out = vec![0.0; Q * self.stride];
        if !self.swapped {
            for (i, &w) in W.iter().enumerate() {
                let r = i * self.stride..i * self.stride + self.n;
                for (o, v) in out[r.clone()].iter_mut().zip(&a[r]) {
                    *o = map(*v, w);
                }
            }
            return out;
        }
        // Swapped layout: f*_i of cell c is where c pulls population ī from.
        for z in 0..d.nz {
            for y in 0..d.ny {
                let rs = self.row_sources(y, z);
                for x in 0..d.nx {
                    let c = d.cell(x, y, z);
                    for i in 0..Q {
                        out[self.idx(i, c)] = map(a[rs.at(OPP[i], x, d.nx)], W[i]);
                    }
                }
            }
        }
        out
    }

    /// The post-collision populations (the logical state, `idx` layout, f64), for checkpoints,
    /// fingerprints and tests. Borrowed when the storage holds exactly that (f64, natural
    /// layout), else assembled.
    pub fn populations(&self) -> Cow<'_, [Real]> {
        match &self.storage {
            Storage::F64(a, _) if !self.swapped => Cow::Borrowed(a.get()),
            Storage::F64(a, _) => Cow::Owned(self.export(a.get(), f64::load)),
            Storage::F32(a, _) => Cow::Owned(self.export(a.get(), f32::load)),
        }
    }

    /// Replaces the post-collision populations (the logical state, `idx` layout); the length
    /// must match. With f32 storage each value is rounded once to its stored deviation.
    pub fn set_populations(&mut self, f: &[Real]) -> Result<(), LbmError> {
        self.set_with(f, f64::store, f32::store)
    }

    /// The populations as stored, in the logical order: for f64 storage the same values as
    /// [`Lattice::populations`], for f32 the stored deviations f − w_i widened to f64 (exact).
    /// [`Lattice::set_stored_populations`] restores them bit for bit: what a checkpoint needs
    /// (f32 populations through f64 f = w_i + δ and back lose the deviations below 2⁻⁵⁴).
    pub(crate) fn stored_populations(&self) -> Cow<'_, [Real]> {
        match &self.storage {
            Storage::F64(..) => self.populations(),
            Storage::F32(a, _) => Cow::Owned(self.export(a.get(), |v, _| f32::raw(v))),
        }
    }

    /// The inverse of [`Lattice::stored_populations`].
    pub(crate) fn set_stored_populations(&mut self, f: &[Real]) -> Result<(), LbmError> {
        self.set_with(f, |v, _| f64::from_raw(v), |v, _| f32::from_raw(v))
    }

    fn set_with(
        &mut self,
        f: &[Real],
        to64: impl Fn(Real, Real) -> f64,
        to32: impl Fn(Real, Real) -> f32,
    ) -> Result<(), LbmError> {
        fn put<T: Stored>(dst: &mut [T], f: &[Real], stride: usize, to: impl Fn(Real, Real) -> T) {
            for (k, (d, v)) in dst.iter_mut().zip(f).enumerate() {
                *d = to(*v, W[(k / stride).min(Q - 1)]);
            }
        }
        let len = Q * self.stride;
        if f.len() != len {
            return Err(param_err(
                "populations",
                f.len(),
                format!("expected {len} values"),
            ));
        }
        match &mut self.storage {
            Storage::F64(a, _) => put(a.get_mut(), f, self.stride, to64),
            Storage::F32(a, _) => put(a.get_mut(), f, self.stride, to32),
        }
        self.swapped = false;
        Ok(())
    }

    /// One lattice Boltzmann step: stream and collide with the current force and viscosity
    /// fields, in place (alternating the neighbour and local passes) or into the second
    /// array (then swapped).
    pub fn step(&mut self) {
        let Lattice {
            params,
            stride,
            s_nu,
            storage,
            swapped,
            force,
            force_rows,
            s_nu_field,
            s_nu_rows,
            rows,
            ..
        } = self;
        let inp = Inputs {
            params,
            rows,
            force: force.as_ref(),
            field: s_nu_field.as_deref(),
            s_nu: *s_nu,
            stride: *stride,
            force_rows,
            field_rows: s_nu_rows,
        };
        fn step_in<K: stream_collide::Passes>(
            inp: &Inputs,
            a: &mut Pops<K::Elem>,
            b: &mut Option<Pops<K::Elem>>,
            swapped: &mut bool,
        ) {
            match b {
                Some(b) => {
                    stream_collide::two_array::<K>(inp, a.get(), b.get_mut());
                    std::mem::swap(a, b);
                }
                None => {
                    let pass = if *swapped {
                        Pass::Local
                    } else {
                        Pass::Neighbour
                    };
                    stream_collide::in_place::<K>(inp, pass, a.get_mut());
                    *swapped = !*swapped;
                }
            }
        }
        use stream_collide::{Narrow, NarrowMath, Wide};
        match storage {
            Storage::F64(a, b) => step_in::<Wide>(&inp, a, b, swapped),
            Storage::F32(a, b) if params.precision == Precision::F32Math => {
                step_in::<NarrowMath>(&inp, a, b, swapped)
            }
            Storage::F32(a, b) => step_in::<Narrow>(&inp, a, b, swapped),
        }
        self.time += 1;
    }

    /// A plain reference step: one cell at a time with `Lattice::pre_collision` and the
    /// scalar kernel, into a fresh logical state. The fast passes are tested against it.
    ///
    /// With `Precision::F32Math` the cell is the stored deviations (plus the walls' terms in
    /// f32) collided in f32 by the same kernel, and the new state is set as stored values.
    pub fn step_reference(&mut self) {
        let d = self.params.dims;
        let math32 = self.params.precision == Precision::F32Math;
        let mut next = vec![0.0; Q * self.stride];
        for z in 0..d.nz {
            for y in 0..d.ny {
                for x in 0..d.nx {
                    let c = d.cell(x, y, z);
                    let force = self
                        .force
                        .as_ref()
                        .map_or([0.0; 3], |fo| [fo[0][c], fo[1][c], fo[2][c]]);
                    let s = self.s_nu_field.as_ref().map_or(self.s_nu, |v| v[c]);
                    let field = self.s_nu_field.is_some();
                    let (rates, forcing) = (&self.params.rates, self.params.forcing);
                    let f: [Real; Q] = if math32 {
                        let mut g = self.pre_collision_deviations(x, y, z);
                        let (force, s) = (force.map(|v| v as f32), s as f32);
                        mrt::collide_cell_in(&mut g, force, s, field, rates, forcing, true);
                        g.map(Real::from)
                    } else {
                        let mut f = self.pre_collision(x, y, z);
                        mrt::collide_cell_in(&mut f, force, s, field, rates, forcing, false);
                        f
                    };
                    for i in 0..Q {
                        next[self.idx(i, c)] = f[i];
                    }
                }
            }
        }
        if math32 {
            self.set_stored_populations(&next)
        } else {
            self.set_populations(&next)
        }
        .expect("the reference state has the lattice's length");
        self.time += 1;
    }

    /// The pre-collision deviations f − w of node (x, y, z) as the f32 kernel sees them: the
    /// stored values plus the walls' terms rounded to f32 (f32 storage only).
    fn pre_collision_deviations(&self, x: usize, y: usize, z: usize) -> [f32; Q] {
        let Storage::F32(a, _) = &self.storage else {
            unreachable!("deviations are stored only in f32")
        };
        let rs = self.row_sources(y, z);
        let c = self.params.dims.cell(x, y, z);
        self.pre_slots(a.get(), rs, x, c, |v, i| v + rs.corr[i] as f32)
    }
}
