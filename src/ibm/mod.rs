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
    /// Whether there are no points.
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
/// the nodes [`interpolate`] reads, so a velocity field is needed only there. The serial
/// reference of [`Stencils::mark_support`] (its unit test).
#[cfg(test)]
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

/// The kernel stencils of a set of points, computed once and used by several operators: the
/// node indices on each axis (`u32::MAX` for a dropped node) and the 1-D weights
/// φ(x − i) of each, `3 · support` of each per point (x, y, z axis in turn).
///
/// [`Stencils::interpolate`] and [`Stencils::spread`] perform exactly the additions and
/// products of [`interpolate`] and [`spread`] in the same order, so the results are the same
/// bit for bit; they run on all threads and their results do not depend on the number of
/// threads (interpolation writes each point's own slot; spreading gives each task a slab of
/// z-planes, in which it adds the contributions of every point in the points' order).
#[derive(Clone, Debug, Default)]
pub struct Stencils {
    support: usize,
    grid: Option<Grid>,
    idx: Vec<u32>,
    w: Vec<Real>,
}

impl Stencils {
    /// The stencils of kernel `K` of every point on `grid` (on all threads; each point's
    /// entries are its own). Reuses the memory of `self`.
    pub fn compute<K: DeltaKernel>(&mut self, grid: &Grid, points: &[Vector3<Real>]) {
        use rayon::prelude::*;
        assert!(K::SUPPORT <= MAX_SUPPORT);
        assert!(
            grid.len() <= u32::MAX as usize,
            "grid too large for u32 node indices"
        );
        let s = K::SUPPORT;
        self.support = s;
        self.grid = Some(*grid);
        self.idx.resize(points.len() * 3 * s, u32::MAX);
        self.w.resize(points.len() * 3 * s, 0.0);
        self.idx
            .par_chunks_mut(3 * s)
            .zip(self.w.par_chunks_mut(3 * s))
            .zip(points.par_iter())
            .with_min_len(64)
            .for_each(|((idx, w), x)| {
                for a in 0..3 {
                    let st = stencil::<K>(grid, a, x[a]);
                    for m in 0..s {
                        idx[a * s + m] = if st.idx[m] == usize::MAX {
                            u32::MAX
                        } else {
                            st.idx[m] as u32
                        };
                        w[a * s + m] = st.w[m];
                    }
                }
            });
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        if self.support == 0 {
            0
        } else {
            self.idx.len() / (3 * self.support)
        }
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The grid the stencils were computed on.
    pub fn grid(&self) -> Option<&Grid> {
        self.grid.as_ref()
    }

    /// Marks in `mask` every node in the support of some point (what the serial `mark_support` marks),
    /// on all threads: each task marks the nodes of its own slab of z-planes.
    pub fn mark_support(&self, mask: &mut [bool]) {
        use rayon::prelude::*;
        let g = self.grid.expect("stencils computed");
        assert_eq!(mask.len(), g.len());
        let plane = g.nx * g.ny;
        if plane == 0 || g.nz == 0 || self.is_empty() {
            return;
        }
        let s = self.support;
        let per = g.nz.div_ceil(4 * rayon::current_num_threads()).max(1);
        mask.par_chunks_mut(per * plane)
            .enumerate()
            .for_each(|(t, mask)| {
                let planes = t * per..((t + 1) * per).min(g.nz);
                let off = t * per * plane;
                for p in self.idx.chunks_exact(3 * s) {
                    let (ix, iy, iz) = (&p[..s], &p[s..2 * s], &p[2 * s..]);
                    for &k in iz
                        .iter()
                        .filter(|k| **k != u32::MAX && planes.contains(&(**k as usize)))
                    {
                        for &j in iy.iter().filter(|j| **j != u32::MAX) {
                            let row = g.index(0, j as usize, k as usize) - off;
                            for &i in ix.iter().filter(|i| **i != u32::MAX) {
                                mask[row + i as usize] = true;
                            }
                        }
                    }
                }
            });
    }

    /// Calls `f(node_index, weight)` for the nodes of point `p` whose z index lies in
    /// `planes`, in the order of [`for_each_weight`], with the same weights.
    #[inline(always)]
    fn for_each_weight(
        &self,
        g: &Grid,
        p: usize,
        planes: std::ops::Range<usize>,
        mut f: impl FnMut(usize, Real),
    ) {
        let s = self.support;
        let idx = &self.idx[p * 3 * s..(p + 1) * 3 * s];
        let w = &self.w[p * 3 * s..(p + 1) * 3 * s];
        for c in 0..s {
            let k = idx[2 * s + c];
            if k == u32::MAX || !planes.contains(&(k as usize)) {
                continue;
            }
            for b in 0..s {
                let j = idx[s + b];
                if j == u32::MAX {
                    continue;
                }
                let wyz = w[s + b] * w[2 * s + c];
                let row = g.index(0, j as usize, k as usize);
                for a in 0..s {
                    let i = idx[a];
                    if i != u32::MAX {
                        f(row + i as usize, w[a] * wyz);
                    }
                }
            }
        }
    }

    /// [`interpolate`] with these stencils: `out[c] = U(X_c)`, on all threads.
    pub fn interpolate(&self, u: [&[Real]; 3], out: &mut [Vector3<Real>]) {
        use rayon::prelude::*;
        let g = self.grid.expect("stencils computed");
        assert_eq!(out.len(), self.len());
        for c in u {
            assert_eq!(c.len(), g.len(), "field length must match the grid");
        }
        out.par_iter_mut()
            .enumerate()
            .with_min_len(64)
            .for_each(|(p, o)| {
                let mut acc = Vector3::zeros();
                self.for_each_weight(&g, p, 0..g.nz, |n, w| {
                    acc.x += w * u[0][n];
                    acc.y += w * u[1][n];
                    acc.z += w * u[2][n];
                });
                *o = acc;
            });
    }

    /// [`spread`] with these stencils, into fields that it first sets to zero: each task
    /// takes a slab of z-planes, clears it and adds the contributions of every point to its
    /// nodes in the points' order, so every node receives the same additions in the same
    /// order as in [`spread`] on zeroed fields, for any number of threads.
    pub fn spread_zeroed(&self, forces: &[Vector3<Real>], f: [&mut [Real]; 3]) {
        use rayon::prelude::*;
        let g = self.grid.expect("stencils computed");
        assert_eq!(forces.len(), self.len());
        let [fx, fy, fz] = f;
        assert!(fx.len() == g.len() && fy.len() == g.len() && fz.len() == g.len());
        let plane = g.nx * g.ny;
        if plane == 0 || g.nz == 0 {
            return;
        }
        // Slabs of a few planes: the result does not depend on the slab size.
        let per = g.nz.div_ceil(4 * rayon::current_num_threads()).max(1);
        fx.par_chunks_mut(per * plane)
            .zip(fy.par_chunks_mut(per * plane))
            .zip(fz.par_chunks_mut(per * plane))
            .enumerate()
            .for_each(|(t, ((fx, fy), fz))| {
                fx.fill(0.0);
                fy.fill(0.0);
                fz.fill(0.0);
                let k0 = t * per;
                let planes = k0..(k0 + per).min(g.nz);
                let off = k0 * plane;
                for (p, q) in forces.iter().enumerate() {
                    self.for_each_weight(&g, p, planes.clone(), |n, w| {
                        let n = n - off;
                        fx[n] += w * q.x;
                        fy[n] += w * q.y;
                        fz[n] += w * q.z;
                    });
                }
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

    /// The cached stencils give the serial operators' results bit for bit, on a box grid
    /// and on a periodic one (where stencils wrap), on one thread and on three.
    #[test]
    fn stencils_equal_the_serial_operators_bitwise() {
        let grids = [
            Grid::new(13, 11, 9, [false; 3]),
            Grid::new(7, 9, 5, [true, false, true]),
        ];
        for g in grids {
            let n = 300;
            let pts: Vec<Vector3<Real>> = (0..n)
                .map(|i| {
                    let t = i as Real;
                    Vector3::new(
                        (0.37 * t).rem_euclid(g.nx as Real - 1.0),
                        (0.61 * t + 0.2).rem_euclid(g.ny as Real - 1.0),
                        (0.83 * t + 0.5).rem_euclid(g.nz as Real - 1.0),
                    )
                })
                .collect();
            let forces: Vec<Vector3<Real>> = (0..n)
                .map(|i| {
                    let t = i as Real;
                    Vector3::new((1.3 * t).sin(), (0.7 * t).cos(), 0.1 * t - 3.0)
                })
                .collect();
            let u: Vec<Vec<Real>> = (0..3)
                .map(|d| {
                    (0..g.len())
                        .map(|c| ((c * (d + 2)) as Real * 0.013).sin())
                        .collect()
                })
                .collect();
            let uref = [&u[0][..], &u[1][..], &u[2][..]];
            let mut v_serial = vec![Vector3::zeros(); n];
            interpolate::<Cosine4>(&g, uref, &pts, &mut v_serial);
            let mut f_serial = vec![vec![0.0; g.len()]; 3];
            {
                let [a, b, c] = &mut f_serial[..] else {
                    unreachable!()
                };
                spread::<Cosine4>(&g, &pts, &forces, [a, b, c]);
            }
            let mut m_serial = vec![false; g.len()];
            mark_support::<Cosine4>(&g, &pts, &mut m_serial);
            for threads in [1, 3] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let mut st = Stencils::default();
                    st.compute::<Cosine4>(&g, &pts);
                    let mut v = vec![Vector3::zeros(); n];
                    st.interpolate(uref, &mut v);
                    let bits = |v: &[Vector3<Real>]| -> Vec<u64> {
                        v.iter()
                            .flat_map(|x| x.iter().map(|c| c.to_bits()))
                            .collect()
                    };
                    assert_eq!(
                        bits(&v),
                        bits(&v_serial),
                        "interpolation, {threads} threads"
                    );
                    // Garbage in the output: spread_zeroed must clear it.
                    let mut f = vec![vec![7.0; g.len()]; 3];
                    {
                        let [a, b, c] = &mut f[..] else {
                            unreachable!()
                        };
                        st.spread_zeroed(&forces, [a, b, c]);
                    }
                    for d in 0..3 {
                        let a: Vec<u64> = f[d].iter().map(|x| x.to_bits()).collect();
                        let b: Vec<u64> = f_serial[d].iter().map(|x| x.to_bits()).collect();
                        assert_eq!(a, b, "spreading, component {d}, {threads} threads");
                    }
                    let mut m = vec![false; g.len()];
                    st.mark_support(&mut m);
                    assert_eq!(m, m_serial);
                });
            }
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
