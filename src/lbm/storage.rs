//! Population storage: the padded structure-of-arrays layout, the allocation (huge pages,
//! alignment) and the two element types of [`super::Precision`]. The lattice's logical state
//! and how a stream pattern arranges it in these arrays are in [`super::lattice`].

use super::d3q19::Q;
use super::params::{Dims, LbmError};
use crate::Real;

/// Distance between populations in the arrays: the cell count rounded up to 8, plus a row and
/// 72 values, which puts consecutive populations on different 4 KiB offsets (the C reference
/// kernel of `../shared/tools/perf` pads the same way).
pub(crate) fn population_stride(d: Dims) -> usize {
    d.cells().div_ceil(8) * 8 + d.nx.div_ceil(8) * 8 + 72
}

/// A stored population value: f64 holds f itself, f32 the deviation f − w from the rest
/// equilibrium (w = w_i ρ₀, ρ₀ = 1). Loading gives f in f64; storing rounds once.
pub(crate) trait Stored: Copy + Default + Send + Sync + 'static {
    /// f from the stored value of a population of weight `w`.
    fn load(v: Self, w: Real) -> Real;
    /// The stored value of f.
    fn store(f: Real, w: Real) -> Self;
    /// The stored value widened to f64 without the shift (exact: checkpoints).
    fn raw(v: Self) -> Real;
    /// The inverse of [`Stored::raw`] on values it produced.
    fn from_raw(v: Real) -> Self;
}

impl Stored for f64 {
    #[inline(always)]
    fn load(v: f64, _: Real) -> Real {
        v
    }
    #[inline(always)]
    fn store(f: Real, _: Real) -> f64 {
        f
    }
    fn raw(v: f64) -> Real {
        v
    }
    fn from_raw(v: Real) -> f64 {
        v
    }
}

impl Stored for f32 {
    #[inline(always)]
    fn load(v: f32, w: Real) -> Real {
        v as Real + w
    }
    #[inline(always)]
    fn store(f: Real, w: Real) -> f32 {
        (f - w) as f32
    }
    fn raw(v: f32) -> Real {
        v as Real
    }
    fn from_raw(v: Real) -> f32 {
        v as f32
    }
}

/// One population array: `Q * stride` values starting `off` values into the allocation.
pub(crate) struct Pops<T> {
    data: Vec<T>,
    off: usize,
    len: usize,
}

impl<T: Stored> Pops<T> {
    /// `len` values starting `off` values (plus what it takes to reach a 64-byte boundary:
    /// vector loads of a row then never straddle more lines than needed) into the allocation.
    pub(crate) fn new(len: usize, off: usize, what: &'static str) -> Result<Self, LbmError> {
        let per_line = 64 / std::mem::size_of::<T>();
        let data = alloc_array::<T>(len + off + per_line, what)?;
        let mis = (data.as_ptr() as usize % 64) / std::mem::size_of::<T>();
        let align = (per_line - mis) % per_line;
        Ok(Pops {
            data,
            off: off + align,
            len,
        })
    }
    pub(crate) fn get(&self) -> &[T] {
        &self.data[self.off..self.off + self.len]
    }
    pub(crate) fn get_mut(&mut self) -> &mut [T] {
        &mut self.data[self.off..self.off + self.len]
    }
}

/// The populations in one of the two precisions, with the second array of the two-array
/// pattern (`None` in place).
pub(crate) enum Storage {
    F64(Pops<f64>, Option<Pops<f64>>),
    F32(Pops<f32>, Option<Pops<f32>>),
}

impl Storage {
    pub(crate) fn new(d: Dims, f32_storage: bool, two_arrays: bool) -> Result<Storage, LbmError> {
        let len = Q * population_stride(d);
        let (first, second) = if two_arrays {
            ("first population array", "second population array")
        } else {
            ("population array", "")
        };
        // The second array sits half a page plus a cache line away from the first array's
        // 4 KiB offsets, so the 19 read and 19 write streams do not alias.
        Ok(if f32_storage {
            let a = Pops::new(len, 0, first)?;
            let b = two_arrays
                .then(|| Pops::new(len, 528, second))
                .transpose()?;
            Storage::F32(a, b)
        } else {
            let a = Pops::new(len, 0, first)?;
            let b = two_arrays
                .then(|| Pops::new(len, 264, second))
                .transpose()?;
            Storage::F64(a, b)
        })
    }
}

/// Bytes in binary units with three digits (`29.7 GiB`), for the allocation error.
fn human(b: usize) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = b as f64;
    let mut i = 0;
    while v >= 1024.0 && i + 1 < units.len() {
        v /= 1024.0;
        i += 1;
    }
    format!("{v:.3} {}", units[i])
}

/// Allocates a zeroed array and asks for transparent huge pages on it before first touch
/// (opt-in on these machines, worth ~19 % to a bandwidth-bound kernel). A refused allocation
/// (or a size past the address space) is [`LbmError::Allocation`] naming `what`, not the
/// allocator's abort: the memory estimate can be right and another process take the memory
/// meanwhile.
pub(crate) fn alloc_array<T: Copy + Default>(
    len: usize,
    what: &'static str,
) -> Result<Vec<T>, LbmError> {
    let refused = || LbmError::Allocation {
        what,
        size: human(len.saturating_mul(std::mem::size_of::<T>())),
    };
    // Zeroed by the allocator (for a large array: fresh pages the kernel zeroes on first
    // touch, as `vec![0.0; len]` gave), so the huge-page hint below still comes before the
    // first touch and the pages land where the sweep first writes them. With overcommit the
    // kernel may still refuse a page later; an address-space limit turns that into the
    // error here.
    let d = T::default();
    // SAFETY: reads the bytes of a value that lives for the whole statement.
    let zero = unsafe {
        std::slice::from_raw_parts(&d as *const T as *const u8, std::mem::size_of::<T>())
    };
    assert!(
        zero.iter().all(|b| *b == 0),
        "the default must be all zero bytes"
    );
    if len == 0 || std::mem::size_of::<T>() == 0 {
        return Ok(vec![T::default(); len]);
    }
    let layout = std::alloc::Layout::array::<T>(len).map_err(|_| refused())?;
    // SAFETY: the layout has a non-zero size (checked above).
    let p = unsafe { std::alloc::alloc_zeroed(layout) } as *mut T;
    if p.is_null() {
        return Err(refused());
    }
    // SAFETY: `p` was allocated by the global allocator with the layout of `[T; len]`, and
    // `len` zeroed values of T are valid Ts (T's default is all zero bytes, checked above).
    let v = unsafe { Vec::from_raw_parts(p, len, len) };
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let start = v.as_ptr() as usize;
        let end = start + len * std::mem::size_of::<T>();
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
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A refused allocation is an error naming the array and its size, not an abort: an
    /// array of 2^58 f64 (2 EiB) is past any machine's memory and address space.
    #[test]
    fn refused_allocation_is_an_error_naming_the_array() {
        let e = alloc_array::<f64>(1 << 58, "population array").unwrap_err();
        assert_eq!(
            e.to_string(),
            "could not allocate the population array (2.000 EiB): out of memory"
        );
        // What fits is zeroed.
        assert!(alloc_array::<f64>(1000, "x")
            .unwrap()
            .iter()
            .all(|v| *v == 0.0));
    }
}
