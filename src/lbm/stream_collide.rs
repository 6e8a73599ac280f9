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
//! Inside a row the cells go `WIDTH` at a time through the lane-generic kernel (same
//! arithmetic per lane as the scalar kernel), the first and last chunk loading and storing
//! their wrapping slots (the periodic x faces) one lane at a time; rows shorter than two
//! chunks go one cell at a time through the scalar kernel. The force field and viscosity field are
//! compile-time options, so a run without them does not pay for them; so is the [`Kernel`]: f64
//! populations, f32 deviations loaded to f64 before the kernel, or f32 deviations collided in
//! f32 (`Precision::F32Math`).

use super::d3q19::{OPP, Q, W};
use super::lanes::{Chunk, Lane, Lanes, Lanes32};
use super::mrt::{collide, ghost_rates, Forcing, Rates};
use super::params::LatticeParams;
use super::rows::RowSources;
use super::storage::Stored;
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

/// Two-array pass with kernel `K`: reads `src`, writes `dst` (each `Q * stride` values).
pub(crate) fn two_array<K: Passes>(inp: &Inputs, src: &[K::Elem], dst: &mut [K::Elem]) {
    let len = Q * inp.stride;
    assert!(src.len() == len && dst.len() == len);
    K::dispatch(
        inp,
        Pass::TwoArray,
        Ptr(src.as_ptr() as *mut K::Elem),
        Ptr(dst.as_mut_ptr()),
    );
}

/// In-place pass (`Neighbour` or `Local`) with kernel `K` on `a` (`Q * stride` values).
pub(crate) fn in_place<K: Passes>(inp: &Inputs, pass: Pass, a: &mut [K::Elem]) {
    assert!(a.len() == Q * inp.stride && pass != Pass::TwoArray);
    let p = Ptr(a.as_mut_ptr());
    K::dispatch(inp, pass, p, p);
}

/// The arithmetic of a sweep: the stored element, the type the collision computes in (one
/// cell `S`, `WIDTH` cells `V`), and how a stored value becomes the kernel's and back.
pub(crate) trait Kernel: 'static {
    type Elem: Stored;
    type S: Lane;
    type V: Chunk<Self::S>;
    /// Cells per vector chunk.
    const WIDTH: usize;
    /// The kernel collides the deviations g = f − w themselves (`mrt::collide` with `dev`:
    /// ρ = 1 + Σg), never forming f.
    const DEV: bool;
    /// The kernel's value of a stored population of weight `w`.
    fn load(v: Self::Elem, w: Real) -> Self::S;
    /// The stored value of the kernel's `f`.
    fn store(f: Self::S, w: Real) -> Self::Elem;
    /// [`Kernel::load`] of `WIDTH` consecutive values.
    ///
    /// # Safety
    /// `p..p+WIDTH` must be readable.
    unsafe fn load_v(p: *const Self::Elem, w: Real) -> Self::V;
    /// [`Kernel::store`] of `WIDTH` consecutive values.
    ///
    /// # Safety
    /// `p..p+WIDTH` must be writable and not accessed by anyone else meanwhile.
    unsafe fn store_v(v: Self::V, p: *mut Self::Elem, w: Real);
}

/// f64 populations, f64 arithmetic, 4 cells a chunk (one AVX2 register; measured faster than
/// 8 here, which spills more of the kernel's ~60 live values).
pub(crate) struct Wide;
/// f32 deviations f − w in memory, f64 arithmetic (`Precision::F32`), 4 cells a chunk.
pub(crate) struct Narrow;
/// f32 deviations in memory and f32 arithmetic on them (`Precision::F32Math`): 8 cells a
/// chunk, one AVX2 register as the f64 kernel's 4.
pub(crate) struct NarrowMath;

impl Kernel for Wide {
    type Elem = f64;
    type S = Real;
    type V = Lanes<4>;
    const WIDTH: usize = 4;
    const DEV: bool = false;
    #[inline(always)]
    fn load(v: f64, _: Real) -> Real {
        v
    }
    #[inline(always)]
    fn store(f: Real, _: Real) -> f64 {
        f
    }
    #[inline(always)]
    unsafe fn load_v(p: *const f64, _: Real) -> Lanes<4> {
        // SAFETY: forwarded from the caller.
        unsafe { Lanes::load_ptr(p) }
    }
    #[inline(always)]
    unsafe fn store_v(v: Lanes<4>, p: *mut f64, _: Real) {
        // SAFETY: forwarded from the caller.
        unsafe { v.store_ptr(p) }
    }
}

impl Kernel for Narrow {
    type Elem = f32;
    type S = Real;
    type V = Lanes<4>;
    const WIDTH: usize = 4;
    const DEV: bool = false;
    #[inline(always)]
    fn load(v: f32, w: Real) -> Real {
        f32::load(v, w)
    }
    #[inline(always)]
    fn store(f: Real, w: Real) -> f32 {
        f32::store(f, w)
    }
    #[inline(always)]
    unsafe fn load_v(p: *const f32, w: Real) -> Lanes<4> {
        // SAFETY: forwarded from the caller.
        let a = unsafe { std::ptr::read_unaligned(p as *const [f32; 4]) };
        Lanes(std::array::from_fn(|k| f32::load(a[k], w)))
    }
    #[inline(always)]
    unsafe fn store_v(v: Lanes<4>, p: *mut f32, w: Real) {
        let a: [f32; 4] = std::array::from_fn(|k| f32::store(v.0[k], w));
        // SAFETY: forwarded from the caller.
        unsafe { std::ptr::write_unaligned(p as *mut [f32; 4], a) }
    }
}

impl Kernel for NarrowMath {
    type Elem = f32;
    type S = f32;
    type V = Lanes32<8>;
    const WIDTH: usize = 8;
    const DEV: bool = true;
    #[inline(always)]
    fn load(v: f32, _: Real) -> f32 {
        v
    }
    #[inline(always)]
    fn store(g: f32, _: Real) -> f32 {
        g
    }
    #[inline(always)]
    unsafe fn load_v(p: *const f32, _: Real) -> Lanes32<8> {
        // SAFETY: forwarded from the caller.
        unsafe { Lanes32::load_ptr(p) }
    }
    #[inline(always)]
    unsafe fn store_v(v: Lanes32<8>, p: *mut f32, _: Real) {
        // SAFETY: forwarded from the caller.
        unsafe { v.store_ptr(p) }
    }
}

/// The passes of one [`Kernel`]. Each kernel's are compiled in a module of their own
/// (`kernel_passes!` below): codegen units follow modules, so LLVM optimises the kernels in
/// units side by side instead of one after the other. In one unit (the MRT kernel inlined
/// into every match arm of every `sweep` instance) the f64 and f32 kernels were about 96 s of
/// the library's 146 s release build on this machine, on one core.
pub(crate) trait Passes: Kernel {
    /// Runs `pass` with the kernel variant the inputs need.
    fn dispatch(inp: &Inputs, pass: Pass, src: Ptr<Self::Elem>, dst: Ptr<Self::Elem>);
}

/// `Passes` for kernel `$t` in module `$m`: the dispatch and the sweep, the same source for
/// every kernel (only the module differs).
macro_rules! kernel_passes {
    ($m:ident, $t:ty) => {
        mod $m {
            use super::*;
            type Elem = <$t as Kernel>::Elem;

            impl Passes for $t {
                fn dispatch(inp: &Inputs, pass: Pass, src: Ptr<Elem>, dst: Ptr<Elem>) {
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
                src: Ptr<Elem>,
                dst: Ptr<Elem>,
            ) {
                type T = $t;
                let width = <T as Kernel>::WIDTH;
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
                    // Rows shorter than 2 chunks go one cell at a time through the scalar
                    // kernel (a 4-lane gather there made the 1-cell-wide rows of the layered
                    // Couette case 3 times slower). Each lane of the vector kernel does the
                    // scalar kernel's arithmetic, so a cell's bits do not depend on the path.
                    if nx < 2 * width {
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
kernel_passes!(wide, Wide);
kernel_passes!(narrow, Narrow);
kernel_passes!(narrow_math, NarrowMath);

/// The scalar kernel on one cell: population i from slot `read[i]`, f*_j to `write[j]`. Not
/// inlined and generic over the kernel and the forcing only (the force and the rate come in
/// as values), so it adds 6 copies of the kernel to the build, not one per sweep variant.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn scalar_cell<K: Kernel, const GUO: bool>(
    src: Ptr<K::Elem>,
    dst: Ptr<K::Elem>,
    read: &[usize; Q],
    write: &[usize; Q],
    corr: &[Real; Q],
    force: [Real; 3],
    s: Real,
    field: bool,
    rates: &Rates,
) {
    let mut f: [K::S; Q] = std::array::from_fn(|i| {
        // SAFETY: the caller's slots are in bounds (row_sources stays inside the arrays) and
        // belong to this cell only (module docs).
        K::load(unsafe { *src.0.add(read[i]) }, W[i]) + K::S::splat(corr[i])
    });
    let s = K::S::splat(s);
    collide::<K::S, GUO>(
        &mut f,
        force.map(K::S::splat),
        s,
        ghost_rates(rates, s, field),
        rates,
        K::DEV,
    );
    for (j, v) in f.iter().enumerate() {
        // SAFETY: as for the reads: in bounds, and this cell's slot.
        unsafe { *dst.0.add(write[j]) = K::store(*v, W[j]) };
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
    /// Cells x..x+WIDTH, none at an end.
    Inner,
    /// Cells 0..WIDTH: lane 0's neighbour x − 1 is cell nx − 1.
    First,
    /// Cells nx − WIDTH..nx: the last lane's neighbour x + 1 is cell 0.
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

/// The vector path of one row of `nx >= 2 WIDTH` cells: cells 0, WIDTH, 2 WIDTH, … while a
/// whole chunk fits before the last cell, then the rest of the row (1 to WIDTH cells). With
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
    K: Kernel,
    const FORCE: bool,
    const FIELD: bool,
    const GUO: bool,
    const WALL: bool,
>(
    p: &RowPtrs<'_, K::Elem>,
    k: &Fields,
    row0: usize,
    flush: bool,
) {
    let nx = p.nx;
    let w = K::WIDTH;
    debug_assert!(nx >= 2 * w);
    // Inner chunks inline, the two at the ends out of line (`edge_chunk`).
    let run = |x: usize, width: usize, edge: Edge| match edge {
        Edge::Inner => chunk::<K, FORCE, FIELD, GUO, WALL>(p, k, row0 + x, x, width, edge),
        _ => edge_chunk::<K, FORCE, FIELD, GUO, WALL>(p, k, row0 + x, x, width, edge),
    };
    run(0, w, Edge::First);
    let mut x = w;
    while x + w < nx {
        run(x, w, Edge::Inner);
        x += w;
    }
    if flush {
        run(nx - w, w, Edge::Last);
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
    K: Kernel,
    const FORCE: bool,
    const FIELD: bool,
    const GUO: bool,
    const WALL: bool,
>(
    p: &RowPtrs<'_, K::Elem>,
    k: &Fields,
    c: usize,
    x: usize,
    width: usize,
    edge: Edge,
) {
    chunk::<K, FORCE, FIELD, GUO, WALL>(p, k, c, x, width, edge)
}

#[inline(always)]
fn chunk<K: Kernel, const FORCE: bool, const FIELD: bool, const GUO: bool, const WALL: bool>(
    p: &RowPtrs<'_, K::Elem>,
    k: &Fields,
    c: usize,
    x: usize,
    width: usize,
    edge: Edge,
) {
    type S<K> = <K as Kernel>::S;
    type V<K> = <K as Kernel>::V;
    let full = K::WIDTH;
    // Bounds: the caller keeps x + WIDTH <= nx (x + width = nx for a narrower chunk); a slot
    // before the row's start (x − shift at x = 0) or past its end (at x = nx) is wrapped by
    // `edge`, so every slot read lies in the row's source rows, and c..c+WIDTH are cells of
    // this row. Lanes past `width` repeat lane 0 and are not stored.
    let nx = p.nx;
    let mut f = [V::<K>::splat(0.0); Q];
    for (i, fi) in f.iter_mut().enumerate() {
        let q = p.src[i].wrapping_add(x);
        let v = match edge.wraps(p.src_shift(i), nx, width) {
            // SAFETY: see the bound above; the WIDTH slots belong to cells c..c+WIDTH only.
            None if width == full => unsafe { K::load_v(q, W[i]) },
            wrap => V::<K>::from_fn(|l| {
                let l = if l < width { l } else { 0 };
                // SAFETY: as above, one lane at a time (wrapped at the row's ends).
                K::load(unsafe { *lane_ptr(q, l, wrap) }, W[i])
            }),
        };
        *fi = if WALL {
            v + V::<K>::splat(p.rs.corr[i])
        } else {
            v
        };
    }
    // Force and viscosity at the chunk's cells (lanes past `width` repeat lane 0: a narrow
    // chunk may end the lattice's last row).
    let cells = |a: &[Real]| {
        if width == full {
            // SAFETY: the fields have one value per cell and c + WIDTH <= cells.
            unsafe { V::<K>::load_reals(a.as_ptr().add(c)) }
        } else {
            V::<K>::from_fn(|l| S::<K>::splat(a[c + if l < width { l } else { 0 }]))
        }
    };
    let force = if FORCE {
        [cells(k.fx), cells(k.fy), cells(k.fz)]
    } else {
        [V::<K>::splat(0.0); 3]
    };
    let s = if FIELD {
        cells(k.field)
    } else {
        V::<K>::splat(k.s_nu)
    };
    let ghost = ghost_rates(k.rates, s, FIELD);
    collide::<V<K>, GUO>(&mut f, force, s, ghost, k.rates, K::DEV);
    for (j, v) in f.iter().enumerate() {
        let q = p.dst[j].wrapping_add(x);
        let wrap = edge.wraps(p.dst_shift(j), nx, width);
        if width == full && wrap.is_none() {
            // SAFETY: the WIDTH destination slots belong to cells c..c+WIDTH of this row only.
            unsafe { K::store_v(*v, q, W[j]) };
        } else {
            for l in 0..width {
                // SAFETY: as above, for the lanes stored (wrapped as for the reads).
                unsafe { *lane_ptr(q, l, wrap) = K::store(v.lane(l), W[j]) };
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
