"""A model with one assumption set to another value: the one place an `ASSUMPTIONS` entry
is mapped onto the fields of a `Vehicle`, `GearPair` or `PEMQuadrature` (its `paths`)."""

from __future__ import annotations

import difflib

from ._assumptions import ASSUMPTIONS, KINDS


def assumption(name: str):
    """`ASSUMPTIONS[name]`, or a ValueError naming the closest known entries."""
    if not isinstance(name, str) or name not in ASSUMPTIONS:
        close = difflib.get_close_matches(str(name), list(ASSUMPTIONS), n=4, cutoff=0.5)
        hint = f"; did you mean {close}?" if close else "; known: railgear_jax.ASSUMPTIONS"
        raise ValueError(f"unknown assumption {name!r}{hint}")
    return ASSUMPTIONS[name]


def assumption_fields(name: str, model) -> tuple[str, ...]:
    """The dotted fields of `model` (by its class) that assumption `name` sets; () when none."""
    cls = type(model).__name__
    return tuple(p.split(".", 1)[1] for p in assumption(name).paths if p.split(".", 1)[0] == cls)


def assumption_value(model, name: str) -> float:
    """The value `model` holds for assumption `name` (its first field, SI)."""
    fields = assumption_fields(name, model)
    if not fields:
        raise ValueError(f"assumption {name!r} sets no field of a {type(model).__name__}")
    v = model
    for part in fields[0].split("."):
        v = getattr(v, part)
    return float(v)


def with_assumption(model, name: str, value):
    """A copy of `model` with assumption `name` set to `value` (SI, the entry's unit).

    `model` is the object the entry's `paths` name: a `Vehicle` (most entries, e.g.
    "primary_vertical_stiffness" -> `Vehicle.kzp`; "face_width" -> `Vehicle.gear.face_width`),
    a `GearPair` (the gear entries) or a `PEMQuadrature` ("spall_edge_width"). An entry with
    several fields sets them all ("adhesion_c" sets c and d, which stay equal). `value` may
    be a float, an array (a leading axis makes a batch) or a JAX tracer (differentiate the
    model through it: jax.jvp, jax.jacfwd). The model's checks run again on a concrete value.

    Raises:
        ValueError: an unknown name; an entry that is a convention or tied (no model field
            of its own to study); a model that does not hold the entry's fields.
    """
    a = assumption(name)
    if not a.is_physical:
        raise ValueError(f"assumption {name!r} is {a.kind} ({KINDS[a.kind]}); only physical entries can be set")
    fields = assumption_fields(name, model)
    if not fields:
        where = ", ".join(a.paths) if a.paths else "no model field (" + a.range_rationale + ")"
        raise ValueError(f"assumption {name!r} sets {where}; got a {type(model).__name__}")
    from .vehicle._parameters import _replace

    return _replace(model, {tuple(f.split(".")): value for f in fields})
