"""The TVMS formulas evaluated "the usual way": scalar Python, scipy.integrate.quad per integral.

An independent re-implementation (plain math, no JAX) of the same physics as
`railgear_jax.gear._tvms`: eqs. 26-29 in the paper's angle variable, the spall's section loss on
[t_lo, t_hi] (quad is told the breakpoints), Sainsot's foundation and the smooth Hertzian
contact-length loss. Used by benchmarks/tvms.py as the speed baseline and as a check.
"""

from __future__ import annotations

import math

from scipy import integrate

SAINSOT = [
    [-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045],
    [60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086],
    [-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236],
    [-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904],
]


class Gear:
    def __init__(self, z, m=5e-3, a0=math.radians(20), bore=0.035, rho=0.38):
        self.z = z
        self.rp = 0.5 * m * z
        self.rb = self.rp * math.cos(a0)
        self.ra = self.rp + m
        self.rf = self.rp - 1.25 * m
        self.bore = bore
        self.a2 = math.pi / (2 * z) + math.tan(a0) - a0
        tip_width = 0.5 * math.pi * m - 2 * 1.25 * m * math.tan(a0)
        flat = max(tip_width - 2 * rho * m * math.tan(math.pi / 4 - a0 / 2), 0.0)
        self.theta_f = math.pi / z - 0.5 * flat / self.rp

    def roll(self, r):
        return math.sqrt(max((r / self.rb) ** 2 - 1, 0.0))


def tooth(g: Gear, t_c, E, nu, L, spall=None):
    """1/k_b + 1/k_s + 1/k_a + 1/k_f of one tooth, contact at roll t_c. spall=(t_lo, t_hi, a, c)."""
    a2, rb = g.a2, g.rb
    a1 = t_c - a2
    phi_c = -a1
    h_c = rb * (math.sin(phi_c) + (a2 - phi_c) * math.cos(phi_c))
    y_c = rb * (math.cos(phi_c) - (a2 - phi_c) * math.sin(phi_c))
    c1, s1 = math.cos(a1), math.sin(a1)

    def section(phi):
        h = rb * (math.sin(phi) + (a2 - phi) * math.cos(phi))
        y = rb * (math.cos(phi) - (a2 - phi) * math.sin(phi))
        dy = rb * (a2 - phi) * math.cos(phi)
        A, I = 2 * h * L, (2 * h) ** 3 * L / 12
        if spall is not None:
            t_lo, t_hi, a, c = spall
            t = a2 - phi
            if t_lo < t < t_hi:
                dA = a * c
                I -= a * c**3 / 12 + A * dA * (h - c / 2) ** 2 / (A - dA)
                A -= dA
        return h, y, dy, A, I

    def fb(phi):
        h, y, dy, A, I = section(phi)
        return (c1 * (y_c - y) - s1 * h_c) ** 2 / (E * I) * dy

    def fs(phi):
        h, y, dy, A, I = section(phi)
        return 1.2 * 2 * (1 + nu) * c1**2 / (E * A) * dy

    def fa(phi):
        h, y, dy, A, I = section(phi)
        return s1**2 / (E * A) * dy

    t0 = g.roll(max(g.rf, g.rb))
    lo, hi = -a1, a2 - t0
    pts = [] if spall is None else [a2 - x for x in spall[:2] if lo < a2 - x < hi]
    kw = dict(epsabs=0, epsrel=1e-12, limit=200, points=pts or None)
    total = sum(integrate.quad(f, lo, hi, **kw)[0] for f in (fb, fs, fa))
    # straight flank between root and base circle (scenario I)
    if g.rf < g.rb:
        hs = rb * math.sin(a2)
        y_root = math.sqrt(g.rf**2 - hs**2)
        y_base = rb * math.cos(a2)
        A, I = 2 * hs * L, (2 * hs) ** 3 * L / 12
        total += integrate.quad(lambda y: (c1 * (y_c - y) - s1 * h_c) ** 2 / (E * I), y_root, y_base, epsrel=1e-12)[0]
        total += (1.2 * 2 * (1 + nu) * c1**2 / (E * A) + s1**2 / (E * A)) * (y_base - y_root)
    hf, th = g.rf / g.bore, g.theta_f
    basis = [1 / th**2, hf**2, hf / th, 1 / th, hf, 1.0]
    Ls, Ms, Ps, Qs = (sum(c * b for c, b in zip(row, basis)) for row in SAINSOT)
    u = y_c - h_c * math.tan(a1) - g.rf * math.cos(th)
    sf = 2 * g.rf * th
    total += c1**2 / (E * L) * (Ls * (u / sf) ** 2 + Ms * (u / sf) + Ps * (1 + Qs * math.tan(a1) ** 2))
    return total


def mesh_stiffness_point(theta, spall_mm=None, z1=22, z2=133, E=206e9, nu=0.3, L=0.07, edge=2e-4):
    """K_m at one pinion angle; spall_mm = (length, width, depth) on pinion tooth 0 at the pitch circle."""
    p, g = Gear(z1, bore=0.035), Gear(z2, bore=0.100)
    a = p.rp + g.rp
    loa = a * math.sin(math.radians(20))
    s_a = loa - math.sqrt(g.ra**2 - g.rb**2)
    s_e = math.sqrt(p.ra**2 - p.rb**2)
    pb = 2 * math.pi * p.rb / z1
    xi = theta * z1 / (2 * math.pi)
    n = math.floor(xi + 1e-9)
    f = xi - n
    k = 0.0
    for j in range(2):
        s = s_a + (f + j) * pb
        if s > s_e:
            continue
        entry = n - j
        sp, dl = None, 0.0
        if spall_mm is not None and entry % z1 == 0:
            length, width, depth = (1e-3 * v for v in spall_mm)
            r_lo, r_hi = p.rp - width / 2, p.rp + width / 2
            sp = (p.roll(r_lo), p.roll(r_hi), length, depth)
            r_c = math.hypot(p.rb, s)
            step = lambda d: 0.5 * (1 + math.tanh(d / edge))  # noqa: E731
            dl = length * step(r_c - r_lo) * step(r_hi - r_c)
        c = tooth(p, s / p.rb, E, nu, L, sp) + tooth(g, (loa - s) / g.rb, E, nu, L)
        c += 4 * (1 - nu**2) / (math.pi * E * (L - dl))
        k += 1 / c
    return k
