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
    /// Per vertex (from `corner_start[v]` to `corner_start[v + 1]`), the (triangle, corner)
    /// pairs at it, in triangle order.
    corners: Vec<(u32, u8)>,
    corner_start: Vec<u32>,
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
        let (corner_start, corners) = mesh.corner_incidence();
        ViscosityField {
            grid,
            triangles: mesh.triangles.clone(),
            tri_neighbours: (0..mesh.n_triangles())
                .map(|t| mesh.triangle_neighbours(t))
                .collect(),
            face_normal: vec![Vector3::zeros(); mesh.n_triangles()],
            vertex_normal: vec![Vector3::zeros(); mesh.n_vertices()],
            corners,
            corner_start,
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
    /// [`ViscosityField::update`]. (After an incremental band update, a node where the
    /// Heaviside is exactly 0 or 1 may hold an earlier distance: see [`BandTracker`].)
    pub fn distance(&self) -> &[Real] {
        &self.distance
    }

    /// Recomputes the signed distance for the membrane at `positions`. Slabs of z planes are
    /// filled in parallel; each node is written by one slab only and triangles are visited
    /// in index order, so the result does not depend on the thread count.
    pub(crate) fn update_distance(&mut self, positions: &[Vector3<Real>]) {
        self.pseudo_normals(positions, true);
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
                    // (first + m) mod nx, by comparison: m < nx.
                    let i = if first + m >= g.nx {
                        first + m - g.nx
                    } else {
                        first + m
                    };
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
        // The largest node displacement since the full pass, and since the last update.
        let largest = |r: &Option<Vec<Vector3<Real>>>| match r {
            Some(r) if r.len() == global.len() => global
                .iter()
                .zip(r)
                .map(|(x, x0)| (x - x0).norm_squared())
                .fold(0.0, Real::max)
                .sqrt(),
            _ => Real::INFINITY,
        };
        let moved = largest(&tracker.reference);
        if moved <= TRACK_MOVE_LIMIT {
            tracker.travel += largest(&tracker.previous);
            self.tracked_distance(tracker, origin, positions, moved);
            tracker.incremental += 1;
        } else {
            self.pseudo_normals(positions, true);
            self.collect_distance(tracker, origin, positions);
            copy_into(&mut tracker.reference, global);
            tracker.travel = 0.0;
            tracker.lower.clear();
            tracker.lower.extend_from_slice(&tracker.candidate_distance);
            tracker.full += 1;
        }
        copy_into(&mut tracker.previous, global);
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
        let per_slab: Vec<(
            Vec<[i64; 3]>,
            Vec<u32>,
            Vec<u32>,
            Vec<Real>,
            Vec<u32>,
            Vec<Real>,
        )> = self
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
                let (mut nodes, mut start, mut cands, mut cdist, mut winners, mut signed) = (
                    Vec::new(),
                    Vec::new(),
                    Vec::new(),
                    Vec::new(),
                    Vec::new(),
                    Vec::new(),
                );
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
                    signed.push(dist[n]);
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
                (nodes, start, cands, cdist, winners, signed)
            })
            .collect();
        tracker.nodes.clear();
        tracker.start.clear();
        tracker.candidates.clear();
        tracker.winner.clear();
        tracker.candidate_distance.clear();
        tracker.last.clear();
        for (nodes, start, cands, cdist, winners, signed) in per_slab {
            tracker.winner.extend(winners);
            tracker.last.extend(signed.into_iter().map(|d| (d, 0.0)));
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
        let triangles = &self.triangles;
        let sign_of = OnDemand {
            triangles,
            neighbours: &self.tri_neighbours,
            corners: &self.corners,
            corner_start: &self.corner_start,
            positions,
        };
        let (w, shift) = (self.half_width, self.shift);
        let BandTracker {
            nodes,
            start,
            candidates,
            candidate_distance,
            winner,
            values,
            lower,
            travel,
            last,
            ..
        } = tracker;
        let travel = *travel;
        values.resize(nodes.len(), (Real::INFINITY, 0));
        // Each node's lower bounds, as a slice of its own.
        let mut bounds = Vec::with_capacity(nodes.len());
        let mut rest = &mut lower[..];
        for pair in start.windows(2) {
            let (mine, tail) = rest.split_at_mut((pair[1] - pair[0]) as usize);
            bounds.push(mine);
            rest = tail;
        }
        values
            .par_iter_mut()
            .zip(bounds.par_iter_mut())
            .zip(last.par_iter_mut())
            .with_min_len(256)
            .enumerate()
            .for_each(|(m, ((out, bound), last))| {
                // How far the node's signed distance can have moved since it was last computed
                // exactly (`last`): no farther than the membrane has travelled since.
                let (d_last, travel_last) = *last;
                let reach = travel - travel_last + TRACK_SAFETY;
                if d_last.abs() - reach >= BAND {
                    // Still beyond the band.
                    *out = (Real::INFINITY, winner[m]);
                    return;
                }
                if d_last.abs() + reach < BAND
                    && d_last.abs() > reach
                    && (d_last - shift >= w + reach || d_last - shift <= -w - reach)
                {
                    // Still in the band, on the same side of the membrane (which a shift
                    // larger than the half width does not imply), and where the Heaviside is
                    // exactly 0 or 1: `fill` gives this node the same viscosity from the last
                    // distance.
                    *out = (d_last, winner[m]);
                    return;
                }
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
                bound[first] = best + travel;
                let mut best_k = first;
                for (k, &t) in cands.iter().enumerate() {
                    if k == first {
                        continue;
                    }
                    // A triangle's distance has changed by at most `moved` since the full pass,
                    // and by at most the travel since it was last evaluated: one farther than
                    // the best distance by more than either (plus the round-off slack) can be
                    // neither closer nor tie.
                    if was[k] - moved - TRACK_SAFETY > best
                        || bound[k] - travel - TRACK_SAFETY > best
                    {
                        continue;
                    }
                    let (q, f, d) = eval(t as usize);
                    bound[k] = d + travel;
                    if d < best || (d == best && k < best_k) {
                        (cp, feature, best, best_k) = (q, f, d, k);
                    }
                }
                // The node cannot have changed sides while it is farther from the membrane than
                // the membrane has travelled (the side changes only where the membrane passes
                // through the node); nearer, the pseudo-normal test decides, as in the full
                // pass.
                let d = if d_last.abs() > reach {
                    best.copysign(d_last)
                } else {
                    let t = cands[best_k] as usize;
                    sign_of.signed(t, &sign_of.triangles[t], feature, &p, &cp, best)
                };
                *last = (d, travel);
                *out = (d, best_k as u32);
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

    /// Face normals and angle-weighted vertex normals of the membrane at `positions`, and with
    /// `balls` each triangle's bounding ball (only the passes over all triangles need them).
    fn pseudo_normals(&mut self, positions: &[Vector3<Real>], balls: bool) {
        self.vertex_normal.fill(Vector3::zeros());
        for (t, tri) in self.triangles.iter().enumerate() {
            let x = [
                positions[tri[0] as usize],
                positions[tri[1] as usize],
                positions[tri[2] as usize],
            ];
            let n = unit_normal(&x);
            self.face_normal[t] = n;
            if balls {
                let c = (x[0] + x[1] + x[2]) / 3.0;
                self.balls[t] = (
                    c,
                    (x[0] - c)
                        .norm()
                        .max((x[1] - c).norm())
                        .max((x[2] - c).norm()),
                );
            }
            // Edge c runs from corner c to corner c + 1. Each edge's length serves both
            // corners at its ends: |x_c − x_(c+2)| is |x_(c+2) − x_c| bit for bit.
            let length = [
                (x[1] - x[0]).norm(),
                (x[2] - x[1]).norm(),
                (x[0] - x[2]).norm(),
            ];
            for c in 0..3 {
                let a = x[(c + 1) % 3] - x[c];
                let b = x[(c + 2) % 3] - x[c];
                let angle = corner_angle(&a, &b, length[c], length[(c + 2) % 3]);
                self.vertex_normal[tri[c] as usize] += angle * n;
            }
        }
    }
}

/// The outward unit normal of the triangle with corners `x` (counter-clockwise seen from
/// outside): one expression for `pseudo_normals` and [`OnDemand`], so both have its bits.
#[inline(always)]
fn unit_normal(x: &[Vector3<Real>; 3]) -> Vector3<Real> {
    (x[1] - x[0]).cross(&(x[2] - x[0])).normalize()
}

/// The angle between `a` and `b` of lengths `la`, `lb`: nalgebra's `Vector3::angle` with the
/// lengths given (the same arithmetic, so the same bits).
#[inline(always)]
fn corner_angle(a: &Vector3<Real>, b: &Vector3<Real>, la: Real, lb: Real) -> Real {
    if la == 0.0 || lb == 0.0 {
        0.0
    } else {
        (a.dot(b) / (la * lb)).clamp(-1.0, 1.0).acos()
    }
}

/// `dst` holds a copy of `src` (reusing its allocation when the lengths agree).
fn copy_into(dst: &mut Option<Vec<Vector3<Real>>>, src: &[Vector3<Real>]) {
    match dst {
        Some(r) if r.len() == src.len() => r.copy_from_slice(src),
        r => *r = Some(src.to_vec()),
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
///
/// What an incremental update evaluates (issue 12 item 4; each skip below is exact, not an
/// approximation, by the same bound: no point of a triangle moves farther than its corners,
/// so a distance to the membrane changes by at most the largest node displacement, summed
/// over the updates since it was computed: the *travel*):
/// - per candidate, its distance when last evaluated less the travel since is a lower bound
///   now; a candidate whose bound exceeds the best distance so far is not evaluated;
/// - a node whose last exact distance lies, by more than the travel since, beyond the band,
///   or inside it where the Heaviside is exactly 0 or 1, is not evaluated: it keeps that
///   distance, which gives it the same viscosity in [`ViscosityField::fill`] (the distance
///   itself is then an earlier one, on the same side of the membrane and of the band's edge);
/// - a node farther from the membrane than the travel since its last exact distance cannot
///   have changed sides (the side changes only where the membrane passes through the node),
///   so it keeps its sign; only nearer nodes take the pseudo-normal test, with normals
///   computed for their closest feature alone ([`OnDemand`], the same arithmetic as
///   `pseudo_normals`, which now runs only in full passes).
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
    /// Node positions of the last update (full or incremental).
    previous: Option<Vec<Vector3<Real>>>,
    /// The sum over the updates since the full pass of each one's largest node displacement:
    /// no point of the membrane has travelled farther since then.
    travel: Real,
    /// Per candidate, its distance when last evaluated plus the travel then: less the travel
    /// now, a lower bound on its distance now.
    lower: Vec<Real>,
    /// Per node, its signed distance when last computed exactly and the travel then.
    last: Vec<(Real, Real)>,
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

/// Where a distance's sign comes from: the mesh's unit face normals and angle-weighted
/// vertex normals, stored ([`Normals`]) or computed when asked ([`OnDemand`]), with the same
/// bits either way.
trait NormalSource {
    fn face(&self, t: usize) -> Vector3<Real>;
    fn vertex(&self, v: usize) -> Vector3<Real>;
    fn neighbours(&self) -> &[[u32; 3]];

    /// The angle-weighted pseudo-normal of the feature of triangle `t` (corners `tri`).
    #[inline(always)]
    fn pseudo_normal(&self, t: usize, tri: &[u32; 3], feature: Feature) -> Vector3<Real> {
        match feature {
            Feature::Face => self.face(t),
            Feature::Vertex(v) => self.vertex(tri[v] as usize),
            Feature::Edge(e) => {
                let nb = self.neighbours()[t][e];
                let other = if nb == NO_NEIGHBOUR {
                    Vector3::zeros()
                } else {
                    self.face(nb as usize)
                };
                self.face(t) + other
            }
        }
    }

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
        if (p - cp).dot(&self.pseudo_normal(t, tri, feature)) >= 0.0 {
            d
        } else {
            -d
        }
    }
}

/// The pseudo-normals of [`ViscosityField::pseudo_normals`], stored for every triangle and
/// vertex.
#[derive(Clone, Copy)]
struct Normals<'a> {
    neighbours: &'a [[u32; 3]],
    face: &'a [Vector3<Real>],
    vertex: &'a [Vector3<Real>],
}

impl NormalSource for Normals<'_> {
    #[inline(always)]
    fn face(&self, t: usize) -> Vector3<Real> {
        self.face[t]
    }
    #[inline(always)]
    fn vertex(&self, v: usize) -> Vector3<Real> {
        self.vertex[v]
    }
    #[inline(always)]
    fn neighbours(&self) -> &[[u32; 3]] {
        self.neighbours
    }
}

/// The pseudo-normals of [`ViscosityField::pseudo_normals`], computed for one feature when
/// needed from the positions (the same arithmetic in the same order, so the same bits).
struct OnDemand<'a> {
    triangles: &'a [[u32; 3]],
    neighbours: &'a [[u32; 3]],
    corners: &'a [(u32, u8)],
    corner_start: &'a [u32],
    positions: &'a [Vector3<Real>],
}

impl OnDemand<'_> {
    fn corners_of(&self, t: usize) -> [Vector3<Real>; 3] {
        let tri = self.triangles[t];
        [
            self.positions[tri[0] as usize],
            self.positions[tri[1] as usize],
            self.positions[tri[2] as usize],
        ]
    }
}

impl NormalSource for OnDemand<'_> {
    fn face(&self, t: usize) -> Vector3<Real> {
        unit_normal(&self.corners_of(t))
    }

    fn vertex(&self, v: usize) -> Vector3<Real> {
        let mut sum = Vector3::zeros();
        let range = self.corner_start[v] as usize..self.corner_start[v + 1] as usize;
        for &(t, c) in &self.corners[range] {
            let x = self.corners_of(t as usize);
            let n = unit_normal(&x);
            let c = c as usize;
            let a = x[(c + 1) % 3] - x[c];
            let b = x[(c + 2) % 3] - x[c];
            let lb = (x[c] - x[(c + 2) % 3]).norm();
            sum += corner_angle(&a, &b, a.norm(), lb) * n;
        }
        sum
    }

    fn neighbours(&self) -> &[[u32; 3]] {
        self.neighbours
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
    /// node, 120 updates at node speeds of ~0.02 per step (about one full pass in five) and
    /// ~0.002 (one in about fifty, as in the shear runs), with the paper's Heaviside and with
    /// a half width of 1 shifted by 0.5 and by −1.4 (the jump inside, past its own width), and
    /// of 0.4 shifted by the hydrodynamic interface's 0.492 (outside, past its width).
    /// Claim: the same viscosity at every node of every
    /// update, bit for bit, and the same signed distance wherever the Heaviside is strictly
    /// between 0 and 1; where it is 0 or 1 the tracker may keep an earlier distance (same side
    /// of the membrane, same side of the band's edge: `fill` gives it the same viscosity).
    #[test]
    fn band_tracker_equals_full_rebuild() {
        for (w, shift, speed) in [
            (2.0, 0.0, 1.0),
            (2.0, 0.0, 0.1),
            (1.0, 0.5, 0.1),
            (1.0, -1.4, 0.1),
            (0.4, 0.492, 0.1),
        ] {
            band_tracker_case(w, shift, speed);
        }
    }

    fn band_tracker_case(w: Real, shift: Real, speed: Real) {
        let mesh = Mesh::icosphere(3, 5.0).unwrap();
        let (mu_c, mu_a) = (5.0 / 3.0, 1.0 / 3.0);
        let mut tracker = BandTracker::default();
        let mut fields: Option<(ViscosityField, ViscosityField)> = None;
        let (mut compared, mut kept) = (0usize, 0usize);
        for step in 0..120u32 {
            let s = step as Real * speed;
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
                    let jitter = 0.004 * speed * (h - h.floor() - 0.5);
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
                let field = || {
                    ViscosityField::new(g, &mesh)
                        .with_half_width(w)
                        .with_shift(shift)
                };
                fields = Some((field(), field()));
            }
            let (full, band) = fields.as_mut().unwrap();
            let o = Vector3::new(origin[0] as Real, origin[1] as Real, origin[2] as Real);
            let local: Vec<Vector3<Real>> = global.iter().map(|x| x - o).collect();
            let (mut a, mut b) = (vec![0.0; g.len()], vec![0.0; g.len()]);
            full.update(&local, mu_c, mu_a, &mut a);
            band.update_tracked(&mut tracker, origin, &local, &global, mu_c, mu_a, &mut b);
            for n in 0..g.len() {
                let (d_full, d_band) = (full.distance()[n], band.distance()[n]);
                let case = format!("w {w}, shift {shift}, speed {speed}, update {step}, node {n}");
                assert_eq!(a[n].to_bits(), b[n].to_bits(), "viscosity, {case}");
                assert_eq!(d_full.is_finite(), d_band.is_finite(), "band, {case}");
                if d_full.to_bits() != d_band.to_bits() {
                    assert!(
                        d_full.signum() == d_band.signum()
                            && (d_full - shift).abs() >= w
                            && (d_band - shift).abs() >= w
                            && (d_full - shift).signum() == (d_band - shift).signum(),
                        "distance, {case}: {d_full} vs {d_band}"
                    );
                    kept += 1;
                }
            }
            compared += full.distance().iter().filter(|d| d.is_finite()).count();
        }
        assert!(
            tracker.full >= (12.0 * speed) as u64 && tracker.incremental >= 60,
            "full {} incremental {}",
            tracker.full,
            tracker.incremental
        );
        assert!(compared > 100_000);
        // The kept-distance path is taken (measured: 14 % of the band's node updates at
        // speed 1, 21 % at 0.1, 53 %, 77 % and 79 % with the narrower Heavisides).
        assert!(kept > compared / 20, "kept {kept} of {compared}");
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
