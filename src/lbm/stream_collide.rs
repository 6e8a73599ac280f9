//! The stream-collide passes: run the one-cell kernel `super::mrt::collide` over the
//! lattice, fused with streaming, in parallel over rows (rayon).
//!
//! Three passes, one loop (`sweep`); they differ only in where a cell reads population i
//! and where it writes its post-collision f*_j (slot (i, c) is population i of cell c;
//! `src(i, c)` is where `row_sources` says c pulls population i from: the neighbour c − c_i,
//! or (i reversed, c) behind a wall):
//!
//! | pass | reads f_i of cell c | writes f*_j of cell c |
//! |---|---|---|
//! | `Pass::TwoArray` | `src(i, c)` in the first array | (j, c) in the second |
//! | `Pass::Neighbour` (in place, natural layout) | `src(i, c)` | `src(j̄, c)` |
//! | `Pass::Local` (in place, after a neighbour pass) | (ī, c) | (j, c) |
//!
//! In the neighbour pass cell c writes exactly the 19 slots it read (f*_j goes where f_j̄
//! came from), so the pass is in place and every slot belongs to one cell: rows are
//! independent and the result is bitwise the same for any number of threads. After it, f*_j
//! of cell c sits in slot (j̄, c + c_j), or in (j, c) when c + c_j is behind a wall, which is
//! where the local pass finds the pre-collision f_i = f*_i(c − c_i) of its cell: slot (ī, c).
//! This is the AA pattern of Bailey et al. (2009), with the walls' slots placed so that
//! both passes keep "one cell, its own slots".
//!
//! Inside a row the cells go `LANES` at a time through the lane-generic kernel (same
//! arithmetic per lane as the scalar kernel), the first and last chunk loading and storing
//! their wrapping slots (the periodic x faces) one lane at a time; rows shorter than two
//! chunks go one cell at a time through the scalar kernel. The force field and viscosity field are
//! compile-time options, so a run without them does not pay for them; so is the storage type
//! (`Stored`: f64, or f32 deviations loaded to f64 before the kernel).

use super::d3q19::{OPP, Q, W};
use super::lanes::{Lane, Lanes};
use super::mrt::{collide, ghost_rates, Forcing, Rates};
use super::params::LatticeParams;
use super::rows::RowSources;
use super::storage::{Stored, LANES};
use crate::Real;
use rayon::prelude::*;

/// Lattices smaller than this are swept on one thread.
pub const PARALLEL_MIN_CELLS: usize = 32 * 1024;

/// Which of the three passes (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Pass {
    TwoArray,
    Neighbour,
    Local,
}

/// What a pass reads besides the populations.
pub(crate) struct Inputs<'a> {
    pub(crate) params: &'a LatticeParams,
    /// Where each row pulls its populations from (`rows::row_table` of `params`).
    pub(crate) rows: &'a [RowSources],
    pub force: Option<&'a [Vec<Real>; 3]>,
    pub field: Option<&'a [Real]>,
    pub s_nu: Real,
    pub(crate) stride: usize,
    pub(crate) force_rows: &'a [bool],
    /// Rows whose rate field may differ from `s_nu` (the others are swept with `s_nu`).
    pub(crate) field_rows: &'a [bool],
}

#[derive(Clone, Copy)]
pub(crate) struct Ptr<T>(*mut T);
// SAFETY: the passes touch each slot from one cell only (module docs), so threads working on
// different rows never access the same element.
unsafe impl<T> Send for Ptr<T> {}
unsafe impl<T> Sync for Ptr<T> {}

/// Two-array pass: reads `src`, writes `dst` (each `Q * stride` values).
pub(crate) fn two_array<T: Passes>(inp: &Inputs, src: &[T], dst: &mut [T]) {
    let len = Q * inp.stride;
    assert!(src.len() == len && dst.len() == len);
    T::dispatch(
        inp,
        Pass::TwoArray,
        Ptr(src.as_ptr() as *mut T),
        Ptr(dst.as_mut_ptr()),
    );
}

/// In-place pass (`Neighbour` or `Local`) on `a` (`Q * stride` values).
pub(crate) fn in_place<T: Passes>(inp: &Inputs, pass: Pass, a: &mut [T]) {
    assert!(a.len() == Q * inp.stride && pass != Pass::TwoArray);
    let p = Ptr(a.as_mut_ptr());
    T::dispatch(inp, pass, p, p);
}

/// The passes of one storage type. Each type's are compiled in a module of their own
/// (`storage_passes!` below): codegen units follow modules, so LLVM optimises the f64 and
/// the f32 kernels in two units side by side instead of one after the other. In one unit
/// (the MRT kernel inlined into every match arm of every `sweep` instance) they were about
/// 96 s of the library's 146 s release build on this machine, on one core.
pub(crate) trait Passes: Stored {
    /// Runs `pass` with the kernel variant the inputs need.
    fn dispatch(inp: &Inputs, pass: Pass, src: Ptr<Self>, dst: Ptr<Self>);
}

/// `Passes` for storage type `$t` in module `$m`: the dispatch and the sweep, the same
/// source for both types (only the module differs).
macro_rules! storage_passes {
    ($m:ident, $t:ty) => {
        mod $m {
            use super::*;

            impl Passes for $t {
                fn dispatch(inp: &Inputs, pass: Pass, src: Ptr<$t>, dst: Ptr<$t>) {
                    let forcing = inp.params.forcing;
                    match (inp.force.is_some(), inp.field.is_some(), forcing) {
                        (false, false, _) => sweep::<false, false, false>(inp, pass, src, dst),
                        (false, true, _) => sweep::<false, true, false>(inp, pass, src, dst),
                        (true, false, Forcing::LallemandLuo) => {
                            sweep::<true, false, false>(inp, pass, src, dst)
                        }
                        (true, true, Forcing::LallemandLuo) => {
                            sweep::<true, true, false>(inp, pass, src, dst)
                        }
                        (true, false, Forcing::Guo) => {
                            sweep::<true, false, true>(inp, pass, src, dst)
                        }
                        (true, true, Forcing::Guo) => {
                            sweep::<true, true, true>(inp, pass, src, dst)
                        }
                    }
                }
            }

            fn sweep<const FORCE: bool, const FIELD: bool, const GUO: bool>(
                inp: &Inputs,
                pass: Pass,
                src: Ptr<$t>,
                dst: Ptr<$t>,
            ) {
                type T = $t;
                let params = inp.params;
                let dims = params.dims;
                let (n, s_nu, rates) = (inp.stride, inp.s_nu, params.rates);
                let zero = [0.0; 0];
                let (fx, fy, fz): (&[Real], &[Real], &[Real]) = match inp.force {
                    Some(f) => (&f[0], &f[1], &f[2]),
                    None => (&zero, &zero, &zero),
                };
                let field: &[Real] = inp.field.unwrap_or(&zero);
                let k = Fields {
                    fx,
                    fy,
                    fz,
                    field,
                    s_nu,
                    rates: &rates,
                };
                let nx = dims.nx;
                let rows = dims.ny * dims.nz;
                let body = |r: usize| {
                    let (src, dst) = (src, dst);
                    // Rows outside the force's support are swept force-free: the same arithmetic
                    // on a zero force, so the same bits, without reading the three force arrays.
                    let force_on = FORCE && inp.force_rows[r];
                    // Likewise rows whose rate field holds the uniform s_ν are swept with s_ν.
                    let field_on = FIELD && inp.field_rows[r];
                    let rs = &inp.rows[r];
                    let row0 = r * nx;
                    let read_at = |i: usize, x: usize| match pass {
                        Pass::TwoArray | Pass::Neighbour => rs.at(i, x, nx),
                        Pass::Local => OPP[i] * n + row0 + x,
                    };
                    let write_at = |j: usize, x: usize| match pass {
                        Pass::TwoArray | Pass::Local => j * n + row0 + x,
                        Pass::Neighbour => rs.at(OPP[j], x, nx),
                    };
                    // Rows shorter than 2 LANES go one cell at a time through the scalar
                    // kernel (a 4-lane gather there made the 1-cell-wide rows of the layered
                    // Couette case 3 times slower). Each lane of the vector kernel does the
                    // scalar kernel's arithmetic, so a cell's bits do not depend on the path.
                    if nx < 2 * LANES {
                        for x in 0..nx {
                            let c = row0 + x;
                            let read = std::array::from_fn(|i| read_at(i, x));
                            let write = std::array::from_fn(|j| write_at(j, x));
                            let force = if force_on {
                                [fx[c], fy[c], fz[c]]
                            } else {
                                [0.0; 3]
                            };
                            let s = if field_on { field[c] } else { s_nu };
                            scalar_cell::<T, GUO>(
                                src, dst, &read, &write, &rs.corr, force, s, field_on, &rates,
                            );
                        }
                        return;
                    }
                    let ptrs = row_ptrs(pass, rs, src, dst, n, row0, nx);
                    let wall = rs.wall;
                    let flush = pass == Pass::TwoArray;
                    macro_rules! go {
                        ($force:expr, $field:expr, $wall:expr) => {
                            row_vector::<T, $force, $field, GUO, $wall>(&ptrs, &k, row0, flush)
                        };
                    }
                    match (wall, force_on, field_on) {
                        (true, true, true) => go!(FORCE, FIELD, true),
                        (false, true, true) => go!(FORCE, FIELD, false),
                        (true, false, true) => go!(false, FIELD, true),
                        (false, false, true) => go!(false, FIELD, false),
                        (true, true, false) => go!(FORCE, false, true),
                        (false, true, false) => go!(FORCE, false, false),
                        (true, false, false) => go!(false, false, true),
                        (false, false, false) => go!(false, false, false),
                    }
                };
                // Small lattices run on the calling thread: waking the pool costs more than the
                // work. Either way each row is computed the same, so the result does not depend
                // on it.
                if dims.cells() < PARALLEL_MIN_CELLS {
                    (0..rows).for_each(body);
                } else {
                    (0..rows).into_par_iter().with_min_len(4).for_each(body);
                }
            }
        }
    };
}
storage_passes!(wide, f64);
storage_passes!(narrow, f32);

/// The scalar kernel on one cell: population i from slot `read[i]`, f*_j to `write[j]`. Not
/// inlined and generic over the storage and the forcing only (the force and the rate come in
/// as values), so it adds 4 copies of the kernel to the build, not one per sweep variant.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn scalar_cell<T: Stored, const GUO: bool>(
    src: Ptr<T>,
    dst: Ptr<T>,
    read: &[usize; Q],
    write: &[usize; Q],
    corr: &[Real; Q],
    force: [Real; 3],
    s: Real,
    field: bool,
    rates: &Rates,
) {
    let mut f: [Real; Q] = std::array::from_fn(|i| {
        // SAFETY: the caller's slots are in bounds (row_sources stays inside the arrays) and
        // belong to this cell only (module docs).
        T::load(unsafe { *src.0.add(read[i]) }, W[i]) + corr[i]
    });
    collide::<Real, GUO>(&mut f, force, s, ghost_rates(rates, s, field), rates);
    for (j, v) in f.iter().enumerate() {
        // SAFETY: as for the reads: in bounds, and this cell's slot.
        unsafe { *dst.0.add(write[j]) = T::store(*v, W[j]) };
    }
}

/// What every chunk of a sweep reads besides the populations: the force and rate fields
/// (empty when the variant does not read them), the uniform rate and the MRT rates.
struct Fields<'a> {
    fx: &'a [Real],
    fy: &'a [Real],
    fz: &'a [Real],
    field: &'a [Real],
    s_nu: Real,
    rates: &'a Rates,
}

/// Per-row pointers of the vector path: the source of population i for cell x of the row is
/// `src[i] + x`, the destination of f*_j is `dst[j] + x`, except where that runs off the
/// row's ends: a population with `src_shift(i) = 1` reads cell x − 1, which for cell 0 is
/// cell nx − 1 (`src[i] + nx`), one with `src_shift(i) = -1` reads cell x + 1, for cell nx − 1
/// cell 0 (`src[i] + x − nx`); likewise the writes with `dst_shift`.
struct RowPtrs<'a, T> {
    src: [*const T; Q],
    dst: [*mut T; Q],
    rs: &'a RowSources,
    pass: Pass,
    nx: usize,
}

impl<T> RowPtrs<'_, T> {
    /// How far population i's source slot lies behind its cell in x (`src` above).
    #[inline(always)]
    fn src_shift(&self, i: usize) -> isize {
        match self.pass {
            Pass::TwoArray | Pass::Neighbour => self.rs.shift[i],
            Pass::Local => 0,
        }
    }
    /// Likewise for the destination of f*_j.
    #[inline(always)]
    fn dst_shift(&self, j: usize) -> isize {
        match self.pass {
            Pass::Neighbour => self.rs.shift[OPP[j]],
            Pass::TwoArray | Pass::Local => 0,
        }
    }
}

#[inline]
fn row_ptrs<T>(
    pass: Pass,
    rs: &RowSources,
    src: Ptr<T>,
    dst: Ptr<T>,
    n: usize,
    row0: usize,
    nx: usize,
) -> RowPtrs<'_, T> {
    // wrapping_*: the offsets of a row's first cell may lie one before an array's start
    // (x − shift at x = 0); the edge chunks dereference the wrapped slot instead.
    let pull: [*mut T; Q] =
        std::array::from_fn(|i| src.0.wrapping_offset(rs.base[i] as isize - rs.shift[i]));
    let own =
        |p: Ptr<T>| -> [*mut T; Q] { std::array::from_fn(|j| p.0.wrapping_add(j * n + row0)) };
    let (src_p, dst_p) = match pass {
        Pass::TwoArray => (pull, own(dst)),
        Pass::Neighbour => (pull, std::array::from_fn(|j| pull[OPP[j]])),
        Pass::Local => (
            std::array::from_fn(|i| src.0.wrapping_add(OPP[i] * n + row0)),
            own(dst),
        ),
    };
    RowPtrs {
        src: src_p.map(|p| p as *const T),
        dst: dst_p,
        rs,
        pass,
        nx,
    }
}

/// Which end of the row a chunk touches: its cells' neighbours in x wrap around there.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Edge {
    /// Cells x..x+LANES, none at an end.
    Inner,
    /// Cells 0..LANES: lane 0's neighbour x − 1 is cell nx − 1.
    First,
    /// Cells nx − LANES..nx: the last lane's neighbour x + 1 is cell 0.
    Last,
}

impl Edge {
    /// For a chunk of `width` lanes: the lane whose slot for a population of this shift
    /// wraps, and by how much.
    #[inline(always)]
    fn wraps(self, shift: isize, nx: usize, width: usize) -> Option<(usize, isize)> {
        match self {
            Edge::First if shift == 1 => Some((0, nx as isize)),
            Edge::Last if shift == -1 => Some((width - 1, -(nx as isize))),
            _ => None,
        }
    }
}

/// The vector path of one row of `nx >= 2 LANES` cells: cells 0, LANES, 2 LANES, … while a
/// whole chunk fits before the last cell, then the rest of the row (1 to LANES cells). With
/// `flush` (two arrays) the rest is one whole chunk flush with the end, overlapping the one
/// before (recomputing a cell from the same inputs writes the same bits: the inputs are in
/// the other array); in place it is a chunk of as many lanes as cells left, loaded and stored
/// one lane at a time (an overlapping chunk there would load the slots the chunk before had
/// just stored at another offset, which stalls store forwarding: 12 % slower at a = 5). The
/// two end chunks load and store their wrapping slots one lane at a time. Not inlined: one
/// call per row keeps the kernel's loop as tight as inlined, and each variant is compiled
/// once instead of once per match arm of every `sweep` (the library's release build: see the
/// commit that made it so).
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn row_vector<
    T: Stored,
    const FORCE: bool,
    const FIELD: bool,
    const GUO: bool,
    const WALL: bool,
>(
    p: &RowPtrs<'_, T>,
    k: &Fields,
    row0: usize,
    flush: bool,
) {
    let nx = p.nx;
    debug_assert!(nx >= 2 * LANES);
    // Inner chunks inline, the two at the ends out of line (`edge_chunk`).
    let run = |x: usize, width: usize, edge: Edge| match edge {
        Edge::Inner => chunk::<T, FORCE, FIELD, GUO, WALL>(p, k, row0 + x, x, width, edge),
        _ => edge_chunk::<T, FORCE, FIELD, GUO, WALL>(p, k, row0 + x, x, width, edge),
    };
    run(0, LANES, Edge::First);
    let mut x = LANES;
    while x + LANES < nx {
        run(x, LANES, Edge::Inner);
        x += LANES;
    }
    if flush {
        run(nx - LANES, LANES, Edge::Last);
    } else {
        run(x, nx - x, Edge::Last);
    }
}

/// [`chunk`] at a row's end, out of line: one more copy of the kernel per variant instead of
/// one per call site (with the end chunks inlined the library's release build had used over
/// 310 s of CPU, unfinished, against 156 s).
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn edge_chunk<
    T: Stored,
    const FORCE: bool,
    const FIELD: bool,
    const GUO: bool,
    const WALL: bool,
>(
    p: &RowPtrs<'_, T>,
    k: &Fields,
    c: usize,
    x: usize,
    width: usize,
    edge: Edge,
) {
    chunk::<T, FORCE, FIELD, GUO, WALL>(p, k, c, x, width, edge)
}

#[inline(always)]
fn chunk<T: Stored, const FORCE: bool, const FIELD: bool, const GUO: bool, const WALL: bool>(
    p: &RowPtrs<'_, T>,
    k: &Fields,
    c: usize,
    x: usize,
    width: usize,
    edge: Edge,
) {
    type V = Lanes<LANES>;
    // Bounds: the caller keeps x + LANES <= nx (x + width = nx for a narrower chunk); a slot
    // before the row's start (x − shift at x = 0) or past its end (at x = nx) is wrapped by
    // `edge`, so every slot read lies in the row's source rows, and c..c+LANES are cells of
    // this row. Lanes past `width` repeat lane 0 and are not stored.
    let nx = p.nx;
    let mut f = [V::splat(0.0); Q];
    for (i, fi) in f.iter_mut().enumerate() {
        let q = p.src[i].wrapping_add(x);
        let v = match edge.wraps(p.src_shift(i), nx, width) {
            // SAFETY: see the bound above; the LANES slots belong to cells c..c+LANES only.
            None if width == LANES => unsafe { T::load_lanes(q, W[i]) },
            wrap => Lanes(std::array::from_fn(|l| {
                let l = if l < width { l } else { 0 };
                // SAFETY: as above, one lane at a time (wrapped at the row's ends).
                T::load(unsafe { *lane_ptr(q, l, wrap) }, W[i])
            })),
        };
        *fi = if WALL { v + V::splat(p.rs.corr[i]) } else { v };
    }
    // Force and viscosity at the chunk's cells (lanes past `width` repeat lane 0: a narrow
    // chunk may end the lattice's last row).
    let cells = |a: &[Real]| {
        if width == LANES {
            // SAFETY: the fields have one value per cell and c + LANES <= cells.
            unsafe { V::load_ptr(a.as_ptr().add(c)) }
        } else {
            Lanes(std::array::from_fn(|l| {
                a[c + if l < width { l } else { 0 }]
            }))
        }
    };
    let force = if FORCE {
        [cells(k.fx), cells(k.fy), cells(k.fz)]
    } else {
        [V::splat(0.0); 3]
    };
    let s = if FIELD {
        cells(k.field)
    } else {
        V::splat(k.s_nu)
    };
    collide::<V, GUO>(&mut f, force, s, ghost_rates(k.rates, s, FIELD), k.rates);
    for (j, v) in f.iter().enumerate() {
        let q = p.dst[j].wrapping_add(x);
        let wrap = edge.wraps(p.dst_shift(j), nx, width);
        if width == LANES && wrap.is_none() {
            // SAFETY: the LANES destination slots belong to cells c..c+LANES of this row only.
            unsafe { T::store_lanes(*v, q, W[j]) };
        } else {
            for l in 0..width {
                // SAFETY: as above, for the lanes stored (wrapped as for the reads).
                unsafe { *lane_ptr(q, l, wrap) = T::store(v.0[l], W[j]) };
            }
        }
    }
}

/// The slot of lane `l` of a chunk whose lane 0 is at `q`, wrapped at the row's end when
/// `wrap` ([`Edge::wraps`]) names this lane.
#[inline(always)]
fn lane_ptr<P: Copy>(q: *const P, l: usize, wrap: Option<(usize, isize)>) -> *mut P {
    let q = q.wrapping_add(l);
    match wrap {
        Some((lw, off)) if l == lw => q.wrapping_offset(off),
        _ => q,
    }
    .cast_mut()
}
