//! One fluid–structure step, in the paper's order (§2.2–2.5):
//!
//! 1. interpolate the fluid velocity to the membrane nodes (eq. 2.6);
//! 2. move the nodes by forward Euler, dt = 1 (eq. 2.7);
//! 3. membrane forces: elastic/viscoelastic (eqs. 2.11–2.16) and bending when present
//!    (eqs. 2.17–2.21);
//! 4. spread them to the lattice force field (eq. 2.8);
//! 5. when V ≠ 1, rebuild the viscosity field from the smoothed Heaviside (eqs. 2.9–2.10);
//! 6. one lattice Boltzmann step with that force and viscosity (eqs. 2.1–2.3).
//!
//! This is the one place where the fluid, the membrane and the immersed boundary meet. The
//! immersed-boundary work is done on a box of nodes around the membrane (a `Window`, with
//! periodic wrap in x and z): the velocity is formed only there, the force field is cleared
//! and filled only there, and the viscosity field is rebuilt only there, so the cost of steps
//! 1–5 scales with the capsule, not with the lattice. Interpolation uses u = (j + F/2)/ρ with
//! the force spread in the previous step.

use crate::ibm::{self, Cosine4, Grid, Peskin4, Roma3};
use crate::lbm::{rate_of_viscosity, Lattice};
use crate::membrane::{Membrane, MembraneError, Mesh};
use crate::viscosity::{BandTracker, Contrast, ViscosityField, BAND};
use crate::Real;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Which immersed-boundary delta kernel of [`crate::ibm`] a run uses (the kernels themselves
/// are types there).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum KernelChoice {
    /// The paper's 4-point cosine kernel (eq. 2.5).
    Cosine,
    /// Peskin's standard 4-point kernel.
    Peskin4,
    /// Roma, Peskin & Berger's 3-point kernel (support 3 spacings instead of 4): not the
    /// paper's; offered to measure how the kernel's width enters the capsule's answers.
    Roma3,
}

impl KernelChoice {
    /// The kernel's support in lattice spacings ([`ibm::DeltaKernel::SUPPORT`] of its type).
    pub fn support(self) -> usize {
        use ibm::DeltaKernel;
        match self {
            KernelChoice::Cosine => Cosine4::SUPPORT,
            KernelChoice::Peskin4 => Peskin4::SUPPORT,
            KernelChoice::Roma3 => Roma3::SUPPORT,
        }
    }
}

/// A box of lattice nodes: `origin` may be negative or past the end (it wraps periodically in
/// x and z); in y it is clipped to the walls.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct Window {
    pub(crate) origin: [i64; 3],
    pub size: [usize; 3],
}

impl Window {
    /// The nodes within `margin` of the bounding box of `points`, clipped to [0, ny) in y.
    pub fn around(
        points: &[Vector3<Real>],
        margin: Real,
        dims: [usize; 3],
    ) -> Result<Window, CouplingError> {
        let mut lo = [Real::INFINITY; 3];
        let mut hi = [Real::NEG_INFINITY; 3];
        for p in points {
            for d in 0..3 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
        let mut origin = [0i64; 3];
        let mut size = [0usize; 3];
        for d in 0..3 {
            if !(lo[d].is_finite() && hi[d].is_finite()) {
                return Err(CouplingError::NonFinite);
            }
            let mut a = (lo[d] - margin).floor() as i64;
            let mut b = (hi[d] + margin).ceil() as i64;
            if d == 1 {
                a = a.max(0);
                b = b.min(dims[1] as i64 - 1);
            }
            let n = (b - a + 1).max(0) as usize;
            if n > dims[d] {
                return Err(CouplingError::TooLarge {
                    axis: d,
                    extent: n,
                    lattice: dims[d],
                });
            }
            origin[d] = a;
            size[d] = n;
        }
        Ok(Window { origin, size })
    }

    pub fn len(&self) -> usize {
        self.size[0] * self.size[1] * self.size[2]
    }

    /// The plain grid of the box, for the immersed-boundary operators.
    pub fn grid(&self) -> Grid {
        Grid::new(self.size[0], self.size[1], self.size[2], [false; 3])
    }

    /// Calls `f(local index, lattice cell)` for every node of the box, x fastest.
    pub fn for_each(&self, dims: [usize; 3], mut f: impl FnMut(usize, usize)) {
        let mut o = 0;
        for k in 0..self.size[2] {
            let z = (self.origin[2] + k as i64).rem_euclid(dims[2] as i64) as usize;
            for j in 0..self.size[1] {
                let y = (self.origin[1] + j as i64).rem_euclid(dims[1] as i64) as usize;
                let row = dims[0] * (y + dims[1] * z);
                // The row wraps by comparison, not division (the box is at most nx wide).
                let mut x = self.origin[0].rem_euclid(dims[0] as i64) as usize;
                for _ in 0..self.size[0] {
                    f(o, row + x);
                    o += 1;
                    x += 1;
                    if x == dims[0] {
                        x = 0;
                    }
                }
            }
        }
    }

    /// [`Window::for_each`] restricted to lattice plane `z`: `f(local index, cell within the
    /// plane)` for the box's nodes in that plane (none when the box misses it), x fastest.
    pub fn for_each_in_plane(&self, dims: [usize; 3], z: usize, mut f: impl FnMut(usize, usize)) {
        let o = self.origin[2].rem_euclid(dims[2] as i64) as usize;
        let k = (z + dims[2] - o) % dims[2];
        if k >= self.size[2] {
            return;
        }
        let mut l = k * self.size[0] * self.size[1];
        for j in 0..self.size[1] {
            let y = (self.origin[1] + j as i64).rem_euclid(dims[1] as i64) as usize;
            let row = dims[0] * y;
            let mut x = self.origin[0].rem_euclid(dims[0] as i64) as usize;
            for _ in 0..self.size[0] {
                f(l, row + x);
                l += 1;
                x += 1;
                if x == dims[0] {
                    x = 0;
                }
            }
        }
    }

    /// [`Window::covers_row`] as a function of (y, z), with the box's wrapped origin computed
    /// once and no division per row (what marking the lattice's rows calls ny·nz times).
    pub fn row_cover(&self, dims: [usize; 3]) -> impl Fn(usize, usize) -> bool {
        let o = [1, 2].map(|d| self.origin[d].rem_euclid(dims[d] as i64) as usize);
        let (sy, sz, ny, nz) = (self.size[1], self.size[2], dims[1], dims[2]);
        // (v + n − o) mod n for v, o in [0, n), by comparison.
        let off = |v: usize, o: usize, n: usize| if v >= o { v - o } else { v + n - o };
        move |y, z| off(y, o[0], ny) < sy && off(z, o[1], nz) < sz
    }

    /// Does the box cover row (y, z) of a lattice of `dims` (with the periodic wrap in z)? The
    /// reference [`Window::row_cover`] is tested against.
    #[cfg(test)]
    pub(crate) fn covers_row(&self, y: usize, z: usize, dims: [usize; 3]) -> bool {
        let inside = |v: usize, d: usize| {
            let o = self.origin[d].rem_euclid(dims[d] as i64) as usize;
            (v + dims[d] - o) % dims[d] < self.size[d]
        };
        inside(y, 1) && inside(z, 2)
    }

    fn origin_vec(&self) -> Vector3<Real> {
        Vector3::new(
            self.origin[0] as Real,
            self.origin[1] as Real,
            self.origin[2] as Real,
        )
    }
}

/// What can stop a coupled step.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum CouplingError {
    /// The membrane forces could not be computed (an inverted element, a failed fit).
    #[error("membrane: {0}")]
    Membrane(#[from] MembraneError),
    /// A node position is NaN or infinite, so the kernel's box cannot be placed.
    #[error("a membrane node position is not finite")]
    NonFinite,
    /// The capsule with the kernel's support around it is wider than the lattice.
    #[error(
        "the capsule spans {extent} nodes along axis {axis}, more than the lattice's {lattice}"
    )]
    TooLarge {
        /// The axis (0 = x, 1 = y, 2 = z).
        axis: usize,
        /// Nodes the capsule's box spans along it.
        extent: usize,
        /// Nodes of the lattice along it.
        lattice: usize,
    },
}

/// The capsule: its membrane model and the state of its nodes.
#[derive(Clone, Debug)]
pub struct Capsule {
    /// The membrane model: reference mesh, constitutive law, bending, viscoelastic history.
    pub membrane: Membrane,
    /// Node positions in lattice coordinates (node (i, j, k) of the lattice sits at (i, j, k)).
    pub positions: Vec<Vector3<Real>>,
    /// Velocities interpolated in the last step (eq. 2.6).
    pub(crate) velocities: Vec<Vector3<Real>>,
    /// Nodal forces of the last step (what was spread).
    pub forces: Vec<Vector3<Real>>,
}

impl Capsule {
    pub(crate) fn new(membrane: Membrane, positions: Vec<Vector3<Real>>) -> Capsule {
        let n = positions.len();
        Capsule {
            membrane,
            positions,
            velocities: vec![Vector3::zeros(); n],
            forces: vec![Vector3::zeros(); n],
        }
    }
}

/// The viscosity contrast: only built when V ≠ 1.
#[derive(Clone, Debug)]
struct ViscosityCoupling {
    /// μ_c, μ_a and the Heaviside's half width and shift (eqs. 2.9–2.10; the paper's 2 and 0).
    contrast: Contrast,
    s_outer: Real,
    mesh: Mesh,
    field: Option<ViscosityField>,
    mu: Vec<Real>,
    /// Node positions relative to the box origin (scratch).
    local: Vec<Vector3<Real>>,
    window: Option<Window>,
    /// Rebuild only when a node has moved more than this since the last rebuild (0: every
    /// step).
    rebuild_tolerance: Real,
    /// Node positions at the last rebuild (kept only when `rebuild_tolerance > 0`).
    reference: Option<Vec<Vector3<Real>>>,
    rebuilds: u64,
    /// The band of the incremental rebuild; `None`: every rebuild recomputes the band from
    /// all triangles ([`ViscosityField::update`]). Both give the same field.
    tracker: Option<BandTracker>,
}

/// Margin of the interpolation/spreading box: the kernel's half support plus one node for
/// the move of this step.
const IB_MARGIN: Real = 3.0;

/// The state of the coupling between steps and its scratch memory.
#[derive(Clone, Debug)]
pub struct Coupling {
    kernel: KernelChoice,
    dims: [usize; 3],
    local: Vec<Vector3<Real>>,
    u_box: [Vec<Real>; 3],
    /// The box nodes in the kernel's support of some membrane node (scratch).
    support: Vec<bool>,
    f_box: [Vec<Real>; 3],
    /// Where the lattice's force field is non-zero (the box of the last spreading).
    force_window: Option<Window>,
    visc: Option<ViscosityCoupling>,
    /// The kernel stencils of the last spreading, with the positions and box they were
    /// computed for: the next interpolation is at the same positions (nothing moves the nodes
    /// between eq. 2.8 of one step and eq. 2.6 of the next), so it reuses them when the
    /// positions are the same bit for bit.
    stencils: ibm::Stencils,
    stencil_key: Option<(Window, Vec<Vector3<Real>>)>,
}

impl Coupling {
    /// `viscosity`: `Some` (μ_c, μ_a kinematic, lattice units, and the Heaviside's half width
    /// and shift) when the inner and outer viscosities differ; `mesh` gives the connectivity for the
    /// signed distance.
    pub fn new(
        kernel: KernelChoice,
        dims: [usize; 3],
        mesh: &Mesh,
        viscosity: Option<Contrast>,
        viscosity_rebuild: Real,
    ) -> Coupling {
        let n = mesh.n_vertices();
        Coupling {
            kernel,
            dims,
            local: vec![Vector3::zeros(); n],
            u_box: Default::default(),
            support: Vec::new(),
            f_box: Default::default(),
            force_window: None,
            stencils: ibm::Stencils::default(),
            stencil_key: None,
            visc: viscosity.map(|c| ViscosityCoupling {
                contrast: c,
                s_outer: rate_of_viscosity(c.mu_a),
                mesh: mesh.clone(),
                field: None,
                mu: Vec::new(),
                local: Vec::with_capacity(n),
                window: None,
                rebuild_tolerance: viscosity_rebuild,
                reference: None,
                rebuilds: 0,
                tracker: Some(BandTracker::default()),
            }),
        }
    }

    pub(crate) fn force_window(&self) -> Option<Window> {
        self.force_window
    }

    /// One coupled step (the module docs give the order).
    pub fn step(
        &mut self,
        lattice: &mut Lattice,
        capsule: &mut Capsule,
    ) -> Result<(), CouplingError> {
        self.couple(lattice, capsule)?;
        lattice.step();
        Ok(())
    }

    /// Steps 1–5 of a coupled step: everything but the lattice step.
    pub fn couple(
        &mut self,
        lattice: &mut Lattice,
        capsule: &mut Capsule,
    ) -> Result<(), CouplingError> {
        self.interpolate(lattice, capsule)?;
        self.move_nodes(capsule);
        capsule
            .membrane
            .forces(&capsule.positions, 1.0, &mut capsule.forces)?;
        self.spread(lattice, capsule)?;
        self.viscosity(lattice, &capsule.positions)
    }

    /// Eq. 2.7 with dt = 1: x += u.
    pub fn move_nodes(&self, capsule: &mut Capsule) {
        for (x, u) in capsule.positions.iter_mut().zip(&capsule.velocities) {
            *x += u;
        }
    }

    /// The kernel stencils of the nodes at `positions` on box `w`: kept from the last call
    /// when the box and the positions are the same bit for bit, computed otherwise.
    fn stencils_at(&mut self, w: &Window, positions: &[Vector3<Real>]) {
        let same = |(kw, kp): &(Window, Vec<Vector3<Real>>)| {
            kw == w
                && kp.len() == positions.len()
                && kp
                    .iter()
                    .zip(positions)
                    .all(|(a, b)| (0..3).all(|d| a[d].to_bits() == b[d].to_bits()))
        };
        if self.stencil_key.as_ref().is_some_and(same) {
            return;
        }
        let o = w.origin_vec();
        for (l, x) in self.local.iter_mut().zip(positions) {
            *l = x - o;
        }
        let g = w.grid();
        match self.kernel {
            KernelChoice::Cosine => self.stencils.compute::<Cosine4>(&g, &self.local),
            KernelChoice::Peskin4 => self.stencils.compute::<Peskin4>(&g, &self.local),
            KernelChoice::Roma3 => self.stencils.compute::<Roma3>(&g, &self.local),
        }
        match &mut self.stencil_key {
            Some((kw, kp)) if kp.len() == positions.len() => {
                *kw = *w;
                kp.copy_from_slice(positions);
            }
            key => *key = Some((*w, positions.to_vec())),
        }
    }

    /// Eq. 2.6 on the box around the membrane.
    pub fn interpolate(
        &mut self,
        lattice: &Lattice,
        capsule: &mut Capsule,
    ) -> Result<(), CouplingError> {
        let w = Window::around(&capsule.positions, IB_MARGIN, self.dims)?;
        for c in self.u_box.iter_mut() {
            c.resize(w.len(), 0.0);
        }
        self.stencils_at(&w, &capsule.positions);
        // The velocity is formed only where the kernel reads it.
        self.support.clear();
        self.support.resize(w.len(), false);
        self.stencils.mark_support(&mut self.support);
        {
            let [ux, uy, uz] = &mut self.u_box;
            lattice.velocity_box_masked(w.origin, w.size, &self.support, [ux, uy, uz]);
        }
        let u = [&self.u_box[0][..], &self.u_box[1][..], &self.u_box[2][..]];
        self.stencils.interpolate(u, &mut capsule.velocities);
        Ok(())
    }

    /// Eq. 2.8: clears the previous box of the lattice force field and spreads the nodal forces
    /// into the new one. The lattice's z-planes are independent: each task clears and fills
    /// its own, so the field does not depend on the number of threads.
    pub fn spread(
        &mut self,
        lattice: &mut Lattice,
        capsule: &Capsule,
    ) -> Result<(), CouplingError> {
        use rayon::prelude::*;
        let w = Window::around(&capsule.positions, IB_MARGIN, self.dims)?;
        let dims = self.dims;
        for c in self.f_box.iter_mut() {
            c.resize(w.len(), 0.0);
        }
        self.stencils_at(&w, &capsule.positions);
        {
            let [fx, fy, fz] = &mut self.f_box;
            self.stencils.spread_zeroed(&capsule.forces, [fx, fy, fz]);
        }
        let fb = &self.f_box;
        let old = self.force_window;
        let plane = dims[0] * dims[1];
        let [gx, gy, gz] = lattice.force_mut();
        gx.par_chunks_mut(plane)
            .zip(gy.par_chunks_mut(plane))
            .zip(gz.par_chunks_mut(plane))
            .enumerate()
            .for_each(|(z, ((gx, gy), gz))| {
                let mut field = [gx, gy, gz];
                if let Some(old) = old {
                    old.for_each_in_plane(dims, z, |_, c| {
                        for f in field.iter_mut() {
                            f[c] = 0.0;
                        }
                    });
                }
                w.for_each_in_plane(dims, z, |l, c| {
                    for d in 0..3 {
                        field[d][c] += fb[d][l];
                    }
                });
            });
        lattice.set_force_rows(w.row_cover(dims));
        self.force_window = Some(w);
        Ok(())
    }

    /// Eqs. 2.9–2.10 on the box around the membrane (nothing when V = 1).
    pub fn viscosity(
        &mut self,
        lattice: &mut Lattice,
        positions: &[Vector3<Real>],
    ) -> Result<(), CouplingError> {
        let Some(v) = self.visc.as_mut() else {
            return Ok(());
        };
        if let Some(r) = &v.reference {
            let tol2 = v.rebuild_tolerance * v.rebuild_tolerance;
            if positions
                .iter()
                .zip(r)
                .all(|(x, x0)| (x - x0).norm_squared() <= tol2)
            {
                return Ok(());
            }
        }
        self.rebuild_viscosity(lattice, positions)
    }

    /// Eqs. 2.9–2.10 for the membrane at `positions`, unconditionally. The box has a margin of
    /// 2 nodes beyond the Heaviside band, so a field kept while nodes move by up to the
    /// rebuild tolerance (≤ 1) still covers the membrane.
    fn rebuild_viscosity(
        &mut self,
        lattice: &mut Lattice,
        positions: &[Vector3<Real>],
    ) -> Result<(), CouplingError> {
        let Some(v) = self.visc.as_mut() else {
            return Ok(());
        };
        v.rebuilds += 1;
        if v.rebuild_tolerance > 0.0 {
            match &mut v.reference {
                Some(r) => r.copy_from_slice(positions),
                None => v.reference = Some(positions.to_vec()),
            }
        }
        let w = Window::around(positions, BAND + 2.0, self.dims)?;
        let dims = self.dims;
        let s_field = lattice.s_nu_field_mut();
        if let Some(old) = v.window {
            let s = v.s_outer;
            old.for_each(dims, |_, c| s_field[c] = s);
        }
        let g = w.grid();
        if v.field.as_ref().map(|f| *f.grid()) != Some(g) {
            v.field = Some(ViscosityField::new(g, &v.mesh).with_contrast(&v.contrast));
        }
        v.mu.clear();
        let Contrast { mu_c, mu_a, .. } = v.contrast;
        v.mu.resize(w.len(), mu_a);
        let o = w.origin_vec();
        v.local.clear();
        v.local.extend(positions.iter().map(|x| x - o));
        let field = v.field.as_mut().expect("built above");
        match &mut v.tracker {
            Some(t) => {
                field.update_tracked(t, w.origin, &v.local, positions, mu_c, mu_a, &mut v.mu)
            }
            None => field.update(&v.local, mu_c, mu_a, &mut v.mu),
        }
        let mu = &v.mu;
        w.for_each(dims, |l, c| s_field[c] = rate_of_viscosity(mu[l]));
        v.window = Some(w);
        // Outside the box every node holds the outer rate: when that is the lattice's uniform
        // rate bit for bit, the sweep need not read the field on the rows the box misses.
        if v.s_outer.to_bits() == lattice.s_nu().to_bits() {
            lattice.set_s_nu_rows(w.row_cover(dims));
        }
        Ok(())
    }

    /// Node positions of the last viscosity rebuild, when the field is kept between rebuilds
    /// (for a checkpoint).
    pub(crate) fn viscosity_reference(&self) -> Option<&[Vector3<Real>]> {
        self.visc.as_ref().and_then(|v| v.reference.as_deref())
    }

    /// Chooses how the viscosity field is rebuilt: `true` (the default) recomputes the signed
    /// distance only on the band, from the triangles that can be closest to each node
    /// ([`BandTracker`]); `false` from every triangle near the membrane each time. The field
    /// is the same; the equivalence test runs both.
    pub fn set_incremental_viscosity(&mut self, on: bool) {
        if let Some(v) = self.visc.as_mut() {
            v.tracker = on.then(BandTracker::default);
        }
    }

    /// Full passes and incremental updates of the band tracker so far ((0, 0) without one).
    pub fn viscosity_passes(&self) -> (u64, u64) {
        self.visc
            .as_ref()
            .and_then(|v| v.tracker.as_ref())
            .map_or((0, 0), |t| (t.full, t.incremental))
    }

    /// Viscosity rebuilds so far (0 when V = 1).
    pub fn viscosity_rebuilds(&self) -> u64 {
        self.visc.as_ref().map_or(0, |v| v.rebuilds)
    }

    /// Restores the viscosity field after a checkpoint: rebuilt from the positions of the
    /// last rebuild, so the kept field is the one the uninterrupted run has; `rebuilds` is
    /// restored as counted.
    pub(crate) fn restore_viscosity(
        &mut self,
        lattice: &mut Lattice,
        reference: Option<&[Vector3<Real>]>,
        rebuilds: u64,
    ) -> Result<(), CouplingError> {
        if let Some(r) = reference {
            self.rebuild_viscosity(lattice, r)?;
        }
        if let Some(v) = self.visc.as_mut() {
            v.rebuilds = rebuilds;
        }
        Ok(())
    }

    /// Restores the box of the force field after a checkpoint (the lattice's force field
    /// values are restored by the caller; this marks the rows they lie on).
    pub(crate) fn set_force_window(&mut self, lattice: &mut Lattice, w: Option<Window>) {
        let dims = self.dims;
        if let Some(w) = w {
            lattice.set_force_rows(w.row_cover(dims));
        }
        self.force_window = w;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The division-free row test and the per-plane walk visit exactly what the plain ones
    /// do, for boxes that wrap in x and z (origin negative or past the end) and that do not.
    #[test]
    fn row_cover_and_plane_walk_match_the_plain_ones() {
        let dims = [9, 7, 6];
        for origin in [[-3, 0, -2], [5, 2, 4], [0, 1, 0], [8, 3, 5]] {
            for size in [[4, 3, 2], [9, 7, 6], [1, 1, 1], [6, 4, 5]] {
                let w = Window { origin, size };
                let f = w.row_cover(dims);
                for z in 0..dims[2] {
                    for y in 0..dims[1] {
                        assert_eq!(f(y, z), w.covers_row(y, z, dims), "{w:?} y {y} z {z}");
                    }
                }
                let mut plain = Vec::new();
                w.for_each(dims, |l, c| plain.push((l, c)));
                let mut planes = Vec::new();
                for z in 0..dims[2] {
                    w.for_each_in_plane(dims, z, |l, c| {
                        planes.push((l, c + z * dims[0] * dims[1]))
                    });
                }
                plain.sort();
                planes.sort();
                assert_eq!(plain, planes, "{w:?}");
            }
        }
    }
}
