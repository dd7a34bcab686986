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
