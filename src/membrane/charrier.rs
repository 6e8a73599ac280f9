//! Membrane forces by finite elements in a common plane (Charrier, Shrivastava & Wu 1989;
//! paper §2.4, eq. 2.16).
//!
//! Each triangle's reference shape is laid into its own plane once (vertex 0 at the origin,
//! edge 0→1 along the first axis), which fixes the linear shape functions `N_i` and their
//! gradients. Every step the deformed triangle is laid the same way into a plane; the two
//! planes are the "common plane" of Charrier et al., in which `F = Σ_i p_i ⊗ ∇N_i` is the
//! 2×2 deformation gradient. The principle of virtual displacements gives the force on node i,
//! `f_i = −A₀ P ∇N_i`: eq. 2.16 with σF⁻ᵀ = P, ∇N_i taken in the reference plane and
//! V_vol = A₀·thickness absorbed in the membrane moduli. Eq. 2.16 as printed is the element's
//! internal nodal load; the force the membrane exerts on its nodes is its negative, which is
//! the sign used here (the inflated-sphere and invariant cases check it). The 2D forces are
//! mapped back to 3D with the deformed plane's basis and summed.
//! The nodal forces are the forces the membrane exerts on its nodes (−∂E/∂x for the elastic
//! part): they are what the immersed boundary method spreads to the fluid.

// `!(x > y)` is used on purpose: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::Real;
use nalgebra::{Matrix2, Vector2, Vector3};

use super::helfrich::{Bending, Helfrich};
use super::laws::{piola, strain_energy, ElementHistory, Law, StepCoefficients};
use super::mesh::{Mesh, NO_NEIGHBOUR};
use super::MembraneError;

/// J below this (relative to the reference area) is treated as a degenerate element.
const J_MIN: Real = 1e-10;

#[allow(non_snake_case)]
#[derive(Clone, Copy, Debug)]
struct Element {
    /// ∇N_i in the reference plane.
    dN: [Vector2<Real>; 3],
    area0: Real,
}

/// An element's deformation in the common plane: the 2×2 deformation gradient F, the signed
/// area ratio J, and the deformed plane's axes e1, e2.
type Deformation = (Matrix2<Real>, Real, Vector3<Real>, Vector3<Real>);

/// A capsule membrane: the reference mesh, the constitutive law, optional bending, the
/// per-element history (viscoelastic laws only) and the scratch buffers of the force kernels.
#[derive(Clone, Debug)]
pub struct Membrane {
    mesh: Mesh,
    law: Law,
    elements: Vec<Element>,
    history: Vec<ElementHistory>,
    history_next: Vec<ElementHistory>,
    bending: Option<Helfrich>,
    tri_normals: Vec<Vector3<Real>>,
    scratch: Vec<Vector3<Real>>,
    /// The three corner forces of each element (scratch of [`Membrane::elastic_forces`]).
    tri_forces: Vec<[Vector3<Real>; 3]>,
    /// For each vertex v, `incidence[incidence_start[v]..incidence_start[v + 1]]` lists the
    /// (element, corner) pairs at v in increasing element order: the order in which the
    /// serial loop over elements added their forces.
    incidence_start: Vec<u32>,
    incidence: Vec<(u32, u8)>,
}

impl Membrane {
    /// `reference` is the stress-free shape. Errors name the offending parameter or element.
    pub fn new(
        reference: Mesh,
        law: Law,
        bending: Option<Bending>,
    ) -> Result<Membrane, MembraneError> {
        law.validate()?;
        let mut elements = Vec::with_capacity(reference.n_triangles());
        for (e, t) in reference.triangles.iter().enumerate() {
            let x = [
                reference.vertices[t[0] as usize],
                reference.vertices[t[1] as usize],
                reference.vertices[t[2] as usize],
            ];
            let (p1, p2, _, _, area2) = lay_flat(&x);
            if !(area2 > 0.0) {
                return Err(MembraneError::InvertedElement {
                    element: e,
                    area_ratio: 0.0,
                });
            }
            // Dm = [p1 p2] (columns); the rows of Dm⁻¹ are ∇N_1, ∇N_2.
            let dm_inv = Matrix2::new(p1.x, p2.x, p1.y, p2.y).try_inverse().ok_or(
                MembraneError::InvertedElement {
                    element: e,
                    area_ratio: 0.0,
                },
            )?;
            let dn1 = Vector2::new(dm_inv[(0, 0)], dm_inv[(0, 1)]);
            let dn2 = Vector2::new(dm_inv[(1, 0)], dm_inv[(1, 1)]);
            elements.push(Element {
                dN: [-dn1 - dn2, dn1, dn2],
                area0: 0.5 * area2,
            });
        }
        let history = if law.has_history() {
            vec![ElementHistory::default(); elements.len()]
        } else {
            Vec::new()
        };
        let bending = match bending {
            Some(b) => Some(Helfrich::new(&reference, b)?),
            None => None,
        };
        let n = reference.n_vertices();
        let nt = reference.n_triangles();
        let (incidence_start, incidence) = reference.corner_incidence();
        Ok(Membrane {
            tri_forces: vec![[Vector3::zeros(); 3]; nt],
            incidence_start,
            incidence,
            history_next: history.clone(),
            history,
            law,
            elements,
            bending,
            tri_normals: vec![Vector3::zeros(); nt],
            scratch: vec![Vector3::zeros(); n],
            mesh: reference,
        })
    }

    /// The reference (stress-free) mesh the elements were laid flat from.
    pub fn reference(&self) -> &Mesh {
        &self.mesh
    }

    pub(crate) fn bending(&self) -> Option<&Helfrich> {
        self.bending.as_ref()
    }

    /// Per-element viscoelastic memory (empty for a purely elastic membrane), for checkpoints.
    pub fn history(&self) -> &[ElementHistory] {
        &self.history
    }

    /// Restores a checkpointed history.
    pub(crate) fn set_history(
        &mut self,
        history: Vec<ElementHistory>,
    ) -> Result<(), MembraneError> {
        if history.len() != self.history.len() {
            return Err(MembraneError::HistoryLength {
                expected: self.history.len(),
                got: history.len(),
            });
        }
        self.history_next.copy_from_slice(&history);
        self.history = history;
        Ok(())
    }

    /// Total nodal force (elastic + viscous + bending) at `positions`, written into `out`.
    /// Advances the viscoelastic history by one step of length `dt` (the previous call's
    /// shape is the start of the step; `dt = 0` is an instantaneous jump for the SLS).
    pub fn forces(
        &mut self,
        positions: &[Vector3<Real>],
        dt: Real,
        out: &mut [Vector3<Real>],
    ) -> Result<(), MembraneError> {
        self.total(positions, dt, true, out)
    }

    /// As [`Membrane::forces`], but the history is left as it was: a pure function of the
    /// state, for tests and for trial evaluations.
    pub fn forces_no_update(
        &mut self,
        positions: &[Vector3<Real>],
        dt: Real,
        out: &mut [Vector3<Real>],
    ) -> Result<(), MembraneError> {
        self.total(positions, dt, false, out)
    }

    fn total(
        &mut self,
        positions: &[Vector3<Real>],
        dt: Real,
        commit: bool,
        out: &mut [Vector3<Real>],
    ) -> Result<(), MembraneError> {
        self.elastic_forces(positions, dt, commit, out)?;
        if let Some(b) = self.bending.as_mut() {
            b.forces(&self.mesh, positions, &mut self.scratch)?;
            for (o, s) in out.iter_mut().zip(&self.scratch) {
                *o += s;
            }
        }
        Ok(())
    }

    /// The bending contribution alone (zero if the membrane has no bending).
    pub fn bending_forces(
        &mut self,
        positions: &[Vector3<Real>],
        out: &mut [Vector3<Real>],
    ) -> Result<(), MembraneError> {
        self.check_lengths(positions, out)?;
        match self.bending.as_mut() {
            Some(b) => b.forces(&self.mesh, positions, out),
            None => {
                out.fill(Vector3::zeros());
                Ok(())
            }
        }
    }

    /// Elastic plus viscous (membrane viscosity) forces of the finite elements.
    /// `commit` advances the history.
    #[allow(non_snake_case)]
    pub(crate) fn elastic_forces(
        &mut self,
        positions: &[Vector3<Real>],
        dt: Real,
        commit: bool,
        out: &mut [Vector3<Real>],
    ) -> Result<(), MembraneError> {
        use rayon::prelude::*;
        self.check_lengths(positions, out)?;
        let coeffs = StepCoefficients::new(&self.law, dt)?;
        let g0 = self.law.g0();
        self.triangle_normals(positions);
        let with_history = !self.history.is_empty();
        // Each element's three corner forces into its own slots (on all threads), then each
        // vertex sums its elements' in increasing element order: the additions of the serial
        // loop over elements, in its order, so the forces are the same bit for bit for any
        // number of threads. An error is the first failing element's, as in that loop.
        let mut tri_forces = std::mem::take(&mut self.tri_forces);
        let mut history_next = std::mem::take(&mut self.history_next);
        let me = &*self;
        let element = |e: usize, f: &mut [Vector3<Real>; 3]| {
            let t = &me.mesh.triangles[e];
            let el = &me.elements[e];
            let (F, J, e1, e2) = me.deformation(e, t, positions)?;
            let F_invT = Matrix2::new(F[(1, 1)], -F[(1, 0)], -F[(0, 1)], F[(0, 0)]) / J;
            let hist = if with_history {
                Some(&me.history[e])
            } else {
                None
            };
            let (P, next) = piola(g0, &coeffs, &F, J, &F_invT, hist);
            for i in 0..3 {
                let fi = -el.area0 * (P * el.dN[i]);
                f[i] = fi.x * e1 + fi.y * e2;
            }
            Ok::<_, MembraneError>(next)
        };
        let first_error = if with_history {
            tri_forces
                .par_iter_mut()
                .zip(history_next.par_iter_mut())
                .enumerate()
                .with_min_len(64)
                .filter_map(|(e, (f, h))| match element(e, f) {
                    Ok(next) => {
                        if let Some(n) = next {
                            *h = n;
                        }
                        None
                    }
                    Err(err) => Some((e, err)),
                })
                .min_by_key(|(e, _)| *e)
        } else {
            tri_forces
                .par_iter_mut()
                .enumerate()
                .with_min_len(64)
                .filter_map(|(e, f)| element(e, f).err().map(|err| (e, err)))
                .min_by_key(|(e, _)| *e)
        };
        let (start, inc) = (&me.incidence_start, &me.incidence);
        if first_error.is_none() {
            let tf = &tri_forces;
            out.par_iter_mut()
                .enumerate()
                .with_min_len(64)
                .for_each(|(v, o)| {
                    let mut acc = Vector3::zeros();
                    for &(e, i) in &inc[start[v] as usize..start[v + 1] as usize] {
                        acc += tf[e as usize][i as usize];
                    }
                    *o = acc;
                });
        }
        self.tri_forces = tri_forces;
        self.history_next = history_next;
        if let Some((_, err)) = first_error {
            return Err(err);
        }
        if commit && with_history {
            std::mem::swap(&mut self.history, &mut self.history_next);
        }
        Ok(())
    }

    /// The neo-Hookean strain energy Σ A₀ W(F) (the viscous part stores no energy).
    #[allow(non_snake_case)]
    pub fn elastic_energy(&mut self, positions: &[Vector3<Real>]) -> Result<Real, MembraneError> {
        if positions.len() != self.mesh.n_vertices() {
            return Err(MembraneError::Length {
                expected: self.mesh.n_vertices(),
                got: positions.len(),
            });
        }
        let g0 = self.law.g0();
        self.triangle_normals(positions);
        let mut energy = 0.0;
        for (e, t) in self.mesh.triangles.iter().enumerate() {
            let el = &self.elements[e];
            let (F, J, _, _) = self.deformation(e, t, positions)?;
            energy += el.area0 * strain_energy(g0, &F, J);
        }
        Ok(energy)
    }

    fn check_lengths(
        &self,
        positions: &[Vector3<Real>],
        out: &[Vector3<Real>],
    ) -> Result<(), MembraneError> {
        let n = self.mesh.n_vertices();
        if positions.len() != n {
            return Err(MembraneError::Length {
                expected: n,
                got: positions.len(),
            });
        }
        if out.len() != n {
            return Err(MembraneError::Length {
                expected: n,
                got: out.len(),
            });
        }
        Ok(())
    }

    fn triangle_normals(&mut self, positions: &[Vector3<Real>]) {
        for (n, t) in self.tri_normals.iter_mut().zip(&self.mesh.triangles) {
            let (a, b, c) = (
                positions[t[0] as usize],
                positions[t[1] as usize],
                positions[t[2] as usize],
            );
            *n = (b - a).cross(&(c - a));
        }
    }

    /// Element `e` (corners `t`) at `positions` in the common plane: the 2×2 deformation
    /// gradient F, the signed area ratio J, and the deformed plane's axes e1, e2 (p0 = 0).
    /// An inverted or degenerate element (J ≤ J_MIN) is an error naming it.
    #[allow(non_snake_case)]
    fn deformation(
        &self,
        e: usize,
        t: &[u32; 3],
        positions: &[Vector3<Real>],
    ) -> Result<Deformation, MembraneError> {
        let el = &self.elements[e];
        let x = [
            positions[t[0] as usize],
            positions[t[1] as usize],
            positions[t[2] as usize],
        ];
        let (p1, p2, e1, e2, area2) = lay_flat(&x);
        let J = self.signed_area_ratio(e, 0.5 * area2 / el.area0);
        if !(J > J_MIN) {
            return Err(MembraneError::InvertedElement {
                element: e,
                area_ratio: J,
            });
        }
        Ok((
            p1 * el.dN[1].transpose() + p2 * el.dN[2].transpose(),
            J,
            e1,
            e2,
        ))
    }

    /// The area ratio J of element `e`, negative when the element is turned over relative to
    /// its edge neighbours (its normal opposes the sum of theirs). Laid flat on its own, a
    /// triangle always has J ≥ 0, so orientation has to come from the surrounding surface;
    /// the sum of three neighbours keeps honest folds below 90° from being flagged.
    fn signed_area_ratio(&self, e: usize, ratio: Real) -> Real {
        let nb = self.mesh.triangle_neighbours(e);
        let mut s = Vector3::zeros();
        for k in nb {
            if k != NO_NEIGHBOUR {
                s += self.tri_normals[k as usize];
            }
        }
        if s.dot(&self.tri_normals[e]) < 0.0 {
            -ratio
        } else {
            ratio
        }
    }
}

/// Lays a triangle into its plane: vertex 0 at the origin, edge 0→1 along the first axis.
/// Returns the 2D positions of vertices 1 and 2, the plane's 3D basis (e1, e2), and twice the
/// area.
#[inline]
fn lay_flat(
    x: &[Vector3<Real>; 3],
) -> (
    Vector2<Real>,
    Vector2<Real>,
    Vector3<Real>,
    Vector3<Real>,
    Real,
) {
    let d1 = x[1] - x[0];
    let d2 = x[2] - x[0];
    let l1 = d1.norm();
    let e1 = d1 / l1;
    let n = d1.cross(&d2);
    let area2 = n.norm();
    let e2 = (n / area2).cross(&e1);
    (
        Vector2::new(l1, 0.0),
        Vector2::new(d2.dot(&e1), d2.dot(&e2)),
        e1,
        e2,
        area2,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stretched(m: &Mesh, s: Real) -> Vec<Vector3<Real>> {
        m.vertices
            .iter()
            .map(|v| Vector3::new(s * v.x, v.y / s.sqrt(), v.z + 0.05 * v.x * v.y))
            .collect()
    }

    #[test]
    fn checkpointed_history_continues_bit_for_bit() {
        let mesh = Mesh::icosphere(2, 1.0).unwrap();
        let law = Law::StandardLinearSolid {
            e_s: 1.0,
            e_m: 3.0,
            mu_s: 2.0,
        };
        let mut a = Membrane::new(mesh.clone(), law, None).unwrap();
        let mut f = vec![Vector3::zeros(); mesh.n_vertices()];
        for n in 1..=5 {
            a.forces(&stretched(&mesh, 1.0 + 0.02 * n as Real), 0.1, &mut f)
                .unwrap();
        }
        // The history serialises; serde_json's text floats may lose the last bit, so the
        // bitwise continuation uses the in-memory copy (a binary format keeps the bits).
        let saved = serde_json::to_string(a.history()).unwrap();
        let parsed: Vec<ElementHistory> = serde_json::from_str(&saved).unwrap();
        for (p, q) in parsed.iter().zip(a.history()) {
            assert!((p.I_G[1] - q.I_G[1]).abs() <= 1e-15 * q.I_G[1].abs());
        }
        let mut b = Membrane::new(mesh.clone(), law, None).unwrap();
        b.set_history(a.history().to_vec()).unwrap();
        let mut g = vec![Vector3::zeros(); mesh.n_vertices()];
        for n in 6..=8 {
            let x = stretched(&mesh, 1.0 + 0.02 * n as Real);
            a.forces(&x, 0.1, &mut f).unwrap();
            b.forces(&x, 0.1, &mut g).unwrap();
            assert!(f == g, "continuation differs");
        }
        assert!(
            Membrane::new(mesh.clone(), Law::NeoHookean { e_s: 1.0 }, None)
                .unwrap()
                .history()
                .is_empty()
        );
    }

    #[test]
    fn no_update_leaves_history_and_total_is_the_sum() {
        let mesh = Mesh::icosphere(2, 1.0).unwrap();
        let law = Law::StandardLinearSolid {
            e_s: 1.0,
            e_m: 3.0,
            mu_s: 2.0,
        };
        let mut m = Membrane::new(mesh.clone(), law, Some(Bending::new(0.1, 0.0))).unwrap();
        let x = stretched(&mesh, 1.1);
        let n = mesh.n_vertices();
        let (mut t, mut e, mut b) = (
            vec![Vector3::zeros(); n],
            vec![Vector3::zeros(); n],
            vec![Vector3::zeros(); n],
        );
        m.forces_no_update(&x, 0.1, &mut t).unwrap();
        assert!(m.history().iter().all(|h| *h == ElementHistory::default()));
        m.elastic_forces(&x, 0.1, false, &mut e).unwrap();
        m.bending_forces(&x, &mut b).unwrap();
        for i in 0..n {
            assert!((t[i] - e[i] - b[i]).norm() < 1e-15);
        }
        m.forces(&x, 0.1, &mut t).unwrap();
        assert!(m.history().iter().any(|h| *h != ElementHistory::default()));
    }

    /// The elements run on all threads and each vertex sums its elements in element order:
    /// the forces and the history are the same bit for bit on one thread and on three, and
    /// equal to the serial element loop written out here.
    #[test]
    #[allow(non_snake_case)]
    fn forces_do_not_depend_on_the_thread_count() {
        let mesh = Mesh::icosphere(3, 1.0).unwrap();
        let law = Law::StandardLinearSolid {
            e_s: 1.0,
            e_m: 3.0,
            mu_s: 2.0,
        };
        let n = mesh.n_vertices();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut m = Membrane::new(mesh.clone(), law, None).unwrap();
                let mut f = vec![Vector3::zeros(); n];
                let mut bits = Vec::new();
                for k in 1..=3 {
                    let mut x = stretched(&mesh, 1.0 + 0.03 * k as Real);
                    for (i, p) in x.iter_mut().enumerate() {
                        p.y += 0.01 * ((i * 7 + k) as Real).sin();
                    }
                    m.forces(&x, 0.1, &mut f).unwrap();
                    bits.extend(f.iter().flat_map(|v| v.iter().map(|c| c.to_bits())));
                }
                (bits, m)
            })
        };
        let (one, m1) = run(1);
        let (three, _) = run(3);
        assert_eq!(one, three);
        // The serial loop of the elements, as the forces were summed before they ran in
        // parallel: out[t[i]] += f_i in element order.
        let mut m = m1.clone();
        let x = stretched(&mesh, 1.2);
        let mut par = vec![Vector3::zeros(); n];
        m.forces_no_update(&x, 0.1, &mut par).unwrap();
        let coeffs = StepCoefficients::new(&m.law, 0.1).unwrap();
        m.triangle_normals(&x);
        let mut ser = vec![Vector3::<Real>::zeros(); n];
        for (e, t) in m.mesh.triangles.iter().enumerate() {
            let el = &m.elements[e];
            let (F, J, e1, e2) = m.deformation(e, t, &x).unwrap();
            let F_invT = Matrix2::new(F[(1, 1)], -F[(1, 0)], -F[(0, 1)], F[(0, 0)]) / J;
            let (P, _) = piola(m.law.g0(), &coeffs, &F, J, &F_invT, Some(&m.history[e]));
            for i in 0..3 {
                let f = -el.area0 * (P * el.dN[i]);
                ser[t[i] as usize] += f.x * e1 + f.y * e2;
            }
        }
        let b = |v: &[Vector3<Real>]| -> Vec<u64> {
            v.iter()
                .flat_map(|x| x.iter().map(|c| c.to_bits()))
                .collect()
        };
        assert_eq!(b(&par), b(&ser));
    }

    #[test]
    fn bad_parameters_are_named() {
        let mesh = Mesh::icosphere(1, 1.0).unwrap();
        let e = Membrane::new(
            mesh.clone(),
            Law::NeoHookean { e_s: 1.0 },
            Some(Bending::new(0.0, 0.0)),
        )
        .unwrap_err();
        assert!(e.to_string().contains("E_B"), "{e}");
        let mut m = Membrane::new(
            mesh.clone(),
            Law::KelvinVoigt {
                e_s: 1.0,
                mu_s: 1.0,
            },
            None,
        )
        .unwrap();
        let mut f = vec![Vector3::zeros(); mesh.n_vertices()];
        let e = m.forces(&mesh.vertices, 0.0, &mut f).unwrap_err();
        assert!(e.to_string().contains("dt"), "{e}");
        let e = m.forces(&mesh.vertices[1..], 0.1, &mut f).unwrap_err();
        assert!(matches!(e, MembraneError::Length { .. }));
        let mut x = mesh.vertices.clone();
        x[5] = Vector3::new(Real::NAN, 0.0, 0.0);
        let e = m.forces(&x, 0.1, &mut f).unwrap_err();
        assert!(matches!(e, MembraneError::InvertedElement { .. }), "{e}");
    }
}
