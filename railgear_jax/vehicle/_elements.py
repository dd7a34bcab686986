"""The linear spring-damper element: one abstraction for every suspension, bearing,
suspender and coupling force of the paper's eqs. (1)-(10).

Planar kinematics (x forward, z downward as in the paper, small rotations). A body has the
generalised coordinates (x, z, beta); a material point at offset (l_x, l_z) from its centre
of mass moves by

    u_x = x - beta l_z,        u_z = z + beta l_x,

so a positive beta turns the front of a body down and the bottom of a wheel backwards: a
wheel rolling forwards has beta_dot = v / r_w > 0, the sign of the paper's slip law (22).

An element joins point P_a of body a and point P_b of body b along a unit direction e (x or
z), or it is a torsion spring between the two bodies' rotations. Its elongation is

    Delta = B_a . q_a - B_b . q_b,     B = (e_x, e_z, -e_x l_z + e_z l_x)   (translation)
                                       B = (0, 0, 1)                          (torsion)

with force (or torque) f = n (k Delta + c Delta_dot) for n identical elements in parallel
(the left and right springs of the planar model), and generalised forces
Q_a = -f B_a, Q_b = +f B_b. Action equals reaction by construction (the x and z parts of
B_a and B_b are the same), moments follow from the attachment geometry, and the assembled
stiffness K = G^T diag(n k) G is symmetric. This replaces the paper's hand-written lever-arm
terms of eqs. (11c)-(18c), several of which have sign or lever-arm typos (docs/design.md sec. 6).
"""

from __future__ import annotations

import equinox as eqx
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from ..gear._geometry import array_namespace

DOF_PER_BODY = 3


def translation_row(direction: str, lx: ArrayLike, lz: ArrayLike) -> Float[Array, "... 3"]:
    """B for a translational element along `direction` ("x" or "z") attached at (lx, lz), m."""
    xp = array_namespace(lx, lz)
    lx, lz = xp.broadcast_arrays(xp.asarray(lx, dtype=float), xp.asarray(lz, dtype=float))
    zero, one = xp.zeros_like(lx), xp.ones_like(lx)
    if direction == "x":
        return xp.stack([one, zero, -lz], axis=-1)
    if direction == "z":
        return xp.stack([zero, one, lx], axis=-1)
    raise ValueError(f"direction must be 'x' or 'z', got {direction!r}")


def torsion_row(shape: tuple[int, ...] = ()) -> Float[Array, "... 3"]:
    """B for a torsion element (relative rotation of two bodies)."""
    return np.broadcast_to(np.asarray([0.0, 0.0, 1.0]), shape + (3,))


class ElementSet(eqx.Module):
    """A set of E linear spring-damper elements between the bodies of a planar model.

    Attributes:
        body_a, body_b: (E,) body indices (static numpy ints).
        row_a, row_b: (E, 3) kinematic rows B_a, B_b (see the module docstring).
        stiffness: (E,) k, N/m or N m/rad.
        damping: (E,) c, N s/m or N m s/rad.
        multiplicity: (E,) n, identical elements in parallel (static).
        names: (E,) element names, for reports (static).
    """

    body_a: tuple[int, ...] = eqx.field(static=True)
    body_b: tuple[int, ...] = eqx.field(static=True)
    row_a: Float[Array, "E 3"]
    row_b: Float[Array, "E 3"]
    stiffness: Float[Array, " E"]
    damping: Float[Array, " E"]
    multiplicity: tuple[int, ...] = eqx.field(static=True)
    names: tuple[str, ...] = eqx.field(static=True)

    @property
    def size(self) -> int:
        return len(self.body_a)

    def kinematic_matrix(self, n_bodies: int) -> Float[Array, "E dof"]:
        """G with Delta = G q, q the (n_bodies * 3,) body-major coordinate vector."""
        xp = array_namespace(self)
        # B_a and B_b placed at their bodies' columns by constant 0/1 selections (exact: one
        # non-zero term per entry), which NumPy and jax.numpy evaluate alike
        dofs = np.arange(n_bodies * DOF_PER_BODY)
        cols_a = np.asarray(self.body_a)[:, None] * DOF_PER_BODY + np.arange(DOF_PER_BODY)[None, :]
        cols_b = np.asarray(self.body_b)[:, None] * DOF_PER_BODY + np.arange(DOF_PER_BODY)[None, :]
        at_a = (cols_a[:, :, None] == dofs).astype(self.row_a.dtype)  # (E, 3, dof)
        at_b = (cols_b[:, :, None] == dofs).astype(self.row_b.dtype)
        return xp.einsum("ek,ekd->ed", self.row_a, at_a) - xp.einsum("ek,ekd->ed", self.row_b, at_b)

    def assemble(self, n_bodies: int) -> tuple[Float[Array, "dof dof"], Float[Array, "dof dof"]]:
        """(K, C): the global stiffness and damping matrices, G^T diag(n k) G and G^T diag(n c) G."""
        G = self.kinematic_matrix(n_bodies)
        n = array_namespace(G).asarray(self.multiplicity, dtype=G.dtype)
        K = G.T @ ((n * self.stiffness)[:, None] * G)
        C = G.T @ ((n * self.damping)[:, None] * G)
        return K, C

    def forces(self, G: Float[Array, "E dof"], q: Float[Array, " dof"], qd: Float[Array, " dof"]) -> Float[Array, " E"]:
        """Force (torque) in ONE element of each group, k Delta + c Delta_dot, N or N m (eqs. 1-10)."""
        return self.stiffness * (G @ q) + self.damping * (G @ qd)

    def potential_energy(self, G: Float[Array, "E dof"], q: Float[Array, " dof"]) -> Float[Array, ""]:
        """Strain energy sum n k Delta^2 / 2, J."""
        d = G @ q
        xp = array_namespace(d)
        return 0.5 * xp.sum(xp.asarray(self.multiplicity, dtype=d.dtype) * self.stiffness * d * d)


def concatenate(groups: list[ElementSet]) -> ElementSet:
    """One ElementSet from several (element groups built per type, vectorised over wheelsets)."""
    xp = array_namespace(groups)
    return ElementSet(
        body_a=sum((g.body_a for g in groups), ()),
        body_b=sum((g.body_b for g in groups), ()),
        row_a=xp.concatenate([g.row_a for g in groups]),
        row_b=xp.concatenate([g.row_b for g in groups]),
        stiffness=xp.concatenate([g.stiffness for g in groups]),
        damping=xp.concatenate([g.damping for g in groups]),
        multiplicity=sum((g.multiplicity for g in groups), ()),
        names=sum((g.names for g in groups), ()),
    )


def group(
    name: str,
    body_a: ArrayLike,
    body_b: ArrayLike,
    row_a: ArrayLike,
    row_b: ArrayLike,
    stiffness: ArrayLike,
    damping: ArrayLike,
    multiplicity: int,
) -> ElementSet:
    """A group of m elements of one type (e.g. one per wheelset); k and c broadcast to (m,)."""
    body_a = np.atleast_1d(np.asarray(body_a, dtype=int))
    body_b = np.atleast_1d(np.asarray(body_b, dtype=int))
    m = body_a.shape[0]
    xp = array_namespace(row_a, row_b, stiffness, damping)
    row_a = xp.broadcast_to(xp.asarray(row_a, dtype=float), (m, 3))
    row_b = xp.broadcast_to(xp.asarray(row_b, dtype=float), (m, 3))
    return ElementSet(
        body_a=tuple(int(i) for i in body_a),
        body_b=tuple(int(i) for i in body_b),
        row_a=row_a,
        row_b=row_b,
        stiffness=xp.broadcast_to(xp.asarray(stiffness, dtype=float), (m,)),
        damping=xp.broadcast_to(xp.asarray(damping, dtype=float), (m,)),
        multiplicity=(int(multiplicity),) * m,
        names=tuple(f"{name}[{i}]" for i in range(m)),
    )
