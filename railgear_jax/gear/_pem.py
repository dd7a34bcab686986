"""Tooth and pair compliances of a spur gear pair by the potential energy method.

Each tooth is a non-uniform cantilever on a flexible foundation. For a unit load at the
contact point on the line of action, with load angle alpha1 (between the load and the
perpendicular to the tooth axis), the stored energies give the compliances (paper eqs.
26-29 and their healthy forms; Yang & Lin 1987, Tian 2004, Sainsot et al. 2004):

    1/k_b = int M(y)^2 / (E I(y)) dy,           M = cos(a1) (y_c - y) - sin(a1) h_c
    1/k_s = int 1.2 cos(a1)^2 / (G A(y)) dy,    G = E / (2 (1 + nu))
    1/k_a = int sin(a1)^2 / (E A(y)) dy
    1/k_h = 4 (1 - nu^2) / (pi E (L - Delta L))                       (Hertz, eq. 26)
    1/k_f = cos(a1)^2 / (E L) [L* (u_f/S_f)^2 + M* (u_f/S_f) + P* (1 + Q* tan(a1)^2)]

with A = 2 h L - Delta A and I = (2h)^3 L / 12 - Delta I from the spall (eq. 27). The
integrals run over the tooth from its root section to the contact point; in the
involute part they are written in the roll parameter t (dy = R_b t cos(alpha2 - t) dt),
which is eqs. 28-29 in other words. The paper's (28c)/(29c) write the axial term's area
loss as Delta A/(2 R_b) against 2L[...]: A = 2hL - Delta A gives Delta A/R_b, and the
derivation wins (docs/design.md sec. 6). Likewise (28c)'s limits -alpha1..alpha2 are the
-phi1..phi2 of the rest.

A tooth pair in contact is the series of the Hertzian compliance and both teeth's
bending, shear, axial and fillet-foundation compliances; pairs in contact act in
parallel:

    K_m = sum_pairs 1 / (1/k_h + sum_{gears} (1/k_b + 1/k_s + 1/k_a + 1/k_f)).

Quadrature: fixed-order Gauss-Legendre, vectorised over mesh positions, pairs, segments
and nodes. Each involute integral is split at the spall's edges (projected to the
integration variable), so that the piecewise-constant section loss is integrated exactly
and the edges' derivatives (with respect to the spall's width and position) come through
the node positions. The Hertzian contact-length loss switches on over a smooth edge of
physical width (`PEMQuadrature.edge_width`, ~ the Hertz half-width).
"""


from __future__ import annotations

from collections.abc import Sequence

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from .._assumptions import ASSUMPTIONS
from ._geometry import GearPair, ToothGeometry, array_namespace
from ._spall import Spall, spall_position

# Sainsot, Velex & Duverger (2004), J. Mech. Des. 126(4):748-752, Table 1: coefficients of
# X*(h_f, theta_f) = A/theta_f^2 + B h_f^2 + C h_f/theta_f + D/theta_f + E h_f + F
# for X* = L*, M*, P*, Q* (rows), h_f = r_f / r_int.
_SAINSOT = np.array(
    [
        [-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045],
        [60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086],
        [-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236],
        [-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904],
    ]
)


class PEMQuadrature(eqx.Module):
    """Numerical options of the potential-energy TVMS.

    Attributes:
        nodes: Gauss-Legendre nodes on each healthy tooth's integration segments (static).
        spall_nodes, spall_panels: Gauss nodes per panel and panels (static) on each spall's
            own segment; 4 x 12 keep the stiffness within 1e-10 of scipy quad even for a
            spall that removes most of the tooth's thickness.
        max_pairs: the most tooth pairs that can be in contact at once (static); must be
            >= the contact ratio (2 covers every standard spur pair with epsilon < 2).
        edge_width: width (m) of the smooth step over which the Hertzian contact-length loss
            switches on at a spall's edge: S(d) = (1 + tanh(d / edge_width)) / 2 of the
            signed distance d of the contact point inside the spall, along the radius.
    """

    nodes: int = eqx.field(static=True, default=16)
    spall_nodes: int = eqx.field(static=True, default=12)
    spall_panels: int = eqx.field(static=True, default=4)
    max_pairs: int = eqx.field(static=True, default=2)
    edge_width: float | Array = ASSUMPTIONS["spall_edge_width"].value


def _gauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return x, w


def _lift(x, ndim: int) -> Array:
    """Prepend unit axes so that x has rank ndim (explicit broadcasting; no rank promotion)."""
    x = array_namespace(x).asarray(x)
    return x.reshape((1,) * (ndim - x.ndim) + x.shape)


def _smooth_step(d, width):
    return 0.5 * (1.0 + jnp.tanh(d / width))


class _MemberSpalls(eqx.Module):
    """The spalls on one member, as arrays over a trailing spall axis (n,)."""

    t_lo: Float[Array, " n"]  # roll parameters of the spall's radial edges
    t_hi: Float[Array, " n"]
    r_lo: Float[Array, " n"]  # radii of the edges, m
    r_hi: Float[Array, " n"]
    length: Float[Array, " n"]
    depth: Float[Array, " n"]
    tooth: Array  # (n,) int


def _member_spalls(pair: GearPair, spalls: Sequence[Spall], which: str) -> _MemberSpalls | None:
    mine = [s for s in spalls if s.on == which]
    if not mine:
        return None
    g: ToothGeometry = getattr(pair, which)
    pos = jnp.stack([spall_position(pair, s) for s in mine])
    width = jnp.stack([jnp.asarray(s.width, dtype=float) for s in mine])
    r_lo, r_hi = pos - 0.5 * width, pos + 0.5 * width
    return _MemberSpalls(
        t_lo=g.roll(r_lo),
        t_hi=g.roll(r_hi),
        r_lo=r_lo,
        r_hi=r_hi,
        length=jnp.stack([jnp.asarray(s.length, dtype=float) for s in mine]),
        depth=jnp.stack([jnp.asarray(s.depth, dtype=float) for s in mine]),
        tooth=jnp.stack([jnp.asarray(s.tooth) for s in mine]),
    )


class _Load(eqx.Module):
    """The unit load at the contact point (roll t_c) of one tooth, and the beam's properties."""

    c1: Array  # cos(alpha1)
    s1: Array  # sin(alpha1)
    h_c: Array  # half thickness at the contact point, m
    y_c: Array  # axial position of the contact point, m
    E: Array
    nu: Array
    L: Array

    @classmethod
    def at(cls, pair: GearPair, g: ToothGeometry, t_c: Array) -> "_Load":
        xp = array_namespace(pair, g, t_c)
        alpha1 = t_c - g.half_base_angle
        h_c, y_c = g.point(t_c)
        return cls(
            xp.cos(alpha1),
            xp.sin(alpha1),
            h_c,
            y_c,
            xp.asarray(pair.youngs_modulus, dtype=float),
            xp.asarray(pair.poisson_ratio, dtype=float),
            xp.asarray(pair.face_width, dtype=float),
        )

    def energy(self, h, y, dy, dA=0.0, dI=0.0):
        """Integrands of 1/k_b, 1/k_s, 1/k_a at sections (h, y) with section loss (dA, dI).

        h, y, dy have the load's shape plus two trailing axes (segments/nodes). Under a unit
        load the compliance is twice the stored energy.
        """
        c1, s1, h_c, y_c = (v[..., None, None] for v in (self.c1, self.s1, self.h_c, self.y_c))
        A = 2.0 * h * self.L - dA
        inertia = (2.0 * h) ** 3 * self.L / 12.0 - dI
        moment = c1 * (y_c - y) - s1 * h_c
        fb = moment**2 / (self.E * inertia) * dy
        fs = 1.2 * 2.0 * (1.0 + self.nu) * c1**2 / (self.E * A) * dy
        fa = s1**2 / (self.E * A) * dy
        return fb, fs, fa


def tooth_compliance(
    pair: GearPair, g: ToothGeometry, t_c: Float[Array, "..."], quadrature: PEMQuadrature = PEMQuadrature()
) -> tuple[Float[Array, "..."], Float[Array, "..."], Float[Array, "..."], Float[Array, "..."]]:
    """Bending, shear, axial and fillet-foundation compliances (m/N) of one healthy tooth.

    Eqs. 28 (scenario I: straight flank from the root to the base circle, then the
    involute) and 29 (scenario II: the involute from the root circle), and Sainsot's
    foundation. A spall adds `spall_compliance_change`.

    Args:
        g: the tooth's geometry (pinion or gear).
        t_c: roll parameter of the contact point on this tooth, shape (...).
    Returns:
        (1/k_b, 1/k_s, 1/k_a, 1/k_f), each of shape (...).
    """
    xp = array_namespace(pair, g, t_c)
    xq, wq = _gauss(quadrature.nodes)
    load = _Load.at(pair, g, t_c)

    # -- the involute, from the root section (or base circle) to the contact point ---------
    t0 = xp.broadcast_to(g.involute_start_roll, t_c.shape)
    half = 0.5 * (t_c - t0)[..., None, None]  # (..., 1, 1): one segment
    t = 0.5 * (t_c + t0)[..., None, None] + half * _lift(xq, half.ndim)
    h, y = g.point(t)
    fb, fs, fa = load.energy(h, y, g.dy_dt(t))
    weights = half * _lift(wq, half.ndim)
    cb, cs, ca = (xp.sum(weights * f, axis=(-2, -1)) for f in (fb, fs, fa))

    # -- scenario I: the straight flank between root and base circle (zero length in II) ---
    _, y_start = g.point(g.involute_start_roll)
    y_root = g.root_axial_position
    ell = y_start - y_root
    ys = xp.broadcast_to(_lift(y_root + 0.5 * ell * (1.0 + xq), t_c.ndim + 2), t_c.shape + (1, xq.size))
    hs = xp.broadcast_to(g.straight_half_thickness, ys.shape)
    fb, fs, fa = load.energy(hs, ys, xp.ones(()))
    weights = _lift(0.5 * ell * wq, fb.ndim)
    cb, cs, ca = (c + xp.sum(weights * f, axis=(-2, -1)) for c, f in ((cb, fb), (cs, fs), (ca, fa)))

    # -- fillet foundation (Sainsot et al. 2004) -------------------------------------------
    theta_f = g.root_half_angle
    r_f = g.root_radius
    s_f = 2.0 * r_f * theta_f
    tan1 = load.s1 / load.c1
    # u_f: from the chord joining the root points to where the load line crosses the axis.
    u_f = load.y_c - load.h_c * tan1 - r_f * xp.cos(theta_f)
    h_fi = r_f / g.bore_radius
    basis = xp.stack([1 / theta_f**2, h_fi**2, h_fi / theta_f, 1 / theta_f, h_fi, xp.ones_like(h_fi)])
    l_s, m_s, p_s, q_s = xp.asarray(_SAINSOT) @ basis
    ratio = u_f / s_f
    cf = load.c1**2 / (load.E * load.L) * (l_s * ratio**2 + m_s * ratio + p_s * (1.0 + q_s * tan1**2))
    return cb, cs, ca, cf


def spall_compliance_change(
    pair: GearPair,
    g: ToothGeometry,
    t_c: Float[Array, "..."],
    spalls: _MemberSpalls,
    on_tooth: Array,
    quadrature: PEMQuadrature = PEMQuadrature(),
) -> Float[Array, "..."]:
    """The change of 1/k_b + 1/k_s + 1/k_a (m/N) that the spalls make to one tooth.

    The section loss (eqs. 27b, 27c) acts on the sections between each spall's edges that
    lie below the contact point; the integral of (spalled - healthy) integrand runs over
    exactly that segment. Integrating the difference keeps the healthy part bit-identical:
    a spall of zero length, or one whose tooth is not in contact, changes nothing.

    Args:
        spalls: the spalls on this member (trailing axis n).
        on_tooth: (..., n) bool: whether spall k is on the tooth in contact here.
    Returns:
        The compliance change, shape (...) (positive: the tooth is softer).
    """
    # The change of the integrand is (1/I' - 1/I) M(y)^2 / E plus (1/A' - 1/A)(shear + axial)
    # / E. Only M depends on the contact point, and as a quadratic in y: so the work per
    # spall is four moments F_k = int (y - y_m)^k (1/I' - 1/I) dy (k = 0, 1, 2) and
    # F_A = int (1/A' - 1/A) dy, held as the antiderivative of their interpolant at the
    # spall's Gauss nodes (exact Gauss quadrature over the whole spall), evaluated at the
    # contact point when it lies inside the spall. Per contact point that is a few flops.
    xq, _ = _gauss(quadrature.spall_nodes)
    cmat = jnp.asarray(_antiderivative_matrix(quadrature.spall_nodes))  # (nq + 1, nq)
    L = jnp.asarray(pair.face_width, dtype=float)
    t_lo = jnp.maximum(spalls.t_lo, g.involute_start_roll)  # (n,)
    t_hi = jnp.maximum(spalls.t_hi, t_lo)
    # Composite panels: a deep spall thins the section strongly towards its outer edge.
    edges = t_lo[:, None] + (t_hi - t_lo)[:, None] * jnp.linspace(0.0, 1.0, quadrature.spall_panels + 1)[None, :]
    a_p, b_p = edges[:, :-1], edges[:, 1:]  # (n, P)
    half = 0.5 * (b_p - a_p)
    t = (0.5 * (a_p + b_p))[..., None] + half[..., None] * xq[None, None, :]  # (n, P, nq)
    h, y = g.point(t)
    _, y_m = g.point(0.5 * (t_lo + t_hi))  # (n,): moments about the spall's middle section
    dy = g.dy_dt(t)
    length, depth = spalls.length[:, None, None], spalls.depth[:, None, None]
    dA = length * depth
    A = 2.0 * h * L
    inertia = (2.0 * h) ** 3 * L / 12.0
    dI = length * depth**3 / 12.0 + A * dA * (h - 0.5 * depth) ** 2 / (A - dA)
    # written as dX / (X (X - dX)) so that the change is exactly zero without a spall
    g0 = dI / (inertia * (inertia - dI)) * dy
    yr = y - y_m[:, None, None]
    integrands = jnp.stack([g0, yr * g0, yr * yr * g0, dA / (A * (A - dA)) * dy], axis=2)  # (n, P, 4, nq)
    coef = jnp.einsum("cq,npkq->npkc", cmat, integrands) * half[..., None, None]  # (n, P, 4, nq + 1)

    # Below the contact point's panel every panel is whole (its F at tau = 1 is the sum of
    # its Legendre coefficients): keep their running sum, so that each contact point
    # evaluates one panel's series only.
    whole = jnp.sum(coef, axis=-1)  # (n, P, 4)
    below = jnp.cumsum(whole, axis=1) - whole  # (n, P, 4): panels strictly below panel p

    load = _Load.at(pair, g, t_c)
    nd = t_c.ndim + 1
    lo_l = _lift(t_lo, nd)
    width = _lift(jnp.where(t_hi > t_lo, (t_hi - t_lo) / quadrature.spall_panels, 1.0), nd)
    u = (t_c[..., None] - lo_l) / width  # (..., n): position in panels from the spall's lower edge
    panel = jnp.clip(jnp.floor(u), 0, quadrature.spall_panels - 1).astype(int)
    tau = jnp.clip(2.0 * (u - panel) - 1.0, -1.0, 1.0)
    spall_index = _lift(jnp.arange(coef.shape[0]), nd)
    cf = coef[spall_index, panel]  # (..., n, 4, nq + 1)
    # Legendre series at tau (three-term recurrence, static degree): a Legendre basis keeps
    # the antiderivative well conditioned where monomials would not.
    tau_l = tau[..., None]
    p_prev, p_cur = jnp.ones_like(tau_l), tau_l
    moments = below[spall_index, panel] + p_prev * cf[..., 0] + p_cur * cf[..., 1]
    for k in range(1, coef.shape[-1] - 1):
        p_prev, p_cur = p_cur, ((2 * k + 1) * tau_l * p_cur - k * p_prev) / (k + 1)
        moments = moments + p_cur * cf[..., k + 1]
    f0, f1, f2, fa = jnp.moveaxis(moments, -1, 0)
    arm = load.c1[..., None] * (load.y_c[..., None] - _lift(y_m, nd)) - load.s1[..., None] * load.h_c[..., None]
    c1 = load.c1[..., None]
    bending = arm**2 * f0 - 2.0 * arm * c1 * f1 + c1**2 * f2
    shear_axial = (1.2 * 2.0 * (1.0 + load.nu) * load.c1**2 + load.s1**2)[..., None] * fa
    change = (bending + shear_axial) / load.E
    loaded = on_tooth & (t_c[..., None] > lo_l)
    return jnp.sum(jnp.where(loaded, change, 0.0), axis=-1)


def _antiderivative_matrix(n: int) -> np.ndarray:
    """C (n+1, n): node values g at n Gauss-Legendre nodes on [-1, 1] -> the Legendre
    coefficients of F(tau) = int_{-1}^{tau} p(x) dx, p the degree n-1 interpolant of g.

    The interpolant's Legendre coefficients are exact Gauss projections,
    a_l = (2l + 1)/2 sum_i w_i P_l(x_i) g_i, and int_{-1}^{tau} P_l = (P_{l+1} - P_{l-1})/(2l+1)
    (P_{-1} := -1 for l = 0). F(1) is the n-point Gauss rule exactly.
    """
    x, w = _gauss(n)
    proj = np.stack([(2 * l + 1) / 2 * w * np.polynomial.legendre.legval(x, np.eye(n)[l]) for l in range(n)])
    c = np.zeros((n + 1, n))
    c[0] += proj[0]  # int P_0 = tau + 1 = P_1 + P_0
    c[1] += proj[0]
    for l in range(1, n):
        c[l + 1] += proj[l] / (2 * l + 1)
        c[l - 1] -= proj[l] / (2 * l + 1)
    return c


def hertz_compliance(pair: GearPair, contact_length_loss: ArrayLike = 0.0) -> Float[Array, "..."]:
    """1/k_h = 4 (1 - nu^2) / (pi E (L - Delta L)), m/N (eq. 26 with eq. 27a)."""
    xp = array_namespace(pair, contact_length_loss)
    E = xp.asarray(pair.youngs_modulus, dtype=float)
    nu = xp.asarray(pair.poisson_ratio, dtype=float)
    L = xp.asarray(pair.face_width, dtype=float)
    return 4.0 * (1.0 - nu**2) / (np.pi * E * (L - xp.asarray(contact_length_loss)))


def _contact_roll(pair: GearPair, s, which: str):
    """(geometry, roll parameter of the contact point) on `which` for contact at s from T1."""
    if which == "pinion":
        return pair.pinion, s / pair.pinion.base_radius
    return pair.gear, (pair.line_of_action_length - s) / pair.gear.base_radius


def _healthy_pair_compliance(pair: GearPair, s, quadrature: PEMQuadrature):
    """1/k_h + sum over both teeth of 1/k_b + 1/k_s + 1/k_a + 1/k_f for contact at s, m/N."""
    c = hertz_compliance(pair)
    for which in ("pinion", "gear"):
        geom, t_c = _contact_roll(pair, s, which)
        c = c + sum(tooth_compliance(pair, geom, t_c, quadrature))
    return c


def _spall_pair_change(pair: GearPair, s, which: str, ms: _MemberSpalls, on_tooth, quadrature: PEMQuadrature):
    """The pair compliance's change from the spalls on `which`: section loss + Hertz (eq. 27a)."""
    geom, t_c = _contact_roll(pair, s, which)
    change = spall_compliance_change(pair, geom, t_c, ms, on_tooth, quadrature)
    r_c = pair.contact_radius(s, which)[..., None]
    w = quadrature.edge_width
    nd = r_c.ndim
    inside = _smooth_step(r_c - _lift(ms.r_lo, nd), w) * _smooth_step(_lift(ms.r_hi, nd) - r_c, w)
    contact_loss = jnp.sum(jnp.where(on_tooth, _lift(ms.length, nd) * inside, 0.0), axis=-1)
    return change + hertz_compliance(pair, contact_loss) - hertz_compliance(pair)
