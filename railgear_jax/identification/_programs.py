"""The identification's programs, traced once and kept on disk beside the compilation cache.

Tracing the fit (the model, its forward-mode Jacobian and the Levenberg-Marquardt loop) costs
about as much Python time as XLA takes to compile it, and the persistent compilation cache
saves only the compilation. When that cache is on (`jax_compilation_cache_dir`, set by
`railgear identify --out DIR`, `railgear sweep --jax-cache`), each program is exported
(`jax.export`, StableHLO) the first time its key is met and stored as
CACHE/railgear-programs/<key>.jaxexp; a later call in any process deserializes it, and XLA's
compiled executable comes from the compilation cache: neither traced nor compiled again.

The key holds everything the program depends on that is not an array argument: the program's
name, the package's source (SHA-256 of every module), the jax version, x64, the backend, the
arguments' tree structure (with the static fields: `Settings`, the vehicle's non-array
values) and every array argument's shape and dtype. The array arguments are passed as a flat
list and the outputs come back as one, rebuilt with the output's tree structure (stored
beside, `_Stored`), so that no pytree node needs registering for serialization.
"""

from __future__ import annotations

import functools
import hashlib
import pathlib
import pickle

import equinox as eqx
import jax

from .._io import atomic_write

STORE = "railgear-programs"
"""The folder of exported programs inside the compilation cache's folder."""

SUFFIX = ".jaxexp"

PROGRAMS_KEPT = 4
"""Programs of each kind (fit, profile, ...) a process keeps, the most recently used: each holds
its compiled executables, and a process that identifies records of many shapes (every speed
its own windows) would otherwise grow until it runs out of memory. The persistent cache
(`store_dir`) keeps every program on disk."""


@functools.lru_cache(maxsize=1)
def source_hash() -> str:
    """SHA-256 over the package's modules (names and contents): any change of the code gives new keys."""
    root = pathlib.Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(str(p.relative_to(root)).encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def store_dir() -> pathlib.Path | None:
    """CACHE/railgear-programs when the persistent compilation cache is on, else None."""
    cache = jax.config.jax_compilation_cache_dir
    return None if not cache else pathlib.Path(cache) / STORE


def program_key(name: str, args, settings=None) -> tuple[str, list, object]:
    """(key, the array leaves, the tree structure with the static values) of a call `name(*args)`
    of the program built for `settings` (any static value the function closes over)."""
    dyn, static = eqx.partition(args, eqx.is_array)
    leaves, dyn_tree = jax.tree.flatten(dyn)
    static_leaves, static_tree = jax.tree.flatten(static)
    text = repr((name, repr(settings), source_hash(), jax.__version__, bool(jax.config.jax_enable_x64), jax.default_backend(),
                 str(dyn_tree), str(static_tree), [repr(x) for x in static_leaves],
                 [(tuple(x.shape), str(x.dtype)) for x in leaves]))
    return hashlib.sha256(text.encode()).hexdigest(), leaves, (dyn_tree, static)


class _Stored:
    """An exported program and its output's tree structure, callable on the flat array leaves.

    The structure travels as a template, the output pytree with its leaves numbered (pickled:
    a PyTreeDef of equinox modules does not survive pickling, the modules themselves do)."""

    def __init__(self, exported, template):
        self.exported, self.template = exported, template
        self.out_tree = jax.tree.structure(template)
        self.call = jax.jit(exported.call)

    def __call__(self, leaves):
        return jax.tree.unflatten(self.out_tree, self.call(*leaves))


_LOADED: dict = {}


def _export(fn, leaves, structure):
    """(jax.export.Exported of fn on the flat array leaves, the output's template: `_Stored`)."""
    dyn_tree, static = structure
    out_tree = []

    def traced(*xs):
        out = fn(*eqx.combine(jax.tree.unflatten(dyn_tree, list(xs)), static))
        leaves_out, tree = jax.tree.flatten(out)
        out_tree.append(tree)
        return leaves_out

    exported = jax.export.export(jax.jit(traced))(*(jax.ShapeDtypeStruct(x.shape, x.dtype) for x in leaves))
    return exported, jax.tree.unflatten(out_tree[0], list(range(out_tree[0].num_leaves)))


def load_or_export(name: str, fn, args, folder: pathlib.Path, settings=None):
    """(program, how, the array leaves of `args`): the stored program of `fn(*args)`, from this
    process (how "memory"), from `folder` ("disk"), or traced, exported and written there ("traced")."""
    key, leaves, structure = program_key(name, args, settings)
    if key in _LOADED:
        return _LOADED[key], "memory", leaves
    path = folder / f"{name}-{key[:32]}{SUFFIX}"
    stored, how = None, "disk"
    try:
        exported_bytes, template = pickle.loads(path.read_bytes())
        stored = _Stored(jax.export.deserialize(bytearray(exported_bytes)), template)
    except (OSError, EOFError, pickle.UnpicklingError, ValueError, TypeError, AttributeError):
        stored = None  # absent or unreadable: traced again, and written over
    if stored is None:
        how = "traced"
        exported, template = _export(fn, leaves, structure)
        stored = _Stored(exported, template)
        try:
            folder.mkdir(parents=True, exist_ok=True)
            data = pickle.dumps((bytes(exported.serialize()), template))
            atomic_write(path, lambda p: p.write_bytes(data))
        except OSError:
            pass  # a read-only cache: the program still serves this process
    _LOADED[key] = stored
    return stored, how, leaves


def stored_program(name: str, fn, settings=None):
    """`fn` (a pure function of pytrees of arrays and static values, closing over `settings`),
    jitted; while the persistent compilation cache is on, exported once per key and kept
    (module docstring)."""
    direct = eqx.filter_jit(fn)

    def call(*args):
        folder = store_dir()
        if folder is None:
            return direct(*args)
        stored, _, leaves = load_or_export(name, fn, args, folder, settings)
        return stored(leaves)

    call.direct = direct
    return call
