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
//! Inside a row the interior cells go `LANES` at a time through the lane-generic kernel (same
//! arithmetic per lane as the scalar kernel); the two cells next to the periodic x faces take
//! the scalar path with wrap-around. The force field and viscosity field are compile-time
//! options, so a run without them does not pay for them; so is the storage type
//! (`Stored`: f64, or f32 deviations loaded to f64 before the kernel).

use super::d3q19::{OPP, Q, W};
use super::lanes::{Lane, Lanes};
use super::mrt::{collide, Forcing, Rates};
use super::params::LatticeParams;
use super::rows::{row_sources, RowSources};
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
                let nx = dims.nx;
                let rows = dims.ny * dims.nz;
                let body = |r: usize| {
                    let (src, dst) = (src, dst);
                    // Rows outside the force's support are swept force-free: the same arithmetic
                    // on a zero force, so the same bits, without reading the three force arrays.
                    let force_on = FORCE && inp.force_rows[r];
                    // Likewise rows whose rate field holds the uniform s_ν are swept with s_ν.
                    let field_on = FIELD && inp.field_rows[r];
                    let rs = &row_sources(params, r % dims.ny, r / dims.ny);
                    let row0 = r * nx;
                    let read_at = |i: usize, x: usize| match pass {
                        Pass::TwoArray | Pass::Neighbour => rs.at(i, x, nx),
                        Pass::Local => OPP[i] * n + row0 + x,
                    };
                    let write_at = |j: usize, x: usize| match pass {
                        Pass::TwoArray | Pass::Local => j * n + row0 + x,
                        Pass::Neighbour => rs.at(OPP[j], x, nx),
                    };
                    let scalar = |x: usize| {
                        let c = row0 + x;
                        let mut f = [0.0; Q];
                        for i in 0..Q {
                            let k = read_at(i, x);
                            debug_assert!(k < Q * n);
                            // SAFETY: k < Q * stride (row_sources stays inside the arrays) and
                            // the slot belongs to this cell only (module docs).
                            f[i] = T::load(unsafe { *src.0.add(k) }, W[i]) + rs.corr[i];
                        }
                        let force = if force_on {
                            [fx[c], fy[c], fz[c]]
                        } else {
                            [0.0; 3]
                        };
                        let s = if field_on { field[c] } else { s_nu };
                        collide::<Real, GUO>(&mut f, force, s, &rates);
                        for (j, v) in f.iter().enumerate() {
                            let k = write_at(j, x);
                            debug_assert!(k < Q * n);
                            // SAFETY: as for the reads: in bounds, and this cell's slot.
                            unsafe { *dst.0.add(k) = T::store(*v, W[j]) };
                        }
                    };
                    if nx < LANES + 2 {
                        (0..nx).for_each(scalar);
                        return;
                    }
                    // Cells 1..nx-1 need no wrap in x. The source of population i for cell x of
                    // the row is `src[i] + x`, the destination of f*_j is `dst[j] + x`.
                    let ptrs = row_ptrs(pass, rs, src, dst, n, row0);
                    let wall = rs.corr.iter().any(|c| *c != 0.0);
                    let flush = pass == Pass::TwoArray;
                    macro_rules! go {
                        ($force:expr, $field:expr, $wall:expr) => {
                            row_vector::<T, $force, $field, GUO, $wall>(
                                &ptrs, row0, nx, flush, fx, fy, fz, field, s_nu, &rates,
                            )
                        };
                    }
                    let x = match (wall, force_on, field_on) {
                        (true, true, true) => go!(FORCE, FIELD, true),
                        (false, true, true) => go!(FORCE, FIELD, false),
                        (true, false, true) => go!(false, FIELD, true),
                        (false, false, true) => go!(false, FIELD, false),
                        (true, true, false) => go!(FORCE, false, true),
                        (false, true, false) => go!(FORCE, false, false),
                        (true, false, false) => go!(false, false, true),
                        (false, false, false) => go!(false, false, false),
                    };
                    scalar(0);
                    // In place a cell's inputs are gone once it is written: no overlapping
                    // chunk, the cells the vector path left go one at a time.
                    (x..nx - 1).for_each(scalar);
                    scalar(nx - 1);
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

/// Per-row pointers of the vector path: the source of population i for cell x of the row is
/// `src[i] + x`, the destination of f*_j is `dst[j] + x`.
struct RowPtrs<T> {
    src: [*const T; Q],
    dst: [*mut T; Q],
    corr: [Real; Q],
}

#[inline]
fn row_ptrs<T>(
    pass: Pass,
    rs: &RowSources,
    src: Ptr<T>,
    dst: Ptr<T>,
    n: usize,
    row0: usize,
) -> RowPtrs<T> {
    // wrapping_*: the offsets of a row's first cell may lie one before an array's start
    // (x − shift at x = 0); only cells 1..nx-1 are dereferenced.
    let pull: [*mut T; Q] =
        std::array::from_fn(|i| src.0.wrapping_offset(rs.base[i] as isize - rs.shift[i]));
    let (src_p, dst_p): ([*mut T; Q], [*mut T; Q]) = match pass {
        Pass::TwoArray => (
            pull,
            std::array::from_fn(|j| dst.0.wrapping_add(j * n + row0)),
        ),
        Pass::Neighbour => (pull, std::array::from_fn(|j| pull[OPP[j]])),
        Pass::Local => (
            std::array::from_fn(|i| src.0.wrapping_add(OPP[i] * n + row0)),
            std::array::from_fn(|j| dst.0.wrapping_add(j * n + row0)),
        ),
    };
    RowPtrs {
        src: src_p.map(|p| p as *const T),
        dst: dst_p,
        corr: rs.corr,
    }
}

/// The vector path of one row: cells 1, 1 + LANES, … while a whole chunk fits before the
/// last cell; with `flush` (two arrays) one more chunk flush with the end, overlapping the
/// previous one (recomputing a cell from the same inputs writes the same bits: the inputs are
/// in the other array). Returns the first cell it left to the scalar path (`nx - 1` after a
/// flush). Not inlined: one call per row keeps the kernel's loop as tight as inlined, and each
/// variant is compiled once instead of once per match arm of every `sweep` (the library's
/// release build: see the commit that made it so).
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn row_vector<
    T: Stored,
    const FORCE: bool,
    const FIELD: bool,
    const GUO: bool,
    const WALL: bool,
>(
    p: &RowPtrs<T>,
    row0: usize,
    nx: usize,
    flush: bool,
    fx: &[Real],
    fy: &[Real],
    fz: &[Real],
    field: &[Real],
    s_nu: Real,
    rates: &Rates,
) -> usize {
    let run = |x: usize| {
        chunk::<T, FORCE, FIELD, GUO, WALL>(p, row0 + x, x, fx, fy, fz, field, s_nu, rates)
    };
    let mut x = 1;
    while x + LANES < nx {
        run(x);
        x += LANES;
    }
    if flush && x < nx - 1 {
        run(nx - 1 - LANES);
        x = nx - 1;
    }
    x
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn chunk<T: Stored, const FORCE: bool, const FIELD: bool, const GUO: bool, const WALL: bool>(
    p: &RowPtrs<T>,
    c: usize,
    x: usize,
    fx: &[Real],
    fy: &[Real],
    fz: &[Real],
    field: &[Real],
    s_nu: Real,
    rates: &Rates,
) {
    type V = Lanes<LANES>;
    // Bounds: the caller keeps 1 <= x and x + LANES < nx, so every shifted read x - shift of
    // the row's source rows lies in [0, nx), and c..c+LANES are cells of this row.
    debug_assert!(x >= 1);
    let mut f = [V::splat(0.0); Q];
    for i in 0..Q {
        // SAFETY: see the bound above; the LANES slots belong to cells c..c+LANES only.
        let v = unsafe { T::load_lanes(p.src[i].wrapping_add(x), W[i]) };
        f[i] = if WALL { v + V::splat(p.corr[i]) } else { v };
    }
    // SAFETY: force and viscosity fields have one value per cell and c + LANES <= cells.
    let force = if FORCE {
        unsafe {
            [
                V::load_ptr(fx.as_ptr().add(c)),
                V::load_ptr(fy.as_ptr().add(c)),
                V::load_ptr(fz.as_ptr().add(c)),
            ]
        }
    } else {
        [V::splat(0.0); 3]
    };
    let s = if FIELD {
        unsafe { V::load_ptr(field.as_ptr().add(c)) }
    } else {
        V::splat(s_nu)
    };
    collide::<V, GUO>(&mut f, force, s, rates);
    for (j, v) in f.iter().enumerate() {
        // SAFETY: the LANES destination slots belong to cells c..c+LANES of this row only.
        unsafe { T::store_lanes(*v, p.dst[j].wrapping_add(x), W[j]) };
    }
}
