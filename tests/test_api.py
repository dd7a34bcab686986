"""The public API: every re-exported name resolves, importing the package changes no global
setting and loads no heavy dependency, and the float64 entry check names its fix."""

import subprocess
import sys

import pytest

import railgear_jax as rg


def _run(code: str) -> str:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


@pytest.mark.parametrize("name", sorted(rg._PUBLIC))
def test_every_public_name_resolves_to_its_defining_module(name):
    import importlib

    obj = getattr(rg, name)
    module = importlib.import_module(rg._PUBLIC[name], "railgear_jax")
    assert obj is getattr(module, name)
    assert name in dir(rg)


def test_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'not_a_name'"):
        rg.not_a_name  # noqa: B018


def test_import_changes_no_global_setting_and_loads_no_jax():
    out = _run(
        "import sys; import railgear_jax; print('jax' in sys.modules, 'scipy' in sys.modules);"
        "import jax; print(jax.config.jax_enable_x64)"
    )
    assert out.split() == ["False", "False", "False"]


def test_loading_every_public_name_leaves_the_backend_unstarted():
    """So that a program may still choose its devices (`jax_num_cpu_devices`, which only a
    backend not yet started accepts) after importing the package and its names."""
    out = _run(
        "import railgear_jax as rg, railgear_jax.simulation, railgear_jax.identification\n"
        "[getattr(rg, name) for name in rg.__all__]\n"
        "import jax\n"
        "jax.config.update('jax_num_cpu_devices', 2)\n"
        "print(jax.local_device_count())"
    )
    assert out.split() == ["2"]


def test_require_x64_names_the_fix_when_float64_is_off():
    out = _run(
        "import railgear_jax as rg\n"
        "try:\n    rg.require_x64('simulate')\nexcept RuntimeError as e:\n    print(e)\n"
    )
    assert "simulate" in out and 'jax.config.update("jax_enable_x64", True)' in out


SUBPACKAGES = ("gear", "track", "vehicle", "simulation", "signal", "identification")


def test_a_subpackage_is_reached_from_the_top_level_without_importing_it():
    out = _run("import railgear_jax as rg; f = rg.signal.sosfiltfilt; print(f.__module__)")
    assert out == "railgear_jax.signal._filters"


@pytest.mark.parametrize("sub", SUBPACKAGES)
def test_each_subpackage_init_is_the_list_of_its_public_names(sub):
    """Each re-exported name of a subpackage is defined in one of its own modules (or a
    shared root module), and no private module keeps an `__all__` of its own."""
    import importlib
    import pathlib

    package = importlib.import_module(f"railgear_jax.{sub}")
    names = [n for n in vars(package) if not n.startswith("_") and not isinstance(getattr(package, n), type(package))]
    assert names, sub
    for name in names:
        obj = getattr(package, name)
        origin = getattr(obj, "__module__", None)
        if origin is not None and callable(obj):
            assert origin.startswith("railgear_jax."), (sub, name, origin)
    root = pathlib.Path(package.__file__).parent
    for f in root.glob("_*.py"):
        if f.name != "__init__.py":
            assert "\n__all__" not in f.read_text(encoding="utf-8"), f


def test_tests_notebooks_and_benchmarks_import_only_public_paths():
    """Nothing outside the package imports from a private module (`railgear_jax.x._y`): the
    subpackages' lists are what users, tests and notebooks build on."""
    import pathlib
    import re

    repo = pathlib.Path(__file__).resolve().parents[1]
    private = re.compile(r"(from|import)\s+railgear_jax(\.[a-z]\w*)*\._\w+")
    offenders = []
    for folder in ("tests", "benchmarks", "notebooks", "examples"):
        for f in (repo / folder).rglob("*"):
            if f.suffix in (".py", ".ipynb") and f.is_file():
                for n, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1):
                    if private.search(line):
                        offenders.append(f"{f.relative_to(repo)}:{n}: {line.strip()}")
    assert offenders == [], "\n".join(offenders)
