//! Fixed-width lanes: the collision kernel is written once over a `Lane` and runs on one cell
//! (`Real`, or `f32` for `Precision::F32Math`) or on `L` consecutive cells of a row
//! (`Lanes<L>` of f64, `Lanes32<L>` of f32), which LLVM maps to the machine's vector unit.
//! Each lane does exactly the scalar arithmetic, in the same order, so a cell's result does
//! not depend on whether it went through the scalar or the vector path.

use crate::Real;
use std::ops::{Add, Mul, Neg, Sub};

/// The arithmetic the collision kernel needs. Constants and rates come in as f64 and are
/// rounded once to the lane's type by `splat`.
pub(crate) trait Lane:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Neg<Output = Self>
{
    fn splat(v: Real) -> Self;
    fn recip(self) -> Self;
}

impl Lane for Real {
    #[inline(always)]
    fn splat(v: Real) -> Self {
        v
    }
    #[inline(always)]
    fn recip(self) -> Self {
        1.0 / self
    }
}

impl Lane for f32 {
    #[inline(always)]
    fn splat(v: Real) -> Self {
        v as f32
    }
    #[inline(always)]
    fn recip(self) -> Self {
        1.0 / self
    }
}

/// A chunk of cells of element `E`, built and read lane by lane (the sweep's row ends) and
/// loaded from the f64 force and rate fields.
pub(crate) trait Chunk<E>: Lane {
    /// The chunk whose lane l is `f(l)`.
    fn from_fn(f: impl FnMut(usize) -> E) -> Self;
    /// Lane `l`.
    fn lane(&self, l: usize) -> E;
    /// As many consecutive f64 values as the chunk has lanes, each rounded to `E` (exact for
    /// f64).
    ///
    /// # Safety
    /// That many values from `p` must be readable.
    unsafe fn load_reals(p: *const Real) -> Self;
}

/// `$name<L>`: `L` cells side by side, each an `$e`.
macro_rules! lanes_type {
    ($(#[$doc:meta])* $name:ident, $e:ty) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq)]
        #[repr(C, align(64))]
        pub(crate) struct $name<const L: usize>(pub [$e; L]);

        impl<const L: usize> $name<L> {
            /// Loads `L` values from `p`.
            ///
            /// # Safety
            /// `p..p+L` must be readable.
            #[inline(always)]
            pub(crate) unsafe fn load_ptr(p: *const $e) -> Self {
                $name(std::ptr::read_unaligned(p as *const [$e; L]))
            }
            /// Stores the `L` values at `p`.
            ///
            /// # Safety
            /// `p..p+L` must be writable and not aliased.
            #[inline(always)]
            pub(crate) unsafe fn store_ptr(self, p: *mut $e) {
                std::ptr::write_unaligned(p as *mut [$e; L], self.0)
            }
        }

        impl<const L: usize> Chunk<$e> for $name<L> {
            #[inline(always)]
            fn from_fn(f: impl FnMut(usize) -> $e) -> Self {
                $name(std::array::from_fn(f))
            }
            #[inline(always)]
            fn lane(&self, l: usize) -> $e {
                self.0[l]
            }
            #[inline(always)]
            unsafe fn load_reals(p: *const Real) -> Self {
                // SAFETY: forwarded from the caller.
                let a = unsafe { std::ptr::read_unaligned(p as *const [Real; L]) };
                $name(a.map(|v| v as $e))
            }
        }

        lanes_type!(@op $name, $e, Add, add, +);
        lanes_type!(@op $name, $e, Sub, sub, -);
        lanes_type!(@op $name, $e, Mul, mul, *);

        impl<const L: usize> Neg for $name<L> {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                let mut r = [0.0; L];
                for k in 0..L {
                    r[k] = -self.0[k];
                }
                $name(r)
            }
        }

        impl<const L: usize> Lane for $name<L> {
            #[inline(always)]
            fn splat(v: Real) -> Self {
                $name([<$e as Lane>::splat(v); L])
            }
            #[inline(always)]
            fn recip(self) -> Self {
                let mut r = [0.0; L];
                for k in 0..L {
                    r[k] = 1.0 / self.0[k];
                }
                $name(r)
            }
        }
    };
    (@op $name:ident, $e:ty, $tr:ident, $f:ident, $op:tt) => {
        impl<const L: usize> $tr for $name<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                let mut r: [$e; L] = [0.0; L];
                for k in 0..L {
                    r[k] = self.0[k] $op o.0[k];
                }
                $name(r)
            }
        }
    };
}

lanes_type!(
    /// `L` f64 cells side by side.
    Lanes,
    Real
);
lanes_type!(
    /// `L` f32 cells side by side (the f32-arithmetic kernel).
    Lanes32,
    f32
);
