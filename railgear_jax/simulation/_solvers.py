"""Time integration of a Case: classical RK4 at a constant step, by a hand-written lax.scan
(the default) or through diffrax (the reference), chunk by chunk (docs/design.md sec. 4).

Both paths return, per chunk, the state at its end, the named signals at each output sample
and a status (`railgear_jax.Status`): SOLVER_FAILED (diffrax's failure codes, >= 1),
NONFINITE, or DIVERGED when the state leaves its physical bound at any output sample
(`diverged`), so that an unstable run never ends with status OK.
"""

from __future__ import annotations

import functools

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._status import Status
from ..vehicle._dynamics import IQ, IQD, N_STATE, Case, signals, vector_field
from ..vehicle._equilibrium import equilibrium
from .._defaults import SOLVERS as SOLVERS
from .._defaults import DIVERGENCE_DISPLACEMENT, DIVERGENCE_MESH_RATE, DIVERGENCE_ROTATION



class RK4(diffrax.AbstractERK):
    """The classical 4th-order Runge-Kutta method (fixed step; no error estimate)."""

    tableau = diffrax.ButcherTableau(
        c=np.array([0.5, 0.5, 1.0]),
        b_sol=np.array([1 / 6, 1 / 3, 1 / 3, 1 / 6]),
        b_error=np.zeros(4),
        a_lower=(np.array([0.5]), np.array([0.0, 0.5]), np.array([0.0, 0.0, 1.0])),
    )
    interpolation_cls = diffrax.ThirdOrderHermitePolynomialInterpolation.from_k

    def order(self, terms):
        return 4


def diverged(y, y_ref, case: Case) -> jax.Array:
    """True when the state has left its physical bound about y_ref (the chunk's start; see
    `_defaults`): a body displaced by more than DIVERGENCE_DISPLACEMENT, a mesh deflection
    changed by more, or a non-rolling body pitched by more than DIVERGENCE_ROTATION. Rolling
    angles (wheels, pinions, rotors) drift with the creep and are bounded through the mesh
    deflection instead. Relative to y_ref because q holds the static deflections (the car
    body sits 0.4 m down on its springs)."""
    q = y[IQ] - y_ref[IQ]
    dof = jnp.arange(q.shape[0]) % 3
    translation = dof != 2
    fixed_pitch = (dof == 2) & (case.structure.reference == 0)
    big = jnp.where(translation, jnp.abs(q) > DIVERGENCE_DISPLACEMENT, False)
    big = big | jnp.where(fixed_pitch, jnp.abs(q) > DIVERGENCE_ROTATION, False)
    mesh = jnp.abs(case.structure.mesh_rows @ q) > DIVERGENCE_DISPLACEMENT
    mesh_rate = jnp.abs(case.structure.mesh_rows @ y[IQD]) > DIVERGENCE_MESH_RATE
    return jnp.any(big) | jnp.any(mesh) | jnp.any(mesh_rate)


def _combine(status, y, bad):
    """The chunk's status: solver failures first, then non-finite, then diverged."""
    finite = jnp.all(jnp.isfinite(y))
    status = jnp.where((status == 0) & ~finite, jnp.int32(Status.NONFINITE), status)
    return jnp.where((status == 0) & bad, jnp.int32(Status.DIVERGED), status).astype(jnp.int32)


def rk4_step(y, t, dt, case: Case):
    """One classical RK4 step of the vehicle ODE from (t, y), step dt (s)."""
    k1 = vector_field(t, y, case)
    k2 = vector_field(t + dt / 2, y + (dt / 2) * k1, case)
    k3 = vector_field(t + dt / 2, y + (dt / 2) * k2, case)
    k4 = vector_field(t + dt, y + dt * k3, case)
    return y + (dt / 6) * (k1 + 2 * k2 + 2 * k3 + k4)


def _scan_chunk(y0, t0, case, n_samples, n_sub, dt):
    def sample(carry, k):
        y, bad = carry
        ts = t0 + (k * n_sub) * dt
        y = jax.lax.fori_loop(0, n_sub, lambda j, y: rk4_step(y, ts + j * dt, dt, case), y)
        bad = bad | diverged(y, y0, case) | ~jnp.all(jnp.isfinite(y))
        return (y, bad), signals(ts + n_sub * dt, y, case)

    (y1, bad), sig = jax.lax.scan(sample, (y0, jnp.zeros((), bool)), jnp.arange(n_samples))
    return y1, sig, _combine(jnp.zeros((), jnp.int32), y1, bad)


def _diffrax_chunk(y0, t0, case, n_samples, n_sub, dt):
    # One diffeqsolve per output sample inside a lax.scan: measured 2x faster per step than
    # SaveAt(steps=n_sub, fn=...) on this CPU (that path writes every step's save slot under
    # a cond). max_steps allows one extra clipped step at a sample.
    term, rk = diffrax.ODETerm(vector_field), RK4()

    def sample(carry, k):
        y, bad, code = carry
        ta = t0 + (k * n_sub) * dt
        tb = t0 + ((k + 1) * n_sub) * dt
        sol = diffrax.diffeqsolve(
            term,
            rk,
            ta,
            tb,
            (tb - ta) / n_sub,
            y,
            args=case,
            saveat=diffrax.SaveAt(t1=True),
            stepsize_controller=diffrax.ConstantStepSize(),
            max_steps=n_sub + 1,
            throw=False,
        )
        y1 = sol.ys[-1]
        failed = sol.result != diffrax.RESULTS.successful
        code = jnp.where((code == 0) & failed, jnp.int32(Status.SOLVER_FAILED), code)
        bad = bad | diverged(y1, y0, case) | ~jnp.all(jnp.isfinite(y1))
        return (y1, bad, code), signals(tb, y1, case)

    init = (y0, jnp.zeros((), bool), jnp.zeros((), jnp.int32))
    (y1, bad, code), sig = jax.lax.scan(sample, init, jnp.arange(n_samples))
    return y1, sig, _combine(code, y1, bad)


def integrate(case: Case, y0, *, n_samples: int, n_sub: int, dt: float, t0=0.0, solver: str = "scan"):
    """RK4 of one case from (t0, y0): (signals {name: (n_samples, 4) or (n_samples,)}, y1, status).

    n_samples outputs, each after n_sub steps of dt (s). Pure: jit, vmap, grad and jvp apply.
    `solver` "scan" (default) or "diffrax" (same method through diffrax.diffeqsolve).
    """
    chunk = _scan_chunk if solver == "scan" else _diffrax_chunk
    y1, sig, status = chunk(y0, t0, case, n_samples, n_sub, dt)
    return sig, y1, status


@functools.lru_cache(maxsize=None)
def chunk_runner(n_samples: int, n_sub: int, dt: float, solver: str, batched):
    """A jitted (y0, t0, case) -> (y1, signals, status) for one chunk of n_samples outputs.

    `batched`: False (one case), True (every Case leaf batched) or a `_batching.Axes`.
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver must be one of {SOLVERS}, got {solver!r}")

    def run_one(y0, t0, case):
        sig, y1, status = integrate(case, y0, n_samples=n_samples, n_sub=n_sub, dt=dt, t0=t0, solver=solver)
        return y1, sig, status

    if batched is False:
        return eqx.filter_jit(run_one)
    axes = 0 if batched is True else batched.axes
    return eqx.filter_jit(eqx.filter_vmap(run_one, in_axes=(0, None, axes)))


@functools.lru_cache(maxsize=None)
def equilibrium_fn(batched):
    """Jitted (vmapped) `equilibrium` for the batch layout `batched`."""
    if batched is False:
        return eqx.filter_jit(equilibrium)
    axes = 0 if batched is True else batched.axes
    return eqx.filter_jit(eqx.filter_vmap(equilibrium, in_axes=(axes,)))


@functools.lru_cache(maxsize=None)
def initial_signals_fn(batched):
    """Jitted (vmapped) signals at t = 0 for the batch layout `batched`."""

    def f(y, case):
        return signals(0.0, y, case)

    if batched is False:
        return eqx.filter_jit(f)
    axes = 0 if batched is True else batched.axes
    return eqx.filter_jit(eqx.filter_vmap(f, in_axes=(0, axes)))


__all__ = ["RK4", "SOLVERS", "integrate", "rk4_step", "diverged", "chunk_runner", "equilibrium_fn", "initial_signals_fn", "N_STATE"]
