"""Saint-Venant torsion of a bond's face from its area and perimeter.

A section twisted by a torque T carries shear that is zero at its corners and largest on its
boundary near the middle of its long sides, not at the farthest corner (tau = T r / J with the polar
moment J is right only for a circle: 13 % too strong on a square, 2x on a 3:1 rectangle). Here each
face is read as the rectangle of the same area A and perimeter P (sides a >= b with a + b = P / 2,
a b = A), whose torsion is known in closed form (Timoshenko & Goodier, Theory of Elasticity, 3rd ed.,
sec. 109):

    J = beta(k) a b^3,   tau_max = T / (alpha(k) a b^2),   k = a / b,

with beta(k) = (1 - 192 / (pi^5 k) sum_{n odd} tanh(n pi k / 2) / n^5) / 3 and
alpha(k) = beta(k) / (1 - 8 / pi^2 sum_{n odd} 1 / (n^2 cosh(n pi k / 2))). That is exact for
rectangles and, since a thin wall of any shape has the area and perimeter of its unrolled strip,
for thin open sections (an L or T of thickness t: J -> L t^3 / 3, tau_max -> T t / J). Faces rounder
than a square (P^2 < 16 A: most Voronoi faces, pentagons to octagons) have no such rectangle; they
are blended from the square to the circle (J = A^2 / (2 pi), W = A^1.5 / (2 sqrt(pi))) by their
isoperimetric quotient q = 4 pi A / P^2 (pi / 4 for a square, 1 for a circle). Triangles come out
10 % weaker than Saint-Venant's exact equilateral triangle (W = s^3 / 20): conservative.
"""
from __future__ import annotations

import numpy as np

_N = np.arange(1, 40, 2, dtype=np.float64)  # odd terms; the series converge as n^-5 and 1/cosh
SQUARE_Q = np.pi / 4.0  #: isoperimetric quotient of a square
SQUARE_J = 0.140577  #: J / A^2 of a square (beta(1))
SQUARE_W = 0.208083  #: W / A^1.5 of a square (alpha(1))
CIRCLE_J = 1.0 / (2.0 * np.pi)  #: J / A^2 of a circle
CIRCLE_W = 1.0 / (2.0 * np.sqrt(np.pi))  #: W / A^1.5 of a circle


def rectangle_coefficients(k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(beta (m,), alpha (m,)) of rectangles of aspect ratio k = a / b >= 1 (m,): J = beta a b^3
    and T / tau_max = alpha a b^2."""
    k = np.asarray(k, dtype=np.float64)[:, None]
    x = _N * np.pi * k / 2.0
    beta = (1.0 - 192.0 / (np.pi**5 * k[:, 0]) * (np.tanh(x) / _N**5).sum(axis=1)) / 3.0
    with np.errstate(over="ignore"):
        edge = (1.0 / (_N**2 * np.cosh(x))).sum(axis=1)
    return beta, beta / (1.0 - 8.0 / np.pi**2 * edge)


def torsion_section(area: np.ndarray, perimeter: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(J (m,), W (m,)): the torsion constant (length^4; torsional stiffness G J) and the torsion
    modulus (length^3; the torque that brings the peak shear to s is s W) of sections of ``area``
    (m,) and ``perimeter`` (m,) (see the module notes). Zero where the area is."""
    area = np.asarray(area, dtype=np.float64)
    perimeter = np.asarray(perimeter, dtype=np.float64)
    out_j, out_w = np.zeros_like(area), np.zeros_like(area)
    ok = (area > 0) & (perimeter > 0)
    a_, p_ = area[ok], perimeter[ok]
    half = p_ / 4.0
    disc = half * half - a_
    long_ = disc > 1e-12 * a_  # a rectangle with these A and P exists (flatter than a square)
    root = np.sqrt(np.where(long_, disc, 0.0))
    a, b = half + root, np.maximum(half - root, np.finfo(float).tiny)
    beta, alpha = rectangle_coefficients(np.where(long_, a / b, 1.0))
    q = np.clip(4.0 * np.pi * a_ / (p_ * p_), SQUARE_Q, 1.0)
    blend = (q - SQUARE_Q) / (1.0 - SQUARE_Q)
    j = np.where(long_, beta * a * b**3, (SQUARE_J + blend * (CIRCLE_J - SQUARE_J)) * a_**2)
    w = np.where(long_, alpha * a * b**2, (SQUARE_W + blend * (CIRCLE_W - SQUARE_W)) * a_**1.5)
    out_j[ok], out_w[ok] = j, w
    return out_j, out_w
