//! The marker shell of the mobility studies ([`super::hydrodynamic_radius`],
//! [`super::moment_radii`]): the capsule's icosphere held in a fully periodic box, a fixed
//! marker force spread once into the lattice's force field (eq. 2.8), and the velocities
//! interpolated back at the markers (eq. 2.6, u = (j + F/2)/ρ) until they stop changing.

use crate::coupling::Window;
use crate::ibm::{self, DeltaKernel, Grid};
use crate::lbm::Lattice;
use crate::membrane::Mesh;
use crate::Real;
use nalgebra::Vector3;

/// Steps between convergence checks.
pub(crate) const CHECK_EVERY: u64 = 100;
/// Converged when the measured quantity changes by less than this (relative) over one check
/// interval, three times in a row. The approach is geometric with the box's viscous time
/// L²/(4π²ν) (≤ 320 steps at L = 64, τ = 1.5), so the change left is ≲ 3.2× this.
pub(crate) const TOL: Real = 1e-7;
/// Give up after this many steps.
pub(crate) const MAX_STEPS: u64 = 200_000;

/// The area each vertex stands for: a third of its triangles' areas.
pub(crate) fn vertex_areas(mesh: &Mesh) -> Vec<Real> {
    let mut a = vec![0.0; mesh.n_vertices()];
    for t in &mesh.triangles {
        let [p, q, r] = t.map(|i| mesh.vertices[i as usize]);
        let area = 0.5 * (q - p).cross(&(r - p)).norm();
        for i in t {
            a[*i as usize] += area / 3.0;
        }
    }
    a
}

/// An icosphere of markers at a fixed place in a periodic box of side `l`, and the lattice
/// window its kernel reaches.
pub(crate) struct Shell {
    /// The icosphere about its own centre (the markers' offsets from the centre).
    pub mesh: Mesh,
    /// The area each marker stands for, and their sum.
    pub areas: Vec<Real>,
    pub total_area: Real,
    /// Mean edge of the mesh (lattice units).
    pub mean_edge: Real,
    /// The box position of the icosphere's centre.
    centre: Vector3<Real>,
    l: usize,
    window: Window,
    grid: Grid,
    local: Vec<Vector3<Real>>,
    u_box: [Vec<Real>; 3],
}

impl Shell {
    /// The level-`level` icosphere of radius `a` centred `offset` from the box's central node.
    pub fn new(level: u32, a: Real, l: usize, offset: [Real; 3]) -> Result<Shell, String> {
        let mesh = Mesh::icosphere(level, a).map_err(|e| e.to_string())?;
        let h = l as Real / 2.0;
        let centre = Vector3::new(h + offset[0], h + offset[1], h + offset[2]);
        let markers: Vec<Vector3<Real>> = mesh.vertices.iter().map(|v| v + centre).collect();
        let mut edge_sum = 0.0;
        for t in &mesh.triangles {
            for k in 0..3 {
                let (p, q) = (t[k] as usize, t[(k + 1) % 3] as usize);
                edge_sum += (mesh.vertices[p] - mesh.vertices[q]).norm();
            }
        }
        let mean_edge = edge_sum / (3 * mesh.triangles.len()) as Real;
        let areas = vertex_areas(&mesh);
        let total_area = areas.iter().sum();
        let window = Window::around(&markers, 3.0, [l, l, l]).map_err(|e| e.to_string())?;
        let o = Vector3::new(
            window.origin[0] as Real,
            window.origin[1] as Real,
            window.origin[2] as Real,
        );
        let local = markers.iter().map(|x| x - o).collect();
        let n = window.len();
        Ok(Shell {
            mesh,
            areas,
            total_area,
            mean_edge,
            centre,
            l,
            grid: window.grid(),
            window,
            local,
            u_box: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
        })
    }

    /// The markers' positions in the box.
    pub fn markers(&self) -> Vec<Vector3<Real>> {
        self.mesh.vertices.iter().map(|v| v + self.centre).collect()
    }

    /// Spreads `forces` (one per marker) with kernel `K` and adds them to the lattice's force
    /// field.
    pub fn add_forces<K: DeltaKernel>(&self, lat: &mut Lattice, forces: &[Vector3<Real>]) {
        let n = self.window.len();
        let mut f: [Vec<Real>; 3] = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        {
            let [fx, fy, fz] = &mut f;
            ibm::spread::<K>(&self.grid, &self.local, forces, [fx, fy, fz]);
        }
        let field = lat.force_mut();
        self.window.for_each([self.l; 3], |li, c| {
            field[0][c] += f[0][li];
            field[1][c] += f[1][li];
            field[2][c] += f[2][li];
        });
    }

    /// The velocities the markers would move with (eq. 2.6), interpolated with kernel `K`.
    pub fn velocities<K: DeltaKernel>(&mut self, lat: &Lattice, vel: &mut [Vector3<Real>]) {
        {
            let [ux, uy, uz] = &mut self.u_box;
            lat.velocity_box(self.window.origin, self.window.size, [ux, uy, uz]);
        }
        let u = [&self.u_box[0][..], &self.u_box[1][..], &self.u_box[2][..]];
        ibm::interpolate::<K>(&self.grid, u, &self.local, vel);
    }
}

/// Steps `lat` until `measure` (called every [`CHECK_EVERY`] steps) changes by less than
/// [`TOL`] relative, three checks in a row. Returns the steps run and the last relative
/// change, or the error of `measure`, or `Err` naming the last change after [`MAX_STEPS`].
pub(crate) fn run_until_steady(
    lat: &mut Lattice,
    mut measure: impl FnMut(&Lattice, u64) -> Result<Real, String>,
) -> Result<(u64, Real), String> {
    let (mut prev, mut calm, mut steps, mut last_change) = (Real::NAN, 0, 0u64, Real::INFINITY);
    while steps < MAX_STEPS {
        lat.step();
        steps += 1;
        if steps % CHECK_EVERY != 0 {
            continue;
        }
        let m = measure(lat, steps)?;
        if !m.is_finite() {
            return Err(format!("diverged at step {steps}"));
        }
        last_change = ((m - prev) / m).abs();
        prev = m;
        if last_change < TOL {
            calm += 1;
            if calm >= 3 {
                return Ok((steps, last_change));
            }
        } else {
            calm = 0;
        }
    }
    Err(format!(
        "not converged in {MAX_STEPS} steps (relative change {last_change:e})"
    ))
}
