#!/usr/bin/env python3
"""The continuum references of the split loads at a viscosity ratio, from Lamb's solution.

Usage: python3 reports/normal_mobility/lamb.py   (needs sympy; about 10 s)

A spherical interface of radius 1, viscosity lambda inside and 1 outside, velocity
continuous, loaded with a traction jump f (sigma_out.n - sigma_in.n + f = 0). The l = 2
solution driven by the strain E = e_x e_y + e_y e_x is, with the regular and decaying Stokes
solutions of that symmetry,

    inside   u = A E.x + B (5 r^2 E.x - 2 (x.E.x) x),            p = 21 lambda B x.E.x
    outside  u = C (2 E.x / r^5 - 5 (x.E.x) x / r^7) + D (x.E.x) x / r^5,  p = 2 D x.E.x / r^5

(both checked to satisfy Stokes and continuity by construction: the potential dipole and
the stresslet outside, the l = 2 pair inside). The four constants come from the velocity and
traction conditions at six rational points of the unit sphere; the script prints u.n / Y at
the interface (Y = n.E.n) for the three loads:

    normal      f = 5 (n.E.n) n              50 (l+1) / ((2l+3)(19l+16))   (5 m_2; 4/7 at l = 1)
    tangential  f = 5 (E.n - (n.E.n) n)      15 (3l+2) / ((2l+3)(19l+16))   (3/7 at l = 1)
    strain      f = 5 E.n                    5 / (2l+3)                     (1 at l = 1)

with l the viscosity ratio. src/app/moment_radii.rs uses the first two (drop_mobility_l2,
drop_tangential_l2); the first is also Rallison's (1980) drop relaxation rate over the l = 2
restoring traction.
"""
import sympy as sp

x, y, z = sp.symbols("x y z", real=True)
lam = sp.symbols("lambda", positive=True)
X = sp.Matrix([x, y, z])
r2 = x**2 + y**2 + z**2
r = sp.sqrt(r2)
E = sp.Matrix([[0, 1, 0], [1, 0, 0], [0, 0, 0]])
xEx = (X.T * E * X)[0]
Ex = E * X
A, B, C, D = sp.symbols("A B C D")
u_in = A * Ex + B * (5 * r2 * Ex - 2 * xEx * X)
p_in = 21 * B * lam * xEx
u_out = C * (2 * Ex / r**5 - 5 * xEx * X / r**7) + D * xEx * X / r**5
p_out = 2 * D * xEx / r**5


def laplacian(v):
    return sp.Matrix([sum(sp.diff(c, s, 2) for s in (x, y, z)) for c in v])


def grad(f):
    return sp.Matrix([sp.diff(f, s) for s in (x, y, z)])


def div(v):
    return sum(sp.diff(v[i], s) for i, s in enumerate((x, y, z)))


# Stokes and continuity, checked at a point off the sphere (they hold identically).
probe = {x: sp.Rational(3, 2), y: sp.Rational(-1, 3), z: sp.Rational(2, 5)}
for u, p, mu in [(u_in, p_in, lam), (u_out, p_out, 1)]:
    assert sp.simplify((mu * laplacian(u) - grad(p)).subs(probe)) == sp.zeros(3, 1)
    assert sp.simplify(div(u).subs(probe)) == 0


def stress(u, p, mu):
    J = u.jacobian([x, y, z])
    return -p * sp.eye(3) + mu * (J + J.T)


S_in, S_out = stress(u_in, p_in, lam), stress(u_out, p_out, 1)
R = sp.Rational
points = [(R(2, 3), R(1, 3), R(2, 3)), (R(2, 7), R(3, 7), R(6, 7)), (R(1, 9), R(4, 9), R(8, 9)),
          (R(6, 11), R(6, 11), R(7, 11)), (R(2, 3), R(-2, 3), R(1, 3)), (R(3, 7), R(-6, 7), R(2, 7))]
for name in ["normal", "tangential", "strain"]:
    eqs = []
    for pt in points:
        s = {x: pt[0], y: pt[1], z: pt[2]}
        n = sp.Matrix(pt)
        Y = xEx.subs(s)
        En = Ex.subs(s)
        f = {"normal": 5 * Y * n, "tangential": 5 * (En - Y * n), "strain": 5 * En}[name]
        eqs += list((u_in - u_out).subs(s)) + list((S_out * n - S_in * n).subs(s) + f)
    sol = sp.solve(eqs, [A, B, C, D], dict=True)
    assert len(sol) == 1, name
    s = {x: points[0][0], y: points[0][1], z: points[0][2]}
    un = (u_in.subs(sol[0]).subs(s).T * sp.Matrix(points[0]))[0]
    alpha = sp.factor(sp.simplify(un / xEx.subs(s)))
    print(f"{name:10} u.n/Y = {alpha}   (1: {alpha.subs(lam, 1)}, 0.2: {float(alpha.subs(lam, R(1, 5))):.6f}, "
          f"5: {float(alpha.subs(lam, 5)):.6f})")
