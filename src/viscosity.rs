//! Viscosity field from the smoothed Heaviside of the signed distance to the membrane
//! (paper §2.3, eqs. 2.9–2.10; Zhang et al.). Only built when the viscosity ratio V ≠ 1.
//!
//! The signed distance d (positive outside) is computed only in a band |d| < 2h + 1 around
//! the membrane: each triangle visits the lattice nodes of its bounding box widened by the
//! band and keeps the closest-point distance, signed by the angle-weighted pseudo-normal of
//! the closest feature (face, edge or vertex; Bærentzen & Aanæs 2005), which is exact for a
//! closed, consistently oriented mesh. Every other node is classified inside or outside by
//! walking each x row from a band node: a row can only cross the membrane through band nodes,
//! because the band is wider than one lattice spacing. Lattice units, h = 1.

use crate::ibm::Grid;
use crate::membrane::mesh::{Mesh, NO_NEIGHBOUR};
use crate::Real;
use nalgebra::Vector3;
use rayon::prelude::*;
use std::f64::consts::PI;

/// Half width of the Heaviside (2h, eq. 2.9).
pub const HEAVISIDE_HALF_WIDTH: Real = 2.0;

/// Width of the band of exact distances. Beyond 2h H is 0 or 1; the row walk only needs the
/// nodes next to a crossing (|d| ≤ h) in the band, so a margin of h/2 is enough.
pub const BAND: Real = HEAVISIDE_HALF_WIDTH + 0.5;

/// z planes per parallel task of the distance sweep.
const SLAB: usize = 4;

/// Smoothed Heaviside of eq. 2.9, h = 1: its derivative is the 1D cosine kernel.
pub fn heaviside(d: Real) -> Real {
    // Closed ends so that H(±2h) is exactly 0 and 1 (the formula leaves round-off there).
    if d <= -HEAVISIDE_HALF_WIDTH {
        0.0
    } else if d >= HEAVISIDE_HALF_WIDTH {
        1.0
    } else {
        0.5 * (1.0 + 0.5 * d + (0.5 * PI * d).sin() / PI)
    }
}

/// Eq. 2.10: μ = μ_c + (μ_a − μ_c) H(d).
pub fn viscosity(mu_c: Real, mu_a: Real, d: Real) -> Real {
    mu_c + (mu_a - mu_c) * heaviside(d)
}

/// Scratch and connectivity for the signed distance and viscosity of one closed mesh on one
/// grid.
#[derive(Clone, Debug)]
pub struct ViscosityField {
    grid: Grid,
    triangles: Vec<[u32; 3]>,
    tri_neighbours: Vec<[u32; 3]>,
    face_normal: Vec<Vector3<Real>>,
    vertex_normal: Vec<Vector3<Real>>,
    /// Centroid and circumscribing radius (about the centroid) of each triangle.
    balls: Vec<(Vector3<Real>, Real)>,
    distance: Vec<Real>,
    /// Per z slab, the nodes (slab-local indices) given a distance by the last update, so the
    /// next one resets only those.
    touched: Vec<Vec<u32>>,
}

impl ViscosityField {
    /// `mesh` gives the connectivity (it must be closed); positions come with each update.
    pub fn new(grid: Grid, mesh: &Mesh) -> ViscosityField {
        assert!(mesh.is_closed(), "the signed distance needs a closed mesh");
        ViscosityField {
            grid,
            triangles: mesh.triangles.clone(),
            tri_neighbours: (0..mesh.n_triangles())
                .map(|t| mesh.triangle_neighbours(t))
                .collect(),
            face_normal: vec![Vector3::zeros(); mesh.n_triangles()],
            vertex_normal: vec![Vector3::zeros(); mesh.n_vertices()],
            balls: vec![(Vector3::zeros(), 0.0); mesh.n_triangles()],
            distance: vec![Real::INFINITY; grid.len()],
            touched: vec![Vec::with_capacity(1 << 12); grid.nz.div_ceil(SLAB)],
        }
    }

    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The signed distance of the last update: exact (to the mesh) for |d| < [`BAND`], +∞
    /// (not computed) beyond; inside and outside beyond the band are resolved by
    /// [`ViscosityField::update`].
    pub fn distance(&self) -> &[Real] {
        &self.distance
    }

    /// Recomputes the signed distance for the membrane at `positions`. Slabs of z planes are
    /// filled in parallel; each node is written by one slab only and triangles are visited
    /// in index order, so the result does not depend on the thread count.
    pub fn update_distance(&mut self, positions: &[Vector3<Real>]) {
        self.pseudo_normals(positions);
        let g = self.grid;
        let plane = g.nx * g.ny;
        let (triangles, neighbours) = (&self.triangles, &self.tri_neighbours);
        let (face_normal, vertex_normal) = (&self.face_normal, &self.vertex_normal);
        let balls = &self.balls;
        self.distance
            .par_chunks_mut(plane * SLAB)
            .zip(self.touched.par_iter_mut())
            .enumerate()
            .for_each(|(s, (dist, touched))| {
                let k_lo = s * SLAB;
                let k_hi = (k_lo + SLAB).min(g.nz);
                for &n in touched.iter() {
                    dist[n as usize] = Real::INFINITY;
                }
                touched.clear();
                for (t, tri) in triangles.iter().enumerate() {
                    // Every node within BAND of the triangle lies in the ball of radius
                    // `radius + BAND` about its centroid: visit that ball row by row.
                    let (c, radius) = balls[t];
                    let big = radius + BAND;
                    let (kmin, kmax) = ((c.z - big).ceil() as i64, (c.z + big).floor() as i64);
                    // Most triangles miss this slab; a ball that wraps a periodic face is
                    // sorted out plane by plane below.
                    let in_grid = kmin >= 0 && kmax < g.nz as i64;
                    if (in_grid || !g.periodic[2]) && (kmax < k_lo as i64 || kmin >= k_hi as i64) {
                        continue;
                    }
                    let x = [
                        positions[tri[0] as usize],
                        positions[tri[1] as usize],
                        positions[tri[2] as usize],
                    ];
                    for k in kmin..=kmax {
                        let Some(kw) = g.wrap(2, k) else { continue };
                        if kw < k_lo || kw >= k_hi {
                            continue;
                        }
                        let rk2 = big * big - (k as Real - c.z).powi(2);
                        if rk2 < 0.0 {
                            continue;
                        }
                        let rk = rk2.sqrt();
                        for j in (c.y - rk).ceil() as i64..=(c.y + rk).floor() as i64 {
                            let Some(jw) = g.wrap(1, j) else { continue };
                            let ri2 = rk2 - (j as Real - c.y).powi(2);
                            if ri2 < 0.0 {
                                continue;
                            }
                            let ri = ri2.sqrt();
                            let (mut i0, mut i1) =
                                ((c.x - ri).ceil() as i64, (c.x + ri).floor() as i64);
                            if !g.periodic[0] {
                                i0 = i0.max(0);
                                i1 = i1.min(g.nx as i64 - 1);
                            }
                            if i0 > i1 {
                                continue;
                            }
                            // The row wraps by comparison, not division.
                            let mut iw = g.wrap(0, i0).unwrap_or(0);
                            let row = g.index(0, jw, kw) - k_lo * plane;
                            for i in i0..=i1 {
                                if i > i0 {
                                    iw += 1;
                                    if iw == g.nx {
                                        iw = 0;
                                    }
                                }
                                let n = row + iw;
                                let p = Vector3::new(i as Real, j as Real, k as Real);
                                // Each node sits in the balls of dozens of triangles: a
                                // bounding-sphere test against the best distance so far skips
                                // most closest-point evaluations.
                                let reach = radius + dist[n].abs().min(BAND);
                                if (p - c).norm_squared() >= reach * reach {
                                    continue;
                                }
                                let (cp, feature) = closest_point(&p, &x);
                                let d = (p - cp).norm();
                                if d < dist[n].abs() {
                                    if dist[n].is_infinite() {
                                        touched.push(n as u32);
                                    }
                                    let pn = match feature {
                                        Feature::Face => face_normal[t],
                                        Feature::Vertex(v) => vertex_normal[tri[v] as usize],
                                        Feature::Edge(e) => {
                                            let nb = neighbours[t][e];
                                            let other = if nb == NO_NEIGHBOUR {
                                                Vector3::zeros()
                                            } else {
                                                face_normal[nb as usize]
                                            };
                                            face_normal[t] + other
                                        }
                                    };
                                    dist[n] = if (p - cp).dot(&pn) >= 0.0 { d } else { -d };
                                }
                            }
                        }
                    }
                }
                // Beyond the band the closest triangle may not have visited the node, so its
                // sign could be wrong: only band values seed the row walk of `update`.
                for &n in touched.iter() {
                    if dist[n as usize].abs() >= BAND {
                        dist[n as usize] = Real::INFINITY;
                    }
                }
            });
    }

    /// Eq. 2.10 at every node into `out` (length of the grid): μ_c inside, μ_a outside, and
    /// μ(d) in the band. Nodes beyond the band take the side of the last band node met
    /// walking along x (cyclically if x is periodic); rows without band nodes are outside.
    pub fn update(
        &mut self,
        positions: &[Vector3<Real>],
        mu_c: Real,
        mu_a: Real,
        out: &mut [Real],
    ) {
        assert_eq!(out.len(), self.grid.len());
        self.update_distance(positions);
        let g = self.grid;
        let side = |inside: bool| if inside { mu_c } else { mu_a };
        out.par_chunks_mut(g.nx)
            .zip(self.distance.par_chunks(g.nx))
            .for_each(|(o, d)| {
                let Some(first) = d.iter().position(|v| v.is_finite()) else {
                    o.fill(mu_a);
                    return;
                };
                let mut inside = d[first] < 0.0;
                let steps = if g.periodic[0] { g.nx } else { g.nx - first };
                for m in 0..steps {
                    let i = (first + m) % g.nx;
                    if d[i].is_finite() {
                        inside = d[i] < 0.0;
                        o[i] = viscosity(mu_c, mu_a, d[i]);
                    } else {
                        o[i] = side(inside);
                    }
                }
                if !g.periodic[0] {
                    o[..first].fill(side(d[first] < 0.0));
                }
            });
    }

    fn pseudo_normals(&mut self, positions: &[Vector3<Real>]) {
        self.vertex_normal.fill(Vector3::zeros());
        for (t, tri) in self.triangles.iter().enumerate() {
            let x = [
                positions[tri[0] as usize],
                positions[tri[1] as usize],
                positions[tri[2] as usize],
            ];
            let n = (x[1] - x[0]).cross(&(x[2] - x[0])).normalize();
            self.face_normal[t] = n;
            let c = (x[0] + x[1] + x[2]) / 3.0;
            self.balls[t] = (
                c,
                (x[0] - c)
                    .norm()
                    .max((x[1] - c).norm())
                    .max((x[2] - c).norm()),
            );
            for c in 0..3 {
                let a = x[(c + 1) % 3] - x[c];
                let b = x[(c + 2) % 3] - x[c];
                let angle = a.angle(&b);
                self.vertex_normal[tri[c] as usize] += angle * n;
            }
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Feature {
    Face,
    /// Corner c of the triangle.
    Vertex(usize),
    /// Edge from corner c to corner c + 1.
    Edge(usize),
}

/// Closest point of triangle `x` to `p` and the feature it lies on (Ericson, Real-Time
/// Collision Detection, §5.1.5).
fn closest_point(p: &Vector3<Real>, x: &[Vector3<Real>; 3]) -> (Vector3<Real>, Feature) {
    let (a, b, c) = (x[0], x[1], x[2]);
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + v * ab, Feature::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + w * ac, Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + w * (c - b), Feature::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (a + ab * v + ac * w, Feature::Face)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heaviside_end_points() {
        assert_eq!(heaviside(-2.0), 0.0);
        assert!((heaviside(0.0) - 0.5).abs() < 1e-15);
        assert!((heaviside(2.0) - 1.0).abs() < 1e-15);
        assert_eq!(viscosity(5.0, 1.0, -10.0), 5.0);
    }

    #[test]
    fn closest_point_features() {
        let x = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
        ];
        let (cp, f) = closest_point(&Vector3::new(0.2, 0.2, 1.0), &x);
        assert!((cp - Vector3::new(0.2, 0.2, 0.0)).norm() < 1e-15 && f == Feature::Face);
        assert_eq!(
            closest_point(&Vector3::new(-1.0, -1.0, 0.0), &x).1,
            Feature::Vertex(0)
        );
        assert_eq!(
            closest_point(&Vector3::new(0.5, -1.0, 0.0), &x).1,
            Feature::Edge(0)
        );
        assert_eq!(
            closest_point(&Vector3::new(1.0, 1.0, 0.0), &x).1,
            Feature::Edge(1)
        );
        assert_eq!(
            closest_point(&Vector3::new(-1.0, 0.5, 0.0), &x).1,
            Feature::Edge(2)
        );
    }
}
