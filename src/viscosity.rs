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
    heaviside_of_width(d, HEAVISIDE_HALF_WIDTH)
}

/// The Heaviside of eq. 2.9 with half width `w` instead of the paper's 2h: the same shape,
/// 0 for d ≤ −w and 1 for d ≥ w (`numerics.heaviside_half_width`). At w = 2 it is
/// [`heaviside`] bit for bit (d/2 and (π/2)·d are the paper form's exact products).
pub fn heaviside_of_width(d: Real, w: Real) -> Real {
    // Closed ends so that H(±w) is exactly 0 and 1 (the formula leaves round-off there).
    if d <= -w {
        0.0
    } else if d >= w {
        1.0
    } else {
        0.5 * (1.0 + d / w + (PI / w * d).sin() / PI)
    }
}

/// The viscosity contrast of eq. 2.10 and the half width of its Heaviside.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contrast {
    /// Inner (capsule) kinematic viscosity, lattice units.
    pub mu_c: Real,
    /// Outer (ambient) kinematic viscosity, lattice units.
    pub mu_a: Real,
    /// Half width of the Heaviside in lattice spacings, in (0, 2]; the paper's 2h = 2.
    pub half_width: Real,
    /// Signed distance from the membrane (positive outside) at which H = ½, in lattice
    /// spacings, |shift| + half width ≤ [`BAND`]; the paper's 0 (the jump at the membrane).
    pub shift: Real,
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
    /// Half width of the Heaviside (the paper's [`HEAVISIDE_HALF_WIDTH`] unless set).
    half_width: Real,
    /// Where H = ½ (signed distance; the paper's 0).
    shift: Real,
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
            half_width: HEAVISIDE_HALF_WIDTH,
            shift: 0.0,
            touched: vec![Vec::with_capacity(1 << 12); grid.nz.div_ceil(SLAB)],
        }
    }

    /// The same field with the Heaviside's half width `w` lattice spacings instead of the
    /// paper's 2 (`numerics.heaviside_half_width`). The band of exact distances stays
    /// [`BAND`], wide enough for any `w` up to 2.
    pub fn with_half_width(mut self, w: Real) -> ViscosityField {
        assert!(
            w > 0.0 && w <= HEAVISIDE_HALF_WIDTH,
            "the Heaviside's half width must lie in (0, {HEAVISIDE_HALF_WIDTH}]"
        );
        self.half_width = w;
        self
    }

    /// The same field with the jump moved to signed distance `shift` from the membrane
    /// (outward when positive; `numerics.viscosity_interface`). The smoothed band must stay
    /// inside the band of exact distances: |shift| + half width ≤ [`BAND`].
    pub fn with_shift(mut self, shift: Real) -> ViscosityField {
        assert!(
            shift.abs() + self.half_width <= BAND,
            "the Heaviside's band |shift| + half width must stay within {BAND}"
        );
        self.shift = shift;
        self
    }

    /// Both of `c`'s Heaviside parameters ([`ViscosityField::with_half_width`],
    /// [`ViscosityField::with_shift`]).
    pub fn with_contrast(self, c: &Contrast) -> ViscosityField {
        self.with_half_width(c.half_width).with_shift(c.shift)
    }

    pub(crate) fn grid(&self) -> &Grid {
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
    pub(crate) fn update_distance(&mut self, positions: &[Vector3<Real>]) {
        self.pseudo_normals(positions);
        let g = self.grid;
        let plane = g.nx * g.ny;
        let (triangles, neighbours) = (&self.triangles, &self.tri_neighbours);
        let normals = Normals {
            neighbours,
            face: &self.face_normal,
            vertex: &self.vertex_normal,
        };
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
                                    dist[n] = normals.signed(t, tri, feature, &p, &cp, d);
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
        self.fill(mu_c, mu_a, out);
    }

    /// Eq. 2.10 at every node from the signed distance of the last update (the row walk of
    /// [`ViscosityField::update`]).
    fn fill(&self, mu_c: Real, mu_a: Real, out: &mut [Real]) {
        let g = self.grid;
        let (w, shift) = (self.half_width, self.shift);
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
                        o[i] = mu_c + (mu_a - mu_c) * heaviside_of_width(d[i] - shift, w);
                    } else {
                        o[i] = side(inside);
                    }
                }
                if !g.periodic[0] {
                    o[..first].fill(side(d[first] < 0.0));
                }
            });
    }

    /// The same field as [`ViscosityField::update`] (bit for bit: see [`BandTracker`]), with
    /// the exact signed distance recomputed only for the nodes of the band and only against
    /// the triangles that can be closest to each, as `tracker` recorded at its last full pass.
    /// `positions` are relative to the grid, which sits at `origin` in the unwrapped lattice
    /// frame of `global` (the same positions in that frame; the grid must not be periodic).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn update_tracked(
        &mut self,
        tracker: &mut BandTracker,
        origin: [i64; 3],
        positions: &[Vector3<Real>],
        global: &[Vector3<Real>],
        mu_c: Real,
        mu_a: Real,
        out: &mut [Real],
    ) {
        assert_eq!(out.len(), self.grid.len());
        assert!(
            self.grid.periodic == [false; 3],
            "the band tracker works on a box"
        );
        assert_eq!(positions.len(), global.len());
        let moved = match &tracker.reference {
            Some(r) if r.len() == global.len() => global
                .iter()
                .zip(r)
                .map(|(x, x0)| (x - x0).norm_squared())
                .fold(0.0, Real::max)
                .sqrt(),
            _ => Real::INFINITY,
        };
        self.pseudo_normals(positions);
        if moved <= TRACK_MOVE_LIMIT {
            self.tracked_distance(tracker, origin, positions, moved);
            tracker.incremental += 1;
        } else {
            self.collect_distance(tracker, origin, positions);
            match &mut tracker.reference {
                Some(r) if r.len() == global.len() => r.copy_from_slice(global),
                r => *r = Some(global.to_vec()),
            }
            tracker.full += 1;
        }
        self.fill(mu_c, mu_a, out);
    }

    /// The full pass of [`ViscosityField::update_tracked`]: the signed distance of every node
    /// within [`BAND`] (as [`ViscosityField::update_distance`] gives it), and for every node
    /// within `BAND + TRACK_BAND_MARGIN` the triangles within `TRACK_CANDIDATE_MARGIN` of its
    /// closest one, in index order.
    fn collect_distance(
        &mut self,
        tracker: &mut BandTracker,
        origin: [i64; 3],
        positions: &[Vector3<Real>],
    ) {
        let g = self.grid;
        let plane = g.nx * g.ny;
        let (triangles, neighbours) = (&self.triangles, &self.tri_neighbours);
        let normals = Normals {
            neighbours,
            face: &self.face_normal,
            vertex: &self.vertex_normal,
        };
        let balls = &self.balls;
        // Nodes farther than this from a triangle need neither its distance nor a candidate
        // list: d ≥ reach > BAND + TRACK_BAND_MARGIN + TRACK_CANDIDATE_MARGIN.
        let far = BAND + TRACK_BAND_MARGIN + TRACK_CANDIDATE_MARGIN + TRACK_SAFETY;
        #[allow(clippy::type_complexity)]
        let per_slab: Vec<(Vec<[i64; 3]>, Vec<u32>, Vec<u32>, Vec<Real>, Vec<u32>)> = self
            .distance
            .par_chunks_mut(plane * SLAB)
            .zip(self.touched.par_iter_mut())
            .enumerate()
            .map(|(s, (dist, touched))| {
                let k_lo = s * SLAB;
                let k_hi = (k_lo + SLAB).min(g.nz);
                for &n in touched.iter() {
                    dist[n as usize] = Real::INFINITY;
                }
                touched.clear();
                // (slab-local node, triangle, distance) of every evaluated pair that may be a
                // candidate, in triangle order per node.
                let mut pairs: Vec<(u32, u32, Real)> = Vec::new();
                for (t, tri) in triangles.iter().enumerate() {
                    let (c, radius) = balls[t];
                    let big = radius + far;
                    let (kmin, kmax) = ((c.z - big).ceil() as i64, (c.z + big).floor() as i64);
                    if kmax < k_lo as i64 || kmin >= k_hi as i64 {
                        continue;
                    }
                    let x = [
                        positions[tri[0] as usize],
                        positions[tri[1] as usize],
                        positions[tri[2] as usize],
                    ];
                    for k in kmin.max(k_lo as i64)..=kmax.min(k_hi as i64 - 1) {
                        let rk2 = big * big - (k as Real - c.z).powi(2);
                        if rk2 < 0.0 {
                            continue;
                        }
                        let rk = rk2.sqrt();
                        let j0 = ((c.y - rk).ceil() as i64).max(0);
                        let j1 = ((c.y + rk).floor() as i64).min(g.ny as i64 - 1);
                        for j in j0..=j1 {
                            let ri2 = rk2 - (j as Real - c.y).powi(2);
                            if ri2 < 0.0 {
                                continue;
                            }
                            let ri = ri2.sqrt();
                            let i0 = ((c.x - ri).ceil() as i64).max(0);
                            let i1 = ((c.x + ri).floor() as i64).min(g.nx as i64 - 1);
                            let row = g.index(0, j as usize, k as usize) - k_lo * plane;
                            for i in i0..=i1 {
                                let n = row + i as usize;
                                let p = Vector3::new(i as Real, j as Real, k as Real);
                                let best = dist[n].abs();
                                // A triangle whose bounding sphere is farther than the best
                                // distance plus the candidate margin can be neither (the
                                // safety term covers the rounding of both sides).
                                let reach = radius
                                    + (best + TRACK_CANDIDATE_MARGIN).min(far)
                                    + TRACK_SAFETY;
                                if (p - c).norm_squared() >= reach * reach {
                                    continue;
                                }
                                let (cp, feature) = closest_point(&p, &x);
                                let d = (p - cp).norm();
                                if d < best + TRACK_CANDIDATE_MARGIN {
                                    pairs.push((n as u32, t as u32, d));
                                }
                                if d < best {
                                    if best.is_infinite() {
                                        touched.push(n as u32);
                                    }
                                    dist[n] = normals.signed(t, tri, feature, &p, &cp, d);
                                }
                            }
                        }
                    }
                }
                // Stable: each node's pairs stay in triangle order.
                pairs.sort_by_key(|q| q.0);
                let (mut nodes, mut start, mut cands, mut cdist, mut winners) =
                    (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
                for group in pairs.chunk_by(|a, b| a.0 == b.0) {
                    let n = group[0].0 as usize;
                    let best = dist[n].abs();
                    if best >= BAND + TRACK_BAND_MARGIN {
                        continue;
                    }
                    let gn = n + k_lo * plane;
                    let (i, j, k) = (gn % g.nx, (gn / g.nx) % g.ny, gn / plane);
                    nodes.push([
                        origin[0] + i as i64,
                        origin[1] + j as i64,
                        origin[2] + k as i64,
                    ]);
                    start.push(cands.len() as u32);
                    let kept = group.iter().filter(|q| q.2 < best + TRACK_CANDIDATE_MARGIN);
                    // Where to start the next update: the first candidate at the best distance
                    // (the one that set it).
                    let win = kept.clone().position(|q| q.2 == best).unwrap_or(0);
                    winners.push(win as u32);
                    cands.extend(kept.clone().map(|q| q.1));
                    cdist.extend(kept.map(|q| q.2));
                }
                for &n in touched.iter() {
                    if dist[n as usize].abs() >= BAND {
                        dist[n as usize] = Real::INFINITY;
                    }
                }
                (nodes, start, cands, cdist, winners)
            })
            .collect();
        tracker.nodes.clear();
        tracker.start.clear();
        tracker.candidates.clear();
        tracker.winner.clear();
        tracker.candidate_distance.clear();
        for (nodes, start, cands, cdist, winners) in per_slab {
            tracker.winner.extend(winners);
            tracker.candidate_distance.extend(cdist);
            let base = tracker.candidates.len() as u32;
            tracker.nodes.extend(nodes);
            tracker.start.extend(start.iter().map(|s| s + base));
            tracker.candidates.extend(cands);
        }
        tracker.start.push(tracker.candidates.len() as u32);
    }

    /// The incremental pass of [`ViscosityField::update_tracked`]: each tracked node's
    /// distance from its candidates only.
    fn tracked_distance(
        &mut self,
        tracker: &mut BandTracker,
        origin: [i64; 3],
        positions: &[Vector3<Real>],
        moved: Real,
    ) {
        let g = self.grid;
        let plane = g.nx * g.ny;
        for (s, touched) in self.touched.iter_mut().enumerate() {
            let dist = &mut self.distance[s * plane * SLAB..];
            for &n in touched.iter() {
                dist[n as usize] = Real::INFINITY;
            }
            touched.clear();
        }
        let (triangles, neighbours) = (&self.triangles, &self.tri_neighbours);
        let normals = Normals {
            neighbours,
            face: &self.face_normal,
            vertex: &self.vertex_normal,
        };
        let BandTracker {
            nodes,
            start,
            candidates,
            candidate_distance,
            winner,
            values,
            ..
        } = tracker;
        values.resize(nodes.len(), (Real::INFINITY, 0));
        values
            .par_iter_mut()
            .with_min_len(256)
            .enumerate()
            .for_each(|(m, out)| {
                let q = nodes[m];
                let p = Vector3::new(
                    (q[0] - origin[0]) as Real,
                    (q[1] - origin[1]) as Real,
                    (q[2] - origin[2]) as Real,
                );
                let range = start[m] as usize..start[m + 1] as usize;
                let (cands, was) = (&candidates[range.clone()], &candidate_distance[range]);
                // The last winner first, so that the bounding-sphere test below skips most of
                // the others; then the rest in index order, a tie going to the lower index:
                // the minimum and the triangle that gives it are those of the index-order scan.
                let first = winner[m] as usize;
                let eval = |t: usize| {
                    let tri = &triangles[t];
                    let x = [
                        positions[tri[0] as usize],
                        positions[tri[1] as usize],
                        positions[tri[2] as usize],
                    ];
                    let (cp, feature) = closest_point(&p, &x);
                    (cp, feature, (p - cp).norm())
                };
                let (mut cp, mut feature, mut best) = eval(cands[first] as usize);
                let mut best_k = first;
                for (k, &t) in cands.iter().enumerate() {
                    if k == first {
                        continue;
                    }
                    // A triangle's distance has changed by at most `moved` since the full pass:
                    // one that was farther than the best distance by more than that (plus the
                    // round-off slack) can be neither closer nor tie.
                    if was[k] - moved - TRACK_SAFETY > best {
                        continue;
                    }
                    let (q, f, d) = eval(t as usize);
                    if d < best || (d == best && k < best_k) {
                        (cp, feature, best, best_k) = (q, f, d, k);
                    }
                }
                let t = cands[best_k] as usize;
                *out = (
                    normals.signed(t, &triangles[t], feature, &p, &cp, best),
                    best_k as u32,
                );
            });
        for (w, v) in winner.iter_mut().zip(values.iter()) {
            *w = v.1;
        }
        for (q, &(v, _)) in nodes.iter().zip(values.iter()) {
            if v.abs() >= BAND {
                continue;
            }
            let l = [q[0] - origin[0], q[1] - origin[1], q[2] - origin[2]];
            // A band node lies within BAND of the membrane, so inside its box.
            let (Some(i), Some(j), Some(k)) = (g.wrap(0, l[0]), g.wrap(1, l[1]), g.wrap(2, l[2]))
            else {
                continue;
            };
            let slab = k / SLAB;
            let n = g.index(i, j, k);
            self.distance[n] = v;
            self.touched[slab].push((n - slab * plane * SLAB) as u32);
        }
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

/// Candidate margin of the band tracker: the triangles within this of a node's closest one
/// at the last full pass are the only ones that can be closest until the membrane has moved
/// half of it (lattice units).
pub(crate) const TRACK_CANDIDATE_MARGIN: Real = 0.2;
/// Band margin of the band tracker: the nodes tracked reach this beyond [`BAND`], so no node
/// can enter the band before the membrane has moved it (lattice units).
pub(crate) const TRACK_BAND_MARGIN: Real = 0.1;
/// Slack for the round-off of the distances compared against the margins (theirs is
/// ~1e-15 at these sizes).
const TRACK_SAFETY: Real = 1e-9;
/// Largest node displacement since the last full pass for which the tracked candidates are
/// still certain to hold the closest triangle of every band node: every point of a triangle
/// moves by at most the largest displacement of its corners, so each triangle's distance
/// to a node changes by at most that much.
const TRACK_MOVE_LIMIT: Real = {
    let a = TRACK_CANDIDATE_MARGIN / 2.0;
    let b = TRACK_BAND_MARGIN;
    (if a < b { a } else { b }) - 4.0 * TRACK_SAFETY
};

/// What `ViscosityField::update_tracked` keeps between updates: the nodes within
/// `BAND + TRACK_BAND_MARGIN` of the membrane at the last full pass (in the unwrapped lattice
/// frame, so the box may move) and, for each, the triangles whose distance was within
/// `TRACK_CANDIDATE_MARGIN` of its closest one.
///
/// Why the field is the same bit for bit as [`ViscosityField::update`]'s: a node's signed
/// distance there is the smallest computed closest-point distance over the triangles near
/// it, the first such triangle in index order giving the sign (strict `<` in index order).
/// While every membrane node has moved less than `TRACK_MOVE_LIMIT` since the full pass,
/// every triangle outside a node's candidates is still farther than every candidate by more
/// than the round-off, and every untracked node is still beyond [`BAND`]; so the minimum over
/// the candidates, taken in index order with the same closest-point arithmetic in the same
/// box frame, is the same number with the same sign. Past the limit the next update is a
/// full pass. (The bounding-sphere test of `update_distance` can, like any floating-point
/// bound, disagree with the distance it bounds in the last bit; a node where that decided
/// the closest triangle would differ in the last bit of its distance. The equivalence test
/// has not met one.)
#[derive(Clone, Debug, Default)]
pub struct BandTracker {
    reference: Option<Vec<Vector3<Real>>>,
    nodes: Vec<[i64; 3]>,
    start: Vec<u32>,
    candidates: Vec<u32>,
    /// Each candidate's distance at the full pass.
    candidate_distance: Vec<Real>,
    /// Per node, the position in its candidates of the closest triangle of the last update.
    winner: Vec<u32>,
    values: Vec<(Real, u32)>,
    /// Full passes and incremental updates so far.
    pub full: u64,
    pub(crate) incremental: u64,
}

impl BandTracker {
    /// Nodes tracked and candidate triangles over them (after the last full pass).
    pub fn sizes(&self) -> (usize, usize) {
        (self.nodes.len(), self.candidates.len())
    }
}

/// The mesh's angle-weighted pseudo-normals: what gives a distance its sign.
#[derive(Clone, Copy)]
struct Normals<'a> {
    neighbours: &'a [[u32; 3]],
    face: &'a [Vector3<Real>],
    vertex: &'a [Vector3<Real>],
}

impl Normals<'_> {
    /// `d` = |p − cp| with the sign of (p − cp)·n, n the pseudo-normal of the feature of
    /// triangle `t` closest to `p` (positive outside).
    #[inline(always)]
    fn signed(
        &self,
        t: usize,
        tri: &[u32; 3],
        feature: Feature,
        p: &Vector3<Real>,
        cp: &Vector3<Real>,
        d: Real,
    ) -> Real {
        let n = pseudo_normal(t, feature, tri, self.neighbours, self.face, self.vertex);
        if (p - cp).dot(&n) >= 0.0 {
            d
        } else {
            -d
        }
    }
}

/// The angle-weighted pseudo-normal of the closest feature of triangle `t`.
#[inline(always)]
fn pseudo_normal(
    t: usize,
    feature: Feature,
    tri: &[u32; 3],
    neighbours: &[[u32; 3]],
    face_normal: &[Vector3<Real>],
    vertex_normal: &[Vector3<Real>],
) -> Vector3<Real> {
    match feature {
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
        for w in [0.5, 1.0] {
            assert_eq!(heaviside_of_width(-w, w), 0.0);
            assert_eq!(heaviside_of_width(w, w), 1.0);
            assert!((heaviside_of_width(0.0, w) - 0.5).abs() < 1e-15);
            // The same shape: H_w(d) = H(2d/w).
            for d in [-0.3 * w, 0.1 * w, 0.7 * w] {
                assert!((heaviside_of_width(d, w) - heaviside(2.0 * d / w)).abs() < 1e-15);
            }
        }
        // The paper's width is the paper's formula bit for bit.
        for k in 0..=400 {
            let d = -2.0 + 0.01 * k as Real + 1e-3;
            let paper = 0.5 * (1.0 + 0.5 * d + (0.5 * PI * d).sin() / PI);
            if d.abs() < 2.0 {
                assert_eq!(heaviside(d).to_bits(), paper.to_bits(), "d = {d}");
            }
        }
    }

    /// The band tracker against the full rebuild: a sphere stretched along a turning axis,
    /// carried across node planes (so the box moves and changes size) and jittered node by
    /// node, 120 updates at node speeds of the shear runs (~0.02 per step, so about one full
    /// pass in five). Claim: the same signed distance and the same viscosity at every node
    /// of every update, bit for bit.
    #[test]
    fn band_tracker_equals_full_rebuild() {
        let mesh = Mesh::icosphere(3, 5.0).unwrap();
        let (mu_c, mu_a) = (5.0 / 3.0, 1.0 / 3.0);
        let mut tracker = BandTracker::default();
        let mut fields: Option<(ViscosityField, ViscosityField)> = None;
        let mut compared = 0usize;
        for step in 0..120u32 {
            let s = step as Real;
            let (ang, stretch) = (0.004 * s, 1.0 + 0.0015 * s);
            let axis = Vector3::new(ang.cos(), ang.sin(), 0.0);
            let global: Vec<Vector3<Real>> = mesh
                .vertices
                .iter()
                .enumerate()
                .map(|(v, x)| {
                    let along = x.dot(&axis);
                    let y = x + (stretch - 1.0) * along * axis
                        - 0.5 * (stretch - 1.0) * (x - along * axis);
                    let h = ((v as Real) * 12.9898 + s * 78.233).sin() * 43758.5453;
                    let jitter = 0.004 * (h - h.floor() - 0.5);
                    y + Vector3::new(
                        20.3 + 0.013 * s + jitter,
                        19.7 - 0.007 * s,
                        21.1 + 0.011 * s,
                    )
                })
                .collect();
            let (mut lo, mut hi) = ([Real::INFINITY; 3], [Real::NEG_INFINITY; 3]);
            for p in &global {
                for d in 0..3 {
                    lo[d] = lo[d].min(p[d]);
                    hi[d] = hi[d].max(p[d]);
                }
            }
            let origin: [i64; 3] = std::array::from_fn(|d| (lo[d] - BAND - 2.0).floor() as i64);
            let size: [usize; 3] = std::array::from_fn(|d| {
                ((hi[d] + BAND + 2.0).ceil() as i64 - origin[d] + 1) as usize
            });
            let g = Grid::new(size[0], size[1], size[2], [false; 3]);
            if fields.as_ref().map(|f| *f.0.grid()) != Some(g) {
                fields = Some((ViscosityField::new(g, &mesh), ViscosityField::new(g, &mesh)));
            }
            let (full, band) = fields.as_mut().unwrap();
            let o = Vector3::new(origin[0] as Real, origin[1] as Real, origin[2] as Real);
            let local: Vec<Vector3<Real>> = global.iter().map(|x| x - o).collect();
            let (mut a, mut b) = (vec![0.0; g.len()], vec![0.0; g.len()]);
            full.update(&local, mu_c, mu_a, &mut a);
            band.update_tracked(&mut tracker, origin, &local, &global, mu_c, mu_a, &mut b);
            for n in 0..g.len() {
                assert_eq!(
                    full.distance()[n].to_bits(),
                    band.distance()[n].to_bits(),
                    "distance, update {step}, node {n}: {} vs {}",
                    full.distance()[n],
                    band.distance()[n]
                );
                assert_eq!(
                    a[n].to_bits(),
                    b[n].to_bits(),
                    "viscosity, update {step}, node {n}"
                );
            }
            compared += full.distance().iter().filter(|d| d.is_finite()).count();
        }
        assert!(
            tracker.full >= 10 && tracker.incremental >= 60,
            "full {} incremental {}",
            tracker.full,
            tracker.incremental
        );
        assert!(compared > 100_000);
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
