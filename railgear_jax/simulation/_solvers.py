"""Time integration of a Case: classical RK4 at a constant step, through diffrax (the
default) or a hand-written lax.scan (the independent check), chunk by chunk
(docs/design.md sec. 4).

The diffrax path takes one diffrax step per output sample: `RK4Substeps` advances n_sub
classical RK4 steps of dt inside one `AbstractSolver.step`, so diffrax's per-step
bookkeeping (step-size controller, save buffers, event and termination checks) is paid
once per sample, not once per RK4 step. The named signals are saved at every diffrax step
(`SubSaveAt(steps=True, fn=...)`), under `ConstantStepSize` and `throw=False`. Gradients:
reverse mode through `diffrax.RecursiveCheckpointAdjoint` (memory O(checkpoints) states,
default ~sqrt(n) of them), forward mode through `diffrax.ForwardMode` (memory independent of
the window; `jax.jvp`/`jax.jacfwd`).

Both paths return, per chunk, the state at its end, the named signals at each output sample
and a status (`railgear_jax.Status`): SOLVER_FAILED (diffrax's failure codes, >= 1),
NONFINITE, or DIVERGED when the state leaves its physical bound at any output sample
(`diverged`), so that an unstable run never ends with status OK.
"""

from __future__ import annotations

import enum
import functools
import math

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._status import Status
from ..vehicle._dynamics import IQ, IQD, Case, signals, vector_field
from ..vehicle._equilibrium import equilibrium
from ..vehicle._forces import mesh_deflection
from ._sharding import split_batch
from .._defaults import DEFAULT_SOLVER
from .._defaults import SOLVERS as SOLVERS
from .._defaults import DIVERGENCE_DISPLACEMENT, DIVERGENCE_MESH_RATE, DIVERGENCE_ROTATION


# The members are the names of `_defaults.SOLVERS` (DIFFRAX = "diffrax", SCAN = "scan"): the
# list of integrators is written there once, for the command line too, which imports no JAX.
Integrator = enum.Enum("Integrator", [(name.upper(), name) for name in SOLVERS], module=__name__)
Integrator.__doc__ = """How `simulate` integrates: the same classical RK4 at the same step either way.

DIFFRAX: `RK4Substeps` through `diffrax.diffeqsolve` (default; reverse-mode gradients in
bounded memory by checkpointing, forward mode by `diffrax.ForwardMode`).
SCAN: a hand-written `lax.scan` of the RK4 step (an independent implementation the tests
compare against; its reverse-mode memory grows with the window).
"""
DEFAULT_INTEGRATOR = Integrator(DEFAULT_SOLVER)


def as_integrator(solver) -> Integrator:
    """An `Integrator` from itself or its name ("diffrax", "scan"); else ValueError naming `solver`."""
    if isinstance(solver, Integrator):
        return solver
    if isinstance(solver, str):
        for member in Integrator:
            if member.value == solver:
                return member
    allowed = [m.value for m in Integrator]
    raise ValueError(f"solver must be one of {allowed} or a railgear_jax Integrator, got {solver!r}")


def cast_floats(tree, dtype):
    """`tree` with every floating-point array leaf in `dtype` (None: unchanged); integer and
    static leaves as they are."""
    if dtype is None:
        return tree

    def cast(a):
        if isinstance(a, (jax.Array, np.ndarray)) and jnp.issubdtype(a.dtype, jnp.floating):
            return a.astype(dtype)
        return a

    return jax.tree.map(cast, tree)


def rk4_increment(f, t, y, dt):
    """The increment y(t + dt) - y(t) of one classical RK4 step of y' = f(t, y)."""
    k1 = f(t, y)
    k2 = f(t + dt / 2, y + (dt / 2) * k1)
    k3 = f(t + dt / 2, y + (dt / 2) * k2)
    k4 = f(t + dt, y + dt * k3)
    return (dt / 6) * (k1 + 2 * k2 + 2 * k3 + k4)


def rk4(f, t, y, dt):
    """One classical RK4 step of y' = f(t, y) from (t, y), step dt."""
    return y + rk4_increment(f, t, y, dt)


def compensated_rk4(f, t, y, carry, dt):
    """One RK4 step with Kahan-compensated accumulation: (y1, carry1), carry the rounding
    error of y so far. In float32 the distance s (m) grows by v dt ~ 3e-4 m per step against
    its own resolution of ~1e-7 s; rounding the same way for many steps makes it drift, and the
    mesh phase with it; the compensation keeps the sum at round-off."""
    inc = rk4_increment(f, t, y, dt) - carry
    y1 = y + inc
    return y1, (y1 - y) - inc


def rk4_advance(f, t0, y, carry, h, n_sub: int, unroll: int = 1):
    """n_sub classical RK4 steps of y' = f(t, y) from (t0, y), step h (s): (y1, carry1).

    The one time loop of the package: `RK4Substeps` (diffrax), the scan path and the
    identification's model windows advance one output interval through it. carry None: the
    plain sum (carry1 None); an array (y's shape): Kahan-compensated accumulation
    (`compensated_rk4`), carry the rounding error of y so far. n_sub, unroll static.
    """
    if carry is None:
        y1 = jax.lax.fori_loop(0, n_sub, lambda j, y: rk4(f, t0 + j * h, y, h), y, unroll=unroll)
        return y1, None
    body = lambda j, yc: compensated_rk4(f, t0 + j * h, yc[0], yc[1], h)  # noqa: E731
    return jax.lax.fori_loop(0, n_sub, body, (y, carry), unroll=unroll)


def advance(case: Case, t0, y, carry, n_sub: int, dt):
    """One output interval of the vehicle ODE (`vector_field` of `case`): n_sub RK4 steps of
    dt (s) from (t0, y) by `rk4_advance`; (y1, carry1), carry as there."""
    return rk4_advance(lambda t, y: vector_field(t, y, case), t0, y, carry, dt, n_sub)


class RK4Substeps(diffrax.AbstractSolver):
    """A diffrax solver whose step from t0 to t1 is `n_sub` classical RK4 steps of
    (t1 - t0) / n_sub (no error estimate: use with `ConstantStepSize`).

    One diffrax step per output sample keeps diffrax's per-step work (controller, saving,
    event checks) off the inner loop; the RK4 steps themselves are `rk4_advance`.
    Dense output is linear between the step's ends (`LocalLinearInterpolation`).
    """

    n_sub: int = eqx.field(static=True, default=1)
    unroll: int = eqx.field(static=True, default=1)
    compensated: bool = eqx.field(static=True, default=False)

    term_structure = diffrax.AbstractTerm
    interpolation_cls = diffrax.LocalLinearInterpolation

    def order(self, terms):
        return 4

    def init(self, terms, t0, t1, y0, args):
        # the compensated sum's carried rounding error (see `compensated_rk4`)
        return jnp.zeros_like(y0) if self.compensated else None

    def step(self, terms, t0, t1, y0, args, solver_state, made_jump):
        f = lambda t, y: terms.vf(t, y, args)  # noqa: E731
        y1, carry = rk4_advance(f, t0, y0, solver_state, (t1 - t0) / self.n_sub, self.n_sub, self.unroll)
        return y1, None, dict(y0=y0, y1=y1), carry, diffrax.RESULTS.successful

    def func(self, terms, t0, y0, args):
        return terms.vf(t0, y0, args)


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
    mesh = jnp.abs(mesh_deflection(q, case.structure.mesh_coefficients)) > DIVERGENCE_DISPLACEMENT
    mesh_rate = jnp.abs(mesh_deflection(y[IQD], case.structure.mesh_coefficients)) > DIVERGENCE_MESH_RATE
    return jnp.any(big) | jnp.any(mesh) | jnp.any(mesh_rate)


def combine_status(status, y, bad):
    """The chunk's status: solver failures first, then non-finite, then diverged."""
    finite = jnp.all(jnp.isfinite(y))
    status = jnp.where((status == 0) & ~finite, jnp.int32(Status.NONFINITE), status)
    return jnp.where((status == 0) & bad, jnp.int32(Status.DIVERGED), status).astype(jnp.int32)


def _unbounded(y, y_ref, case):
    return diverged(y, y_ref, case) | ~jnp.all(jnp.isfinite(y))


def _signal_layout(case, y0):
    """[(name, shape)] of `signals` at y0, by name (static: from abstract evaluation)."""
    shapes = jax.eval_shape(lambda y: signals(jnp.zeros((), y.dtype), y, case), y0)
    return tuple((name, shapes[name].shape) for name in sorted(shapes))


def _pack(sig: dict, bad, dtype):
    """The named signals (by name, as `_signal_layout`) and the divergence flag (as 0/1) in
    one flat vector: one save per output sample instead of one per signal (each save is a
    kernel of its own on a CPU)."""
    return jnp.concatenate([jnp.ravel(sig[name]).astype(dtype) for name in sorted(sig)] + [bad.astype(dtype)[None]])


def _unpack(packed, layout):
    """(signals {name: (n_samples, *shape)}, any sample diverged) from the packed rows."""
    sig, at = {}, 0
    for name, shape in layout:
        size = math.prod(shape)
        sig[name] = packed[:, at : at + size].reshape(packed.shape[:1] + shape)
        at += size
    return sig, jnp.any(packed[:, at] > 0)


def _scan_chunk(y0, t0, case, n_samples, n_sub, dt, adjoint):
    def sample(y, k):
        ts = t0 + (k * n_sub) * dt
        y, _ = advance(case, ts, y, None, n_sub, dt)
        t1 = ts + n_sub * dt
        return y, _pack(signals(t1, y, case), _unbounded(y, y0, case), y.dtype)

    y1, packed = jax.lax.scan(sample, y0, jnp.arange(n_samples))
    sig, bad = _unpack(packed, _signal_layout(case, y0))
    return y1, sig, combine_status(jnp.zeros((), jnp.int32), y1, bad)


def default_checkpoints(n_samples: int) -> int:
    """Checkpoints of the reverse-mode adjoint for a window of n_samples diffrax steps:
    ceil(sqrt(n)), so that memory is O(sqrt n) states and each step is recomputed at most
    about twice on the way back (treeverse with c checkpoints covers binom(c + 2, 2) steps
    with two sweeps)."""
    return max(int(math.ceil(math.sqrt(n_samples))), 2)


def default_adjoint(n_samples: int) -> diffrax.AbstractAdjoint:
    """`RecursiveCheckpointAdjoint` with `default_checkpoints(n_samples)`."""
    return diffrax.RecursiveCheckpointAdjoint(checkpoints=default_checkpoints(n_samples))


def _field(t, y, args):
    return vector_field(t, y, args[0])


def _saved(t, y, args):
    case, y_ref = args
    return _pack(signals(t, y, case), _unbounded(y, y_ref, case), y.dtype)


_UNROLL = 1


def _diffrax_chunk(y0, t0, case, n_samples, n_sub, dt, adjoint):
    t0 = jnp.asarray(t0, dtype=y0.dtype)
    t1 = t0 + (n_samples * n_sub) * dt
    saveat = diffrax.SaveAt(subs=(diffrax.SubSaveAt(t1=True), diffrax.SubSaveAt(steps=True, fn=_saved)))
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(_field),
        # float32: compensated accumulation (the distance s would drift otherwise)
        RK4Substeps(n_sub=n_sub, unroll=_UNROLL, compensated=bool(y0.dtype == jnp.float32)),
        t0,
        t1,
        (t1 - t0) / n_samples,
        y0,
        args=(case, y0),
        saveat=saveat,
        stepsize_controller=diffrax.ConstantStepSize(),
        adjoint=default_adjoint(n_samples) if adjoint is None else adjoint,
        max_steps=n_samples,
        throw=False,
    )
    y_end, packed = sol.ys
    y1 = y_end[-1]
    sig, bad = _unpack(packed, _signal_layout(case, y0))
    code = jnp.where(sol.result == diffrax.RESULTS.successful, jnp.int32(0), jnp.int32(Status.SOLVER_FAILED))
    return y1, sig, combine_status(code, y1, bad)


_CHUNKS = {Integrator.DIFFRAX: _diffrax_chunk, Integrator.SCAN: _scan_chunk}


def integrate(
    case: Case, y0, *, n_samples: int, n_sub: int, dt: float, t0=0.0, solver=DEFAULT_INTEGRATOR, adjoint=None,
    dtype=None,
):
    """RK4 of one case from (t0, y0): (signals {name: (n_samples, 4) or (n_samples,)}, y1, status).

    n_samples outputs, each after n_sub steps of dt (s), in y0's dtype. Pure: jit, vmap,
    grad and jvp apply.

    Args:
        solver: an `Integrator` or its name: DIFFRAX (default, `RK4Substeps` through
            diffrax) or SCAN (hand-written lax.scan, same arithmetic to round-off).
        adjoint: DIFFRAX only: a `diffrax.AbstractAdjoint`; None gives
            `default_adjoint(n_samples)` (reverse mode, O(sqrt n) memory). Use
            `diffrax.ForwardMode()` under `jax.jvp`/`jax.jacfwd`.
        dtype: None (y0's dtype) or jnp.float32 / jnp.float64: case and y0 rounded to it.
    """
    case, y0 = cast_floats((case, jnp.asarray(y0)), dtype)
    chunk = _CHUNKS[as_integrator(solver)]
    y1, sig, status = chunk(y0, t0, case, n_samples, n_sub, dt, adjoint)
    return sig, y1, status


@functools.lru_cache(maxsize=None)
def chunk_runner(n_samples: int, n_sub: int, dt: float, solver, batched, adjoint=None, devices: int = 1):
    """A jitted (y0, t0, case) -> (y1, signals, status) for one chunk of n_samples outputs.

    `batched`: False (one case), True (every Case leaf batched) or a `_batching.Axes`.
    `adjoint`: see `integrate` (hashable: diffrax adjoints are).
    `devices`: a batch is split over this many local devices (`_sharding.split_batch`).
    """
    solver = as_integrator(solver)

    def run_one(y0, t0, case):
        sig, y1, status = integrate(case, y0, n_samples=n_samples, n_sub=n_sub, dt=dt, t0=t0, solver=solver, adjoint=adjoint)
        return y1, sig, status

    if batched is False:
        return eqx.filter_jit(run_one)
    axes = 0 if batched is True else batched.axes
    if devices > 1:
        return split_batch(run_one, (0, None, axes), devices)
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
        return signals(jnp.zeros((), y.dtype), y, case)

    if batched is False:
        return eqx.filter_jit(f)
    axes = 0 if batched is True else batched.axes
    return eqx.filter_jit(eqx.filter_vmap(f, in_axes=(0, axes)))

