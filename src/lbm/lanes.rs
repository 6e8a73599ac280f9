//! Fixed-width lanes of f64: the collision kernel is written once over a `Lane` and runs on
//! one cell (`Real`) or on `L` consecutive cells of a row (`Lanes<L>`), which LLVM maps to the
//! machine's vector unit. Each lane does exactly the scalar arithmetic, in the same order, so a
//! cell's result does not depend on whether it went through the scalar or the vector path.

use crate::Real;
use std::ops::{Add, Mul, Neg, Sub};

/// The arithmetic the collision kernel needs.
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

/// `L` cells side by side.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct Lanes<const L: usize>(pub [Real; L]);

impl<const L: usize> Lanes<L> {
    /// Loads `L` values from `p`.
    ///
    /// # Safety
    /// `p..p+L` must be readable.
    #[inline(always)]
    pub(crate) unsafe fn load_ptr(p: *const Real) -> Self {
        Lanes(std::ptr::read_unaligned(p as *const [Real; L]))
    }
    /// Stores the `L` values at `p`.
    ///
    /// # Safety
    /// `p..p+L` must be writable and not aliased.
    #[inline(always)]
    pub(crate) unsafe fn store_ptr(self, p: *mut Real) {
        std::ptr::write_unaligned(p as *mut [Real; L], self.0)
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const L: usize> $tr for Lanes<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                let mut r = [0.0; L];
                for k in 0..L {
                    r[k] = self.0[k] $op o.0[k];
                }
                Lanes(r)
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);

impl<const L: usize> Neg for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let mut r = [0.0; L];
        for k in 0..L {
            r[k] = -self.0[k];
        }
        Lanes(r)
    }
}

impl<const L: usize> Lane for Lanes<L> {
    #[inline(always)]
    fn splat(v: Real) -> Self {
        Lanes([v; L])
    }
    #[inline(always)]
    fn recip(self) -> Self {
        let mut r = [0.0; L];
        for k in 0..L {
            r[k] = 1.0 / self.0[k];
        }
        Lanes(r)
    }
}
