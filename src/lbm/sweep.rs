//! The sweep: runs the one-cell kernel [`super::mrt::collide`] over the lattice, fused with
//! pull streaming, in parallel over rows (rayon).
//!
//! Each row (y, z) reads its 19 source rows from the post-collision array and writes its own
//! cells of the next array, so rows are independent and the result is bitwise the same for
//! any number of threads. Inside a row the interior cells go `LANES` at a time through the
//! lane-generic kernel (same arithmetic per lane as the scalar kernel); the two cells next to
//! the periodic x faces take the scalar path with wrap-around. The force field and viscosity
//! field are compile-time options of the sweep, so a run without them does not pay for them.

use super::d3q19::Q;
use super::lanes::{Lane, Lanes};
use super::lattice::{row_sources, Lattice};
use super::mrt::{collide, Forcing, Rates};
use crate::Real;
use rayon::prelude::*;

/// Cells per vector chunk (4 f64 = one AVX2 register; measured faster than 8 here, which
/// spills more of the kernel's ~60 live values).
pub const LANES: usize = 4;

#[derive(Clone, Copy)]
struct OutPtr(*mut Real);
// SAFETY: rows write disjoint cells of the output array.
unsafe impl Send for OutPtr {}
unsafe impl Sync for OutPtr {}

pub(crate) fn run(lat: &mut Lattice) {
    let forcing = lat.params().forcing;
    let (has_f, has_v) = (lat.force().is_some(), lat.s_nu_field().is_some());
    match (has_f, has_v, forcing) {
        (false, false, _) => sweep::<false, false, false>(lat),
        (false, true, _) => sweep::<false, true, false>(lat),
        (true, false, Forcing::LallemandLuo) => sweep::<true, false, false>(lat),
        (true, true, Forcing::LallemandLuo) => sweep::<true, true, false>(lat),
        (true, false, Forcing::Guo) => sweep::<true, false, true>(lat),
        (true, true, Forcing::Guo) => sweep::<true, true, true>(lat),
    }
}

fn sweep<const FORCE: bool, const FIELD: bool, const GUO: bool>(lat: &mut Lattice) {
    let dims = lat.dims();
    let (params, src, dst, force, field, s_nu, n, force_rows) = lat.sweep_parts();
    let rates = params.rates;
    let out = OutPtr(dst.as_mut_ptr());
    let zero = [0.0; 0];
    let (fx, fy, fz): (&[Real], &[Real], &[Real]) = match force {
        Some(f) => (&f[0], &f[1], &f[2]),
        None => (&zero, &zero, &zero),
    };
    let field: &[Real] = field.unwrap_or(&zero);
    let nx = dims.nx;
    let rows = dims.ny * dims.nz;
    let body = |r: usize| {
        let out = out;
        // Rows outside the force's support are swept force-free: the same arithmetic on a zero
        // force, so the same bits, without reading the three force arrays.
        let force_on = FORCE && force_rows[r];
        let rs = &row_sources(params, r % dims.ny, r / dims.ny);
        let row0 = r * nx;
        // SAFETY: row r writes only cells row0..row0+nx of each population, disjoint from
        // every other row; `dst` has Q*n elements and outlives the parallel loop.
        let write = |i: usize, c: usize, v: Real| unsafe { *out.0.add(i * n + c) = v };
        let scalar = |x: usize| {
            let c = row0 + x;
            let mut f = [0.0; Q];
            for i in 0..Q {
                f[i] = src[rs.at(i, x, nx)] + rs.corr[i];
            }
            let force = if force_on {
                [fx[c], fy[c], fz[c]]
            } else {
                [0.0; 3]
            };
            let s = if FIELD { field[c] } else { s_nu };
            collide::<Real, GUO>(&mut f, force, s, &rates);
            for (i, v) in f.iter().enumerate() {
                write(i, c, *v);
            }
        };
        if nx < LANES + 2 {
            (0..nx).for_each(scalar);
            return;
        }
        // Cells 1..nx-1 need no wrap in x: full chunks, then one chunk flush with the end that
        // may overlap the previous one (recomputing a cell from the same inputs writes the same
        // bits). Only the two face cells take the scalar path.
        let ptrs = RowPtrs {
            src: std::array::from_fn(|i| {
                src.as_ptr()
                    .wrapping_offset(rs.base[i] as isize - rs.shift[i])
            }),
            dst: std::array::from_fn(|i| out.0.wrapping_add(i * n + row0)),
            corr: rs.corr,
        };
        let wall = rs.corr.iter().any(|c| *c != 0.0);
        let run = |x: usize| {
            let c = row0 + x;
            match (wall, force_on) {
                (true, true) => {
                    chunk::<FORCE, FIELD, GUO, true>(&ptrs, c, x, fx, fy, fz, field, s_nu, &rates)
                }
                (false, true) => {
                    chunk::<FORCE, FIELD, GUO, false>(&ptrs, c, x, fx, fy, fz, field, s_nu, &rates)
                }
                (true, false) => {
                    chunk::<false, FIELD, GUO, true>(&ptrs, c, x, fx, fy, fz, field, s_nu, &rates)
                }
                (false, false) => {
                    chunk::<false, FIELD, GUO, false>(&ptrs, c, x, fx, fy, fz, field, s_nu, &rates)
                }
            }
        };
        scalar(0);
        let mut x = 1;
        while x + LANES < nx {
            run(x);
            x += LANES;
        }
        if x < nx - 1 {
            run(nx - 1 - LANES);
        }
        scalar(nx - 1);
    };
    // Small lattices run on the calling thread: waking the pool costs more than the work.
    // Either way each row is computed the same, so the result does not depend on it.
    if dims.cells() < PARALLEL_MIN_CELLS {
        (0..rows).for_each(body);
    } else {
        (0..rows).into_par_iter().with_min_len(4).for_each(body);
    }
}

/// Lattices smaller than this are swept on one thread.
pub const PARALLEL_MIN_CELLS: usize = 32 * 1024;

/// Per-row pointers of the vector path: the source of population i for cell x of the row is
/// `src[i] + x`, its destination `dst[i] + x`.
struct RowPtrs {
    src: [*const Real; Q],
    dst: [*mut Real; Q],
    corr: [Real; Q],
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn chunk<const FORCE: bool, const FIELD: bool, const GUO: bool, const WALL: bool>(
    p: &RowPtrs,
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
        // SAFETY: see the bound above.
        let v = unsafe { V::load_ptr(p.src[i].wrapping_add(x)) };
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
    for (i, v) in f.iter().enumerate() {
        // SAFETY: cells c..c+LANES belong to this row only (rows write disjoint cells).
        unsafe { v.store_ptr(p.dst[i].wrapping_add(x)) };
    }
}
