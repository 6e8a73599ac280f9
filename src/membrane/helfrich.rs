//! Helfrich bending (paper §2.5, eqs. 2.17–2.21).
//!
//! **Sign convention** (the paper's eqs. 2.17, 2.18 and 2.19 are mutually inconsistent):
//! n̂ is the outward normal and the mean curvature κ = (κ₁ + κ₂)/2 is positive on a sphere
//! (κ = 1/a, κ_g = 1/a²). Δ_LB is the usual, negative semi-definite Laplace–Beltrami
//! operator, discretised with cotangent weights, `Δf(p) = (1/A) Σ_j ω_j (f_j − f_p)`,
//! ω_j = (cot α_j + cot β_j)/2 (eq. 2.20; the paper's eq. 2.19 has the opposite sign), so that
//! Δz = −2z/a² on a sphere. The energy is eq. 2.17 as printed,
//! `W_b = (E_B/2) ∫ (2κ − c₀)² dS`, whose restoring force density (−δW/δx per area) is
//!
//! `f_b = E_B [(2κ − c₀)(2κ² − 2κ_g + c₀κ) + 2Δκ] n̂`.
//!
//! This is the paper's eq. 2.18 with c₀ → −c₀: the paper's 2.18 is the force of the energy
//! (2κ + c₀)². On a sphere `f_b = E_B c₀ κ (2κ − c₀) n̂`, zero for c₀ = 0 and for the sphere of
//! zero energy, c₀ = 2/a; a perturbation r = a(1 + εY_l) is pushed back by
//! −E_B ε(l−1)l(l+1)(l+2)Y_l/a³ (the verification cases check both).
//!
//! κ and κ_g come from a least-squares fit of the height over the tangent plane (refitted
//! once in the frame of the fitted normal): the paper's quadratic `w = Au² + Buv + Cv² + Du +
//! Ev` over the one ring, or a quartic over the two ring ([`CurvatureFit`]); the nodal
//! force is f_b times the mixed Voronoi area of Meyer et al. (eq. 2.21 for non-obtuse
//! triangles).

use crate::Real;
use nalgebra::{SVector, Vector3};

use super::mesh::Mesh;
use super::MembraneError;

/// Bending parameters: modulus `e_b` (energy) and spontaneous curvature `c0` (1/length) in
/// the convention of the module docs (c₀ = 2/a makes a sphere of radius a stress-free).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Bending {
    /// Bending modulus E_B (energy, lattice units), eq. 2.17.
    pub e_b: Real,
    /// Spontaneous curvature c₀ (1/length, lattice units), in this module's sign convention.
    pub c0: Real,
    /// How κ and κ_g are estimated at a node.
    pub fit: CurvatureFit,
}

impl Bending {
    /// The paper's method: quadratic fit over the one ring.
    pub fn new(e_b: Real, c0: Real) -> Bending {
        Bending {
            e_b,
            c0,
            fit: CurvatureFit::OneRingQuadratic,
        }
    }
}

/// How κ and κ_g are estimated at a node.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum CurvatureFit {
    /// `w = Au² + Buv + Cv² + Du + Ev` over the one ring (the paper's choice, after its ref. 11).
    /// Its O(h²) curvature error is not smooth across the mesh, so Δκ, a second difference of
    /// it, does not converge pointwise (see the `helfrich` verification case).
    OneRingQuadratic,
    /// All monomials up to degree four over the two ring: curvature error O(h³) or better,
    /// so the force converges. About three times the cost.
    TwoRingQuartic,
}

/// Helfrich force kernel with its per-node scratch (curvatures, normals, areas).
#[derive(Clone, Debug)]
pub struct Helfrich {
    pub(crate) params: Bending,
    kappa: Vec<Real>,
    kappa_g: Vec<Real>,
    normal: Vec<Vector3<Real>>,
    area: Vec<Real>,
    lap: Vec<Real>,
    /// Two rings in compressed rows (only for [`CurvatureFit::TwoRingQuartic`]).
    two_ring_offsets: Vec<u32>,
    two_ring: Vec<u32>,
}

impl Helfrich {
    /// The bending kernel for `mesh`: refuses E_B that is not positive and finite, a c₀ that
    /// is not finite, an open mesh and a vertex with fewer than three neighbours.
    pub fn new(mesh: &Mesh, params: Bending) -> Result<Helfrich, MembraneError> {
        if !(params.e_b > 0.0 && params.e_b.is_finite()) {
            return Err(MembraneError::BadParameter {
                name: "E_B",
                value: params.e_b,
            });
        }
        if !params.c0.is_finite() {
            return Err(MembraneError::BadParameter {
                name: "c0",
                value: params.c0,
            });
        }
        if !mesh.is_closed() {
            return Err(MembraneError::OpenMesh);
        }
        for v in 0..mesh.n_vertices() {
            if mesh.ring(v).len() < 3 {
                return Err(MembraneError::SmallRing { vertex: v });
            }
        }
        let n = mesh.n_vertices();
        let mut two_ring_offsets = vec![0u32];
        let mut two_ring = Vec::new();
        if params.fit == CurvatureFit::TwoRingQuartic {
            for v in 0..n {
                let start = two_ring.len();
                for &r in mesh.ring(v) {
                    for &q in std::iter::once(&r).chain(mesh.ring(r as usize)) {
                        if q as usize != v && !two_ring[start..].contains(&q) {
                            two_ring.push(q);
                        }
                    }
                }
                if two_ring.len() - start < 15 {
                    return Err(MembraneError::SmallRing { vertex: v });
                }
                two_ring_offsets.push(two_ring.len() as u32);
            }
        }
        Ok(Helfrich {
            two_ring_offsets,
            two_ring,
            params,
            kappa: vec![0.0; n],
            kappa_g: vec![0.0; n],
            normal: vec![Vector3::zeros(); n],
            area: vec![0.0; n],
            lap: vec![0.0; n],
        })
    }

    /// Mean curvature, Gaussian curvature, outward normal and mixed area at every node.
    pub fn update_geometry(
        &mut self,
        mesh: &Mesh,
        positions: &[Vector3<Real>],
    ) -> Result<(), MembraneError> {
        mixed_areas(mesh, positions, &mut self.area);
        for v in 0..mesh.n_vertices() {
            let ring = mesh.ring(v);
            let (k, kg, n) = match self.params.fit {
                // Five unknowns need five neighbours.
                CurvatureFit::OneRingQuadratic if ring.len() >= 5 => {
                    fit_curvature::<5>(positions, v, ring, ring)
                }
                CurvatureFit::OneRingQuadratic => fit_curvature::<3>(positions, v, ring, ring),
                CurvatureFit::TwoRingQuartic => {
                    let nb = &self.two_ring
                        [self.two_ring_offsets[v] as usize..self.two_ring_offsets[v + 1] as usize];
                    fit_curvature::<14>(positions, v, ring, nb)
                }
            };
            if !(k.is_finite() && kg.is_finite() && self.area[v] > 0.0) {
                return Err(MembraneError::BadCurvature { vertex: v });
            }
            self.kappa[v] = k;
            self.kappa_g[v] = kg;
            self.normal[v] = n;
        }
        Ok(())
    }

    /// Mean curvatures of the last geometry update.
    pub fn kappa(&self) -> &[Real] {
        &self.kappa
    }
    /// Gaussian curvatures κ_g of the last geometry update.
    pub fn kappa_g(&self) -> &[Real] {
        &self.kappa_g
    }
    #[cfg(test)]
    pub(crate) fn normals(&self) -> &[Vector3<Real>] {
        &self.normal
    }
    /// Mixed Voronoi areas of the nodes (eq. 2.21 for non-obtuse triangles) of the last
    /// geometry update.
    pub fn areas(&self) -> &[Real] {
        &self.area
    }
    /// Nodal bending forces (density × mixed area) into `out`.
    #[allow(non_snake_case)]
    pub fn forces(
        &mut self,
        mesh: &Mesh,
        positions: &[Vector3<Real>],
        out: &mut [Vector3<Real>],
    ) -> Result<(), MembraneError> {
        self.update_geometry(mesh, positions)?;
        cotan_laplacian(mesh, positions, &self.kappa, &self.area, &mut self.lap);
        let Bending { e_b: E_B, c0, .. } = self.params;
        for v in 0..mesh.n_vertices() {
            let (kappa, kappa_g) = (self.kappa[v], self.kappa_g[v]);
            let density = E_B
                * ((2.0 * kappa - c0) * (2.0 * kappa * kappa - 2.0 * kappa_g + c0 * kappa)
                    + 2.0 * self.lap[v]);
            out[v] = density * self.area[v] * self.normal[v];
        }
        Ok(())
    }

    /// (E_B/2) Σ A_i (2κ_i − c₀)².
    pub fn energy(
        &mut self,
        mesh: &Mesh,
        positions: &[Vector3<Real>],
    ) -> Result<Real, MembraneError> {
        self.update_geometry(mesh, positions)?;
        let Bending { e_b, c0, .. } = self.params;
        Ok(0.5
            * e_b
            * self
                .kappa
                .iter()
                .zip(&self.area)
                .map(|(k, a)| a * (2.0 * k - c0).powi(2))
                .sum::<Real>())
    }
}

fn cot(a: Vector3<Real>, b: Vector3<Real>) -> Real {
    a.dot(&b) / a.cross(&b).norm()
}

/// Mixed Voronoi areas of Meyer et al. (2003): the Voronoi part of each incident triangle
/// (eq. 2.21) when it is non-obtuse, else half or a quarter of the triangle, so the areas
/// tile the surface exactly.
pub fn mixed_areas(mesh: &Mesh, positions: &[Vector3<Real>], out: &mut [Real]) {
    out.fill(0.0);
    for t in &mesh.triangles {
        let idx = [t[0] as usize, t[1] as usize, t[2] as usize];
        let x = [positions[idx[0]], positions[idx[1]], positions[idx[2]]];
        let area = 0.5 * (x[1] - x[0]).cross(&(x[2] - x[0])).norm();
        for i in 0..3 {
            let (p, q, r) = (x[i], x[(i + 1) % 3], x[(i + 2) % 3]);
            let obtuse_here = (q - p).dot(&(r - p)) < 0.0;
            let obtuse_q = (p - q).dot(&(r - q)) < 0.0;
            let obtuse_r = (p - r).dot(&(q - r)) < 0.0;
            out[idx[i]] += if obtuse_here {
                0.5 * area
            } else if obtuse_q || obtuse_r {
                0.25 * area
            } else {
                0.125
                    * ((r - p).norm_squared() * cot(p - q, r - q)
                        + (q - p).norm_squared() * cot(p - r, q - r))
            };
        }
    }
}

/// Cotangent Laplace–Beltrami of nodal values `f` with nodal areas `area` (eqs. 2.19–2.20, in
/// the sign convention of the module docs): `Δf(p) = (1/A_p) Σ_j ω_j (f_j − f_p)`.
pub fn cotan_laplacian(
    mesh: &Mesh,
    positions: &[Vector3<Real>],
    f: &[Real],
    area: &[Real],
    out: &mut [Real],
) {
    for v in 0..mesh.n_vertices() {
        let ring = mesh.ring(v);
        let m = ring.len();
        let p = positions[v];
        let mut s = 0.0;
        for j in 0..m {
            let xj = positions[ring[j] as usize];
            let xa = positions[ring[(j + m - 1) % m] as usize];
            let xb = positions[ring[(j + 1) % m] as usize];
            let w = 0.5 * (cot(p - xa, xj - xa) + cot(p - xb, xj - xb));
            s += w * (f[ring[j] as usize] - f[v]);
        }
        out[v] = s / area[v];
    }
}

/// (κ, κ_g, n̂) at vertex `v` from a least-squares fit over `nbrs` of the height above the
/// tangent plane by the monomials of [`basis`] (N = 5: quadratic; N = 14: up to quartic).
fn fit_curvature<const N: usize>(
    positions: &[Vector3<Real>],
    v: usize,
    ring: &[u32],
    nbrs: &[u32],
) -> (Real, Real, Vector3<Real>) {
    let m = ring.len();
    let p = positions[v];
    let mut n = Vector3::zeros();
    for j in 0..m {
        let a = positions[ring[j] as usize] - p;
        let b = positions[ring[(j + 1) % m] as usize] - p;
        n += a.cross(&b);
    }
    let mut n = n.normalize();
    // Coordinates scaled by the mean neighbour distance keep the normal equations well
    // conditioned for every mesh size.
    let s = nbrs
        .iter()
        .map(|&q| (positions[q as usize] - p).norm())
        .sum::<Real>()
        / nbrs.len() as Real;
    let mut result = (Real::NAN, Real::NAN, n);
    // The quadratic fit runs twice: the second fit, in the frame of the first fit's normal,
    // has (nearly) no slope, which makes κ insensitive to the initial area-weighted normal.
    // The quartic fit is accurate enough in one pass (a second changed κ by < 3 % of its
    // error and doubled the cost).
    let passes = if N == 14 { 1 } else { 2 };
    for _ in 0..passes {
        let helper = if n.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let t1 = n.cross(&helper).normalize();
        let t2 = n.cross(&t1);
        // The normal equations' upper triangle, each entry summed over the neighbours in
        // their order (the same sums, bit for bit, as adding full outer products, at a little
        // over half the products: the fit was a quarter of a bending run at a = 6).
        let mut upper = [[0.0; N]; N];
        let mut atb = [0.0; N];
        for &q in nbrs {
            let d = (positions[q as usize] - p) / s;
            let row = basis::<N>(d.dot(&t1), d.dot(&t2));
            for i in 0..N {
                let ri = row[i];
                for j in i..N {
                    upper[i][j] += ri * row[j];
                }
            }
            let w = d.dot(&n);
            for i in 0..N {
                atb[i] += row[i] * w;
            }
        }
        let Some(c) = solve_spd(&upper, &atb) else {
            return result;
        };
        // N = 3 (valence 3 or 4) is the slope-free fit.
        let (d, e) = if N >= 5 { (c[3], c[4]) } else { (0.0, 0.0) };
        let (a, b, cc) = (c[0] / s, c[1] / s, c[2] / s);
        let g = 1.0 + d * d + e * e;
        // The outward normal points along +w; a sphere curves towards −w, so κ = −H_fit.
        let h_fit = ((1.0 + e * e) * 2.0 * a - 2.0 * d * e * b + (1.0 + d * d) * 2.0 * cc)
            / (2.0 * g.powf(1.5));
        let k_g = (4.0 * a * cc - b * b) / (g * g);
        let n_fit = (n - d * t1 - e * t2).normalize();
        result = (-h_fit, k_g, n_fit);
        n = n_fit;
    }
    result
}

/// Solves `A x = b` for a symmetric positive definite `A` given by its upper triangle
/// (`upper[i][j]`, i ≤ j) by Cholesky, `A = L Lᵀ`; `None` when a pivot is not positive (or
/// not a number). Fixed-size loops on arrays: nalgebra's `cholesky()` of the 14 × 14 normal
/// equations goes through dynamically sized column views, and was about half of the quartic
/// fit's time (criterion `membrane_level4/bending_quartic`, see the commit). Round-off
/// differs from nalgebra's (its back substitution sums in eight partial sums).
fn solve_spd<const N: usize>(upper: &[[Real; N]; N], b: &[Real; N]) -> Option<[Real; N]> {
    // l[i][j] = L_ij for j ≤ i (row i of L contiguous).
    let mut l = [[0.0; N]; N];
    for j in 0..N {
        let mut d = upper[j][j];
        for &x in &l[j][..j] {
            d -= x * x;
        }
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        let d = d.sqrt();
        l[j][j] = d;
        for i in j + 1..N {
            let mut s = upper[j][i];
            for (a, b) in l[i][..j].iter().zip(&l[j][..j]) {
                s -= a * b;
            }
            l[i][j] = s / d;
        }
    }
    // L y = b, then Lᵀ x = y.
    let mut x = *b;
    for i in 0..N {
        let mut s = x[i];
        for k in 0..i {
            s -= l[i][k] * x[k];
        }
        x[i] = s / l[i][i];
    }
    for i in (0..N).rev() {
        let mut s = x[i];
        for k in i + 1..N {
            s -= l[k][i] * x[k];
        }
        x[i] = s / l[i][i];
    }
    Some(x)
}

/// Monomials u², uv, v², u, v, then (N = 14) the cubic and quartic ones.
#[inline]
fn basis<const N: usize>(u: Real, v: Real) -> SVector<Real, N> {
    let all = [
        u * u,
        u * v,
        v * v,
        u,
        v,
        u * u * u,
        u * u * v,
        u * v * v,
        v * v * v,
        u * u * u * u,
        u * u * u * v,
        u * u * v * v,
        u * v * v * v,
        v * v * v * v,
    ];
    SVector::<Real, N>::from_fn(|i, _| all[i])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mixed_areas_tile_the_surface() {
        let m = Mesh::icosphere(3, 1.5).unwrap();
        let mut a = vec![0.0; m.n_vertices()];
        mixed_areas(&m, &m.vertices, &mut a);
        let total: Real = a.iter().sum();
        let exact = crate::membrane::geometry::area(&m.vertices, &m.triangles);
        assert!((total - exact).abs() < 1e-12 * exact);
    }

    #[test]
    fn solve_spd_agrees_with_nalgebra_cholesky() {
        // The quartic fit's normal equations at a node of a deformed level-3 sphere.
        let m = Mesh::icosphere(3, 2.0).unwrap();
        let x: Vec<_> = m
            .vertices
            .iter()
            .map(|v| Vector3::new(1.2 * v.x + 0.1 * v.y, 0.9 * v.y, v.z))
            .collect();
        let h = Helfrich::new(
            &m,
            Bending {
                fit: CurvatureFit::TwoRingQuartic,
                ..Bending::new(1.0, 0.0)
            },
        )
        .unwrap();
        let v = 7;
        let nb = &h.two_ring[h.two_ring_offsets[v] as usize..h.two_ring_offsets[v + 1] as usize];
        let (t1, t2) = (Vector3::x(), Vector3::y());
        let mut ata = nalgebra::SMatrix::<Real, 14, 14>::zeros();
        let mut atb = SVector::<Real, 14>::zeros();
        for &q in nb {
            let d = x[q as usize] - x[v];
            let row = basis::<14>(d.dot(&t1), d.dot(&t2));
            ata += row * row.transpose();
            atb += row * d.z;
        }
        let reference = ata.cholesky().unwrap().solve(&atb);
        let upper: [[Real; 14]; 14] = std::array::from_fn(|i| std::array::from_fn(|j| ata[(i, j)]));
        let ours = solve_spd(&upper, &atb.into()).unwrap();
        // Round-off only: measured 1.1e-16 against a largest coefficient of 0.69.
        for i in 0..14 {
            assert!(
                (ours[i] - reference[i]).abs() <= 1e-14 * reference.amax(),
                "{i}: {} vs {}",
                ours[i],
                reference[i]
            );
        }
        // Not positive definite: refused.
        let mut bad = upper;
        bad[3][3] = -1.0;
        assert!(solve_spd(&bad, &[1.0; 14]).is_none());
    }

    #[test]
    fn sphere_curvature_sign() {
        let m = Mesh::icosphere(3, 2.0).unwrap();
        let mut h = Helfrich::new(&m, Bending::new(1.0, 0.0)).unwrap();
        h.update_geometry(&m, &m.vertices).unwrap();
        for v in 0..m.n_vertices() {
            assert!((h.kappa()[v] - 0.5).abs() < 0.02);
            assert!(h.normals()[v].dot(&m.vertices[v]) > 0.0);
        }
    }
}
