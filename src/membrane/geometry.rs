//! Global geometry of a closed, outward-oriented triangle mesh: area, enclosed volume, the
//! second moments of the enclosed volume, and the equivalent ellipsoid that gives the paper's
//! Taylor deformation D = (L − W)/(L + W) and inclination θ (paper §3).
//!
//! The volume integrals are surface integrals by the divergence theorem: each triangle with
//! the origin spans a signed tetrahedron, and the exact moments of the tetrahedra sum to the
//! moments of the enclosed volume (the origin cancels for a closed surface).

use crate::Real;
use nalgebra::{Matrix2, Matrix3, SymmetricEigen, Vector3};

/// Total surface area.
pub fn area(positions: &[Vector3<Real>], triangles: &[[u32; 3]]) -> Real {
    triangles
        .iter()
        .map(|t| {
            let (a, b, c) = corners(positions, t);
            0.5 * (b - a).cross(&(c - a)).norm()
        })
        .sum()
}

/// Enclosed volume (positive for outward orientation).
pub fn volume(positions: &[Vector3<Real>], triangles: &[[u32; 3]]) -> Real {
    triangles
        .iter()
        .map(|t| {
            let (a, b, c) = corners(positions, t);
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum()
}

/// Volume, centroid and central second moment `M = ∫ (x − c)(x − c)ᵀ dV` of the enclosed solid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VolumeMoments {
    pub(crate) volume: Real,
    pub(crate) centroid: Vector3<Real>,
    pub(crate) second_moment: Matrix3<Real>,
}

impl VolumeMoments {
    /// The moments of the solid enclosed by the closed, outward-oriented surface
    /// (`positions`, `triangles`), summed over the tetrahedra its triangles span.
    pub fn of(positions: &[Vector3<Real>], triangles: &[[u32; 3]]) -> VolumeMoments {
        // Shift to a point near the body so the tetrahedron sums do not cancel large numbers.
        let o = positions.iter().sum::<Vector3<Real>>() / positions.len().max(1) as Real;
        let mut vol = 0.0;
        let mut first = Vector3::zeros();
        let mut second = Matrix3::zeros();
        for t in triangles {
            let (a, b, c) = corners(positions, t);
            let (a, b, c) = (a - o, b - o, c - o);
            let v = a.dot(&b.cross(&c)) / 6.0;
            let s = a + b + c;
            vol += v;
            first += v * s / 4.0;
            // Exact ∫ x xᵀ over the tetrahedron (0, a, b, c).
            second += (v / 20.0)
                * (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
        }
        let cc = first / vol;
        let central = second - vol * cc * cc.transpose();
        VolumeMoments {
            volume: vol,
            centroid: cc + o,
            second_moment: central,
        }
    }

    /// Radius of the sphere of the same volume.
    pub fn equivalent_radius(&self) -> Real {
        (3.0 * self.volume / (4.0 * std::f64::consts::PI)).cbrt()
    }

    /// Semi-axes (descending) and their directions (columns) of the ellipsoid with the same
    /// volume-normalised second moment: a solid ellipsoid has `M = (V/5) diag(a², b², c²)`.
    pub fn equivalent_ellipsoid(&self) -> (Vector3<Real>, Matrix3<Real>) {
        let e = SymmetricEigen::new(self.second_moment);
        let mut idx = [0usize, 1, 2];
        idx.sort_by(|&i, &j| e.eigenvalues[j].total_cmp(&e.eigenvalues[i]));
        let axes =
            Vector3::from_fn(|i, _| (5.0 * e.eigenvalues[idx[i]].max(0.0) / self.volume).sqrt());
        let dirs = Matrix3::from_columns(&[
            e.eigenvectors.column(idx[0]).into_owned(),
            e.eigenvectors.column(idx[1]).into_owned(),
            e.eigenvectors.column(idx[2]).into_owned(),
        ]);
        (axes, dirs)
    }

    /// Taylor deformation `D_xy = (L − W)/(L + W)` and inclination θ ∈ (−π/2, π/2] (radians,
    /// counter-clockwise from +x) of the major axis, from the equivalent ellipsoid's section
    /// in the shear (xy) plane. Uses the xy block of `M`, which is exact when z is a principal
    /// axis (as it is by symmetry for a capsule in xy shear).
    pub fn taylor_xy(&self) -> (Real, Real) {
        let m = Matrix2::new(
            self.second_moment[(0, 0)],
            self.second_moment[(0, 1)],
            self.second_moment[(1, 0)],
            self.second_moment[(1, 1)],
        );
        let mean = 0.5 * (m[(0, 0)] + m[(1, 1)]);
        let half = (0.25 * (m[(0, 0)] - m[(1, 1)]).powi(2) + m[(0, 1)].powi(2)).sqrt();
        let (l2, w2) = (mean + half, (mean - half).max(0.0));
        let (l, w) = (l2.sqrt(), w2.sqrt());
        let theta = 0.5 * (2.0 * m[(0, 1)]).atan2(m[(0, 0)] - m[(1, 1)]);
        ((l - w) / (l + w), theta)
    }
}

fn corners(p: &[Vector3<Real>], t: &[u32; 3]) -> (Vector3<Real>, Vector3<Real>, Vector3<Real>) {
    (p[t[0] as usize], p[t[1] as usize], p[t[2] as usize])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::membrane::mesh::Mesh;

    #[test]
    fn translated_box_of_tetrahedra_is_exact() {
        // A unit cube is represented exactly by triangles: moments must be exact.
        let mut v = Vec::new();
        for k in 0..2 {
            for j in 0..2 {
                for i in 0..2 {
                    v.push(
                        Vector3::new(i as Real, j as Real, k as Real)
                            + Vector3::new(10.0, -3.0, 5.0),
                    );
                }
            }
        }
        let q = |a: u32, b: u32, c: u32, d: u32| [[a, b, c], [a, c, d]];
        let mut t = Vec::new();
        for f in [
            q(0, 2, 3, 1),
            q(4, 5, 7, 6),
            q(0, 1, 5, 4),
            q(2, 6, 7, 3),
            q(0, 4, 6, 2),
            q(1, 3, 7, 5),
        ] {
            t.extend_from_slice(&f);
        }
        let m = VolumeMoments::of(&v, &t);
        assert!((m.volume - 1.0).abs() < 1e-13);
        assert!((m.centroid - Vector3::new(10.5, -2.5, 5.5)).norm() < 1e-13);
        assert!((m.second_moment - Matrix3::identity() / 12.0).norm() < 1e-12);
        assert!((area(&v, &t) - 6.0).abs() < 1e-13);
    }

    #[test]
    fn sphere_is_round() {
        let m = Mesh::icosphere(3, 1.0).unwrap();
        let (d, _) = VolumeMoments::of(&m.vertices, &m.triangles).taylor_xy();
        assert!(d < 1e-12);
    }
}
