//! Triangle meshes of the membrane: the icosahedral sphere (the paper's meshes are levels 3–5,
//! 1280–20480 triangles) and the connectivity the force kernels need: each vertex's one ring in
//! cyclic order and each triangle's edge neighbours.
//!
//! Orientation: every triangle `[a, b, c]` is counter-clockwise seen from outside, so
//! `(b − a) × (c − a)` points outward. The one ring of a vertex is listed counter-clockwise
//! about the outward normal, so consecutive ring entries `r[j], r[j+1]` form the triangle
//! `[v, r[j], r[j+1]]`.

use crate::Real;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Highest icosphere level accepted (20·4⁶ = 81920 triangles).
pub(crate) const MAX_LEVEL: u32 = 6;

/// No triangle across this edge (an open sheet's boundary).
pub(crate) const NO_NEIGHBOUR: u32 = u32::MAX;

/// A mesh that cannot be built, naming the level, triangle, edge or vertex at fault.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum MeshError {
    /// An icosphere subdivision level above the largest accepted.
    #[error("icosphere level {level} is out of range 0..={max}")]
    LevelOutOfRange {
        /// The level asked for.
        level: u32,
        /// The largest level accepted.
        max: u32,
    },
    /// An icosphere radius that is not positive and finite.
    #[error("icosphere radius must be positive and finite, got {0}")]
    BadRadius(Real),
    /// A triangle naming a vertex that does not exist.
    #[error(
        "triangle {triangle} refers to vertex {vertex}, but the mesh has {n_vertices} vertices"
    )]
    BadIndex {
        /// The triangle.
        triangle: usize,
        /// The vertex index it names.
        vertex: u32,
        /// The number of vertices.
        n_vertices: usize,
    },
    /// A triangle with the same vertex twice.
    #[error("triangle {triangle} repeats a vertex")]
    RepeatedVertex {
        /// The triangle.
        triangle: usize,
    },
    /// A directed edge used by two triangles.
    #[error("directed edge ({a}, {b}) occurs twice: the mesh is non-manifold or inconsistently oriented")]
    NonManifoldEdge {
        /// The edge's first vertex.
        a: u32,
        /// The edge's second vertex.
        b: u32,
    },
    /// A vertex whose triangles do not form one fan.
    #[error("vertex {vertex} has a one ring that is not a single fan of triangles")]
    BadRing {
        /// The vertex.
        vertex: u32,
    },
}

/// A triangle mesh with its connectivity. `vertices` are the positions the mesh was built
/// with (for a membrane: the reference shape).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Mesh {
    /// Vertex positions (lattice units for a membrane).
    pub vertices: Vec<Vector3<Real>>,
    /// Triangles as vertex indices, counter-clockwise seen from outside (outward normals).
    pub triangles: Vec<[u32; 3]>,
    /// One rings in compressed rows: ring of `v` is `ring[ring_offsets[v]..ring_offsets[v+1]]`.
    ring_offsets: Vec<u32>,
    ring: Vec<u32>,
    /// Triangle across edge `(t[i], t[(i+1)%3])`, or [`NO_NEIGHBOUR`].
    tri_neighbours: Vec<[u32; 3]>,
    closed: bool,
}

impl Mesh {
    /// Builds the connectivity of a consistently oriented manifold triangle mesh (closed, or
    /// open with a boundary such as a flat test sheet).
    pub fn new(vertices: Vec<Vector3<Real>>, triangles: Vec<[u32; 3]>) -> Result<Mesh, MeshError> {
        let n = vertices.len();
        let mut edge_owner: HashMap<(u32, u32), u32> = HashMap::with_capacity(3 * triangles.len());
        for (t, tri) in triangles.iter().enumerate() {
            for &v in tri {
                if v as usize >= n {
                    return Err(MeshError::BadIndex {
                        triangle: t,
                        vertex: v,
                        n_vertices: n,
                    });
                }
            }
            if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
                return Err(MeshError::RepeatedVertex { triangle: t });
            }
            for i in 0..3 {
                let e = (tri[i], tri[(i + 1) % 3]);
                if edge_owner.insert(e, t as u32).is_some() {
                    return Err(MeshError::NonManifoldEdge { a: e.0, b: e.1 });
                }
            }
        }
        let mut closed = true;
        let tri_neighbours: Vec<[u32; 3]> = triangles
            .iter()
            .map(|tri| {
                let mut nb = [NO_NEIGHBOUR; 3];
                for i in 0..3 {
                    match edge_owner.get(&(tri[(i + 1) % 3], tri[i])) {
                        Some(&o) => nb[i] = o,
                        None => closed = false,
                    }
                }
                nb
            })
            .collect();

        // Each triangle [v, b, c] contributes the ring edge b -> c of vertex v.
        let mut fan: Vec<Vec<(u32, u32)>> = vec![Vec::new(); n];
        for tri in &triangles {
            for i in 0..3 {
                fan[tri[i] as usize].push((tri[(i + 1) % 3], tri[(i + 2) % 3]));
            }
        }
        let mut ring_offsets = Vec::with_capacity(n + 1);
        let mut ring = Vec::with_capacity(6 * n);
        ring_offsets.push(0u32);
        for (v, edges) in fan.iter().enumerate() {
            if !edges.is_empty() {
                // An open fan starts at the edge whose start is no edge's end.
                let start = edges
                    .iter()
                    .find(|(b, _)| !edges.iter().any(|(_, c)| c == b))
                    .unwrap_or(&edges[0])
                    .0;
                let open = edges
                    .iter()
                    .any(|(b, _)| !edges.iter().any(|(_, c)| c == b));
                let mut cur = start;
                let mut count = 0;
                loop {
                    ring.push(cur);
                    count += 1;
                    match edges.iter().find(|(b, _)| *b == cur) {
                        Some(&(_, c)) => {
                            if c == start {
                                break;
                            }
                            cur = c;
                        }
                        None => break,
                    }
                    if count > edges.len() + 1 {
                        return Err(MeshError::BadRing { vertex: v as u32 });
                    }
                }
                let expected = if open { edges.len() + 1 } else { edges.len() };
                if count != expected {
                    return Err(MeshError::BadRing { vertex: v as u32 });
                }
            }
            ring_offsets.push(ring.len() as u32);
        }
        Ok(Mesh {
            vertices,
            triangles,
            ring_offsets,
            ring,
            tri_neighbours,
            closed,
        })
    }

    /// The triangle count of [`Mesh::icosphere`] at `level`: 20·4^level.
    pub fn icosphere_triangles(level: u32) -> u64 {
        20 * 4u64.pow(level)
    }

    /// The icosahedral sphere of radius `radius`: the icosahedron subdivided `level` times
    /// (each triangle into four), new vertices projected onto the sphere.
    /// 20·4^level triangles, 10·4^level + 2 vertices.
    pub fn icosphere(level: u32, radius: Real) -> Result<Mesh, MeshError> {
        if level > MAX_LEVEL {
            return Err(MeshError::LevelOutOfRange {
                level,
                max: MAX_LEVEL,
            });
        }
        if !(radius > 0.0 && radius.is_finite()) {
            return Err(MeshError::BadRadius(radius));
        }
        let p = (1.0 + (5.0 as Real).sqrt()) / 2.0;
        let mut verts: Vec<Vector3<Real>> = [
            [-1.0, p, 0.0],
            [1.0, p, 0.0],
            [-1.0, -p, 0.0],
            [1.0, -p, 0.0],
            [0.0, -1.0, p],
            [0.0, 1.0, p],
            [0.0, -1.0, -p],
            [0.0, 1.0, -p],
            [p, 0.0, -1.0],
            [p, 0.0, 1.0],
            [-p, 0.0, -1.0],
            [-p, 0.0, 1.0],
        ]
        .iter()
        .map(|v| Vector3::new(v[0], v[1], v[2]).normalize())
        .collect();
        let mut tris: Vec<[u32; 3]> = vec![
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        for t in tris.iter_mut() {
            let (a, b, c) = (
                verts[t[0] as usize],
                verts[t[1] as usize],
                verts[t[2] as usize],
            );
            if (b - a).cross(&(c - a)).dot(&(a + b + c)) < 0.0 {
                t.swap(1, 2);
            }
        }
        for _ in 0..level {
            let mut mid: HashMap<(u32, u32), u32> = HashMap::with_capacity(tris.len() * 2);
            let mut midpoint = |a: u32, b: u32, verts: &mut Vec<Vector3<Real>>| -> u32 {
                let key = if a < b { (a, b) } else { (b, a) };
                *mid.entry(key).or_insert_with(|| {
                    verts.push(((verts[a as usize] + verts[b as usize]) * 0.5).normalize());
                    (verts.len() - 1) as u32
                })
            };
            let mut next = Vec::with_capacity(tris.len() * 4);
            for &[a, b, c] in &tris {
                let ab = midpoint(a, b, &mut verts);
                let bc = midpoint(b, c, &mut verts);
                let ca = midpoint(c, a, &mut verts);
                next.push([a, ab, ca]);
                next.push([b, bc, ab]);
                next.push([c, ca, bc]);
                next.push([ab, bc, ca]);
            }
            tris = next;
        }
        for v in verts.iter_mut() {
            *v *= radius;
        }
        Mesh::new(verts, tris)
    }

    /// Number of vertices (the membrane's nodes).
    pub fn n_vertices(&self) -> usize {
        self.vertices.len()
    }

    pub(crate) fn n_triangles(&self) -> usize {
        self.triangles.len()
    }

    /// Neighbours of `v`, counter-clockwise about the outward normal. For a boundary vertex of
    /// an open mesh the fan is open: `[v, r[j], r[j+1]]` are triangles for `j < len − 1` only.
    pub fn ring(&self, v: usize) -> &[u32] {
        &self.ring[self.ring_offsets[v] as usize..self.ring_offsets[v + 1] as usize]
    }

    /// The corners at each vertex in compressed rows: for vertex v,
    /// `corners[start[v]..start[v + 1]]` are its (triangle, corner) pairs in increasing
    /// triangle order, the order in which a serial loop over triangles meets them (so a
    /// per-vertex sum over them has that loop's bits). Returns `(start, corners)`.
    pub(crate) fn corner_incidence(&self) -> (Vec<u32>, Vec<(u32, u8)>) {
        let mut start = vec![0u32; self.n_vertices() + 1];
        for t in &self.triangles {
            for &v in t {
                start[v as usize + 1] += 1;
            }
        }
        for v in 0..self.n_vertices() {
            start[v + 1] += start[v];
        }
        let mut next = start.clone();
        let mut corners = vec![(0u32, 0u8); 3 * self.n_triangles()];
        for (t, tri) in self.triangles.iter().enumerate() {
            for (c, &v) in tri.iter().enumerate() {
                corners[next[v as usize] as usize] = (t as u32, c as u8);
                next[v as usize] += 1;
            }
        }
        (start, corners)
    }

    /// Triangles across the edges `(t[0], t[1])`, `(t[1], t[2])`, `(t[2], t[0])`.
    pub(crate) fn triangle_neighbours(&self, t: usize) -> [u32; 3] {
        self.tri_neighbours[t]
    }

    /// Every edge is shared by exactly two triangles.
    pub(crate) fn is_closed(&self) -> bool {
        self.closed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icosphere_counts_and_euler_characteristic() {
        for level in 0..=4 {
            let m = Mesh::icosphere(level, 2.0).unwrap();
            assert_eq!(m.n_triangles(), 20 * 4usize.pow(level));
            assert_eq!(m.n_vertices(), 10 * 4usize.pow(level) + 2);
            assert!(m.is_closed());
            let edges: usize = (0..m.n_vertices()).map(|v| m.ring(v).len()).sum::<usize>() / 2;
            assert_eq!(
                m.n_vertices() as i64 - edges as i64 + m.n_triangles() as i64,
                2
            );
            for v in &m.vertices {
                assert!((v.norm() - 2.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn orientation_outward_and_rings_cyclic() {
        let m = Mesh::icosphere(2, 1.0).unwrap();
        for t in &m.triangles {
            let (a, b, c) = (
                m.vertices[t[0] as usize],
                m.vertices[t[1] as usize],
                m.vertices[t[2] as usize],
            );
            assert!((b - a).cross(&(c - a)).dot(&a) > 0.0);
        }
        for v in 0..m.n_vertices() {
            let r = m.ring(v);
            assert!(r.len() == 5 || r.len() == 6);
            let p = m.vertices[v];
            for j in 0..r.len() {
                let (a, b) = (
                    m.vertices[r[j] as usize],
                    m.vertices[r[(j + 1) % r.len()] as usize],
                );
                assert!(
                    (a - p).cross(&(b - p)).dot(&p) > 0.0,
                    "ring of {v} not counter-clockwise"
                );
            }
        }
    }

    #[test]
    fn level_out_of_range_is_an_error() {
        assert_eq!(
            Mesh::icosphere(7, 1.0).unwrap_err(),
            MeshError::LevelOutOfRange { level: 7, max: 6 }
        );
        assert!(Mesh::icosphere(1, -1.0).is_err());
    }

    #[test]
    fn open_sheet_has_open_fans() {
        let v = vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(1.0, 1.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
        ];
        let m = Mesh::new(v, vec![[0, 1, 2], [0, 2, 3]]).unwrap();
        assert!(!m.is_closed());
        assert_eq!(m.ring(0), &[1, 2, 3]);
        assert_eq!(m.triangle_neighbours(0), [NO_NEIGHBOUR, NO_NEIGHBOUR, 1]);
    }
}
