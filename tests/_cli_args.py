"""Argument lists for the command-line refusal tests (tests/test_bad_inputs.py and
tests/cli/test_cli_errors.py): "OUT" stands for the test's temporary directory."""


def sim_args(*extra, out="OUT/x.nc"):
    """`railgear simulate` of a short constant-speed run with `extra` flags (out None: no --out)."""
    args = ["simulate", "--speed-kmh", "60", "--duration", "0.05"]
    return args + list(extra) + (["--out", out] if out is not None else [])


def fill(argv, tmp_path):
    """`argv` with OUT replaced by `tmp_path`, where OUT/file.txt is a file (not a directory,
    and not valid TOML)."""
    (tmp_path / "file.txt").write_text("kzp = = 1\n")
    return [a.replace("OUT", str(tmp_path)) for a in argv]
