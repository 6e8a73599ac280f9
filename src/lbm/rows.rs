//! Where each population of a row of cells comes from: the periodic wrap in x, y, z and the
//! halfway bounce-back walls in y with Ladd's moving-wall term (f_i = f*_ī + 6 w_i ρ₀ c_i·u_w).
//! Shared by every stream pattern and by the lattice's readers.

use super::d3q19::{C, OPP, Q, W};
use super::params::{Boundary, LatticeParams};
use super::storage::population_stride;
use crate::Real;

/// Where a row of cells takes population `i` from: the row `base` (an offset into the
/// population array) read at x − `shift`, plus `corr` (the moving-wall term, else 0).
#[derive(Clone, Copy, Debug)]
pub(crate) struct RowSources {
    pub base: [usize; Q],
    pub shift: [isize; Q],
    pub(crate) corr: [Real; Q],
    /// Some `corr` is non-zero (a moving wall next to the row).
    pub(crate) wall: bool,
}

/// [`row_sources`] of every row (y + ny z): built once per set of lattice parameters, so a
/// step does not recompute them (at a = 5 the per-row set-up was 13 % of a one-thread run,
/// rows being 50 cells long).
pub(crate) fn row_table(params: &LatticeParams) -> Vec<RowSources> {
    let d = params.dims;
    (0..d.ny * d.nz)
        .map(|r| row_sources(params, r % d.ny, r / d.ny))
        .collect()
}

/// Where row (y, z) pulls each population from (periodic wrap in y and z, bounce-back at
/// walls), shared by the stream-collide passes and by [`super::Lattice::pre_collision`].
#[inline]
pub(crate) fn row_sources(params: &LatticeParams, y: usize, z: usize) -> RowSources {
    let d = params.dims;
    let stride = population_stride(d);
    let idx = |i: usize, c: usize| i * stride + c;
    let mut rs = RowSources {
        base: [0; Q],
        shift: [0; Q],
        corr: [0.0; Q],
        wall: false,
    };
    // |c_i| <= 1: one conditional add or subtract wraps, where `rem_euclid` divided (two
    // integer divisions per population and row, at every step: 8 % of a one-thread run at
    // a = 4 went here).
    let wrap = |v: isize, n: usize| -> usize {
        let n = n as isize;
        (if v < 0 {
            v + n
        } else if v >= n {
            v - n
        } else {
            v
        }) as usize
    };
    for i in 0..Q {
        let zs = wrap(z as isize - C[i][2] as isize, d.nz);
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
                let ys = wrap(ys, d.ny);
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
                rs.wall |= rs.corr[i] != 0.0;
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
