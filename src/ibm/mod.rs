//! Immersed-boundary operators (paper §2.2): delta kernels ([`kernel`]), interpolation of the
//! fluid velocity to Lagrangian nodes (eq. 2.6) and spreading of nodal forces to the lattice
//! (eq. 2.8), on a plain grid so they are testable without the fluid solver.
//!
//! Lattice units: node (i, j, k) sits at (i, j, k), h = 1, so h³ = 1 in eq. 2.6 and the
//! spread force density is Σ_c δ P_c with weights φ(x − i)φ(y − j)φ(z − k). Interpolation is
//! the exact adjoint of spreading. Fields are structure-of-arrays, one slice per component,
//! indexed by [`Grid::index`]. Across a periodic face the stencil wraps; in a non-periodic
//! direction the weights of nodes outside the grid are dropped.

pub mod hydrodynamic;
pub mod kernel;

pub(crate) use kernel::Roma3;
pub use kernel::{Cosine4, DeltaKernel, Peskin4};

use crate::Real;
use nalgebra::Vector3;

/// Largest kernel support the stencils hold.
const MAX_SUPPORT: usize = 8;

/// A lattice of nx × ny × nz nodes, x fastest.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Grid {
    /// Nodes along x.
    pub nx: usize,
    /// Nodes along y.
    pub ny: usize,
    /// Nodes along z.
    pub nz: usize,
    /// Periodicity of the x, y and z directions.
    pub periodic: [bool; 3],
}

impl Grid {
    /// A grid of `nx` × `ny` × `nz` nodes with the given periodicity of x, y, z.
    pub fn new(nx: usize, ny: usize, nz: usize, periodic: [bool; 3]) -> Grid {
        Grid {
            nx,
            ny,
            nz,
            periodic,
        }
    }

    /// Number of nodes, nx·ny·nz.
    pub fn len(&self) -> usize {
        self.nx * self.ny * self.nz
    }

    /// Whether the grid has no node.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The one indexing function: i + nx (j + ny k).
    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.nx * (j + self.ny * k)
    }

    pub(crate) fn dims(&self) -> [usize; 3] {
        [self.nx, self.ny, self.nz]
    }

    /// Maps an unwrapped node coordinate on `axis` into the grid: wraps if periodic, `None`
    /// if it falls outside a non-periodic direction.
    #[inline]
    pub(crate) fn wrap(&self, axis: usize, i: i64) -> Option<usize> {
        let n = self.dims()[axis] as i64;
        if self.periodic[axis] {
            Some(i.rem_euclid(n) as usize)
        } else if (0..n).contains(&i) {
            Some(i as usize)
        } else {
            None
        }
    }
}

/// The 1D stencil of a kernel on one axis: node indices (already wrapped; `usize::MAX` for a
/// dropped node) and weights.
#[derive(Clone, Copy, Debug)]
struct Stencil {
    idx: [usize; MAX_SUPPORT],
    w: [Real; MAX_SUPPORT],
}

/// The first node of a point's stencil on one axis: the first with |x − i| < SUPPORT/2.
#[inline]
fn stencil_base<K: DeltaKernel>(x: Real) -> i64 {
    // For an even support this is floor(x) − SUPPORT/2 + 1, computed from floor(x) so the
    // even kernels' stencils stay bitwise what they were; an odd support is centred on the
    // nearest node.
    if K::SUPPORT % 2 == 0 {
        x.floor() as i64 - K::SUPPORT as i64 / 2 + 1
    } else {
        (x - 0.5 * K::SUPPORT as Real).floor() as i64 + 1
    }
}

/// Marks in `mask` (one flag per grid node) every node in the support of any of `points`:
/// the nodes [`interpolate`] reads, so a velocity field is needed only there.
pub(crate) fn mark_support<K: DeltaKernel>(
    grid: &Grid,
    points: &[Vector3<Real>],
    mask: &mut [bool],
) {
    assert_eq!(mask.len(), grid.len());
    for x in points {
        let axis = |a: usize, v: Real| {
            let base = stencil_base::<K>(v);
            let mut idx = [usize::MAX; MAX_SUPPORT];
            for (m, slot) in idx.iter_mut().enumerate().take(K::SUPPORT) {
                if let Some(i) = grid.wrap(a, base + m as i64) {
                    *slot = i;
                }
            }
            idx
        };
        let (ix, iy, iz) = (axis(0, x.x), axis(1, x.y), axis(2, x.z));
        for &k in iz.iter().take(K::SUPPORT).filter(|k| **k != usize::MAX) {
            for &j in iy.iter().take(K::SUPPORT).filter(|j| **j != usize::MAX) {
                let row = grid.index(0, j, k);
                for &i in ix.iter().take(K::SUPPORT).filter(|i| **i != usize::MAX) {
                    mask[row + i] = true;
                }
            }
        }
    }
}

#[inline]
fn stencil<K: DeltaKernel>(grid: &Grid, axis: usize, x: Real) -> Stencil {
    debug_assert!(K::SUPPORT <= MAX_SUPPORT);
    let base = stencil_base::<K>(x);
    let mut s = Stencil {
        idx: [usize::MAX; MAX_SUPPORT],
        w: [0.0; MAX_SUPPORT],
    };
    for m in 0..K::SUPPORT {
        let i = base + m as i64;
        if let Some(iw) = grid.wrap(axis, i) {
            s.idx[m] = iw;
            s.w[m] = K::phi(x - i as Real);
        }
    }
    s
}

/// Calls `f(node_index, weight)` for every lattice node in the support of a point.
#[inline]
pub fn for_each_weight<K: DeltaKernel>(
    grid: &Grid,
    x: &Vector3<Real>,
    mut f: impl FnMut(usize, Real),
) {
    let (sx, sy, sz) = (
        stencil::<K>(grid, 0, x.x),
        stencil::<K>(grid, 1, x.y),
        stencil::<K>(grid, 2, x.z),
    );
    for c in 0..K::SUPPORT {
        if sz.idx[c] == usize::MAX {
            continue;
        }
        for b in 0..K::SUPPORT {
            if sy.idx[b] == usize::MAX {
                continue;
            }
            let wyz = sy.w[b] * sz.w[c];
            let row = grid.index(0, sy.idx[b], sz.idx[c]);
            for a in 0..K::SUPPORT {
                if sx.idx[a] != usize::MAX {
                    f(row + sx.idx[a], sx.w[a] * wyz);
                }
            }
        }
    }
}

/// Eq. 2.6: U(X) = Σ_j δ(X − x_j) u(x_j) h³ for one point.
pub(crate) fn interpolate_point<K: DeltaKernel>(
    grid: &Grid,
    u: [&[Real]; 3],
    x: &Vector3<Real>,
) -> Vector3<Real> {
    let mut acc = Vector3::zeros();
    for_each_weight::<K>(grid, x, |n, w| {
        acc.x += w * u[0][n];
        acc.y += w * u[1][n];
        acc.z += w * u[2][n];
    });
    acc
}

/// Eq. 2.6 for every Lagrangian node: `out[c] = U(X_c)`.
pub fn interpolate<K: DeltaKernel>(
    grid: &Grid,
    u: [&[Real]; 3],
    points: &[Vector3<Real>],
    out: &mut [Vector3<Real>],
) {
    assert_eq!(points.len(), out.len());
    for c in u {
        assert_eq!(c.len(), grid.len(), "field length must match the grid");
    }
    for (o, x) in out.iter_mut().zip(points) {
        *o = interpolate_point::<K>(grid, u, x);
    }
}

/// Eq. 2.8: adds p(x_j) += Σ_c δ(X_c − x_j) P_c to the force fields (it does not clear them,
/// so several bodies can spread into one field).
pub fn spread<K: DeltaKernel>(
    grid: &Grid,
    points: &[Vector3<Real>],
    forces: &[Vector3<Real>],
    f: [&mut [Real]; 3],
) {
    assert_eq!(points.len(), forces.len());
    let [fx, fy, fz] = f;
    assert!(fx.len() == grid.len() && fy.len() == grid.len() && fz.len() == grid.len());
    for (x, p) in points.iter().zip(forces) {
        for_each_weight::<K>(grid, x, |n, w| {
            fx[n] += w * p.x;
            fy[n] += w * p.y;
            fz[n] += w * p.z;
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interior_weights_sum_to_one_and_boundary_drops() {
        let g = Grid::new(8, 8, 8, [true, false, false]);
        let mut s = 0.0;
        for_each_weight::<Cosine4>(&g, &Vector3::new(0.3, 3.7, 4.2), |_, w| s += w);
        assert!((s - 1.0).abs() < 1e-14);
        // Near a non-periodic face the missing nodes' weights are dropped.
        let mut s = 0.0;
        for_each_weight::<Cosine4>(&g, &Vector3::new(3.0, 0.0, 4.0), |_, w| s += w);
        assert!(s < 1.0 - 0.1);
    }

    #[test]
    fn roma3_weights_sum_to_one_with_zero_first_moment() {
        // Roma et al. (1999): Σ φ(x − i) = 1 and Σ (x − i) φ(x − i) = 0 for every x, to
        // round-off, including where the stencil switches at half-integer positions.
        let g = Grid::new(16, 16, 16, [true; 3]);
        for &x in &[3.0, 3.1, 3.25, 3.4999, 3.5, 3.5001, 3.75, 3.9] {
            let p = Vector3::new(x, 5.0, 5.0);
            let (mut s, mut m) = (0.0, 0.0);
            for_each_weight::<Roma3>(&g, &p, |n, w| {
                s += w;
                m += w * (x - (n % 16) as Real);
            });
            assert!((s - 1.0).abs() < 1e-14, "x = {x}: sum {s}");
            assert!(m.abs() < 1e-14, "x = {x}: first moment {m}");
        }
    }

    #[test]
    fn index_is_x_fastest() {
        let g = Grid::new(3, 4, 5, [false; 3]);
        assert_eq!(g.index(1, 0, 0), 1);
        assert_eq!(g.index(0, 1, 0), 3);
        assert_eq!(g.index(0, 0, 1), 12);
        assert_eq!(g.wrap(0, -1), None);
        let p = Grid::new(3, 4, 5, [true; 3]);
        assert_eq!(p.wrap(0, -1), Some(2));
    }
}
