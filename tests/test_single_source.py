"""Each default is written once: the known default literals appear, as code (not in comments
or docstrings), in exactly one module of the package, which names them; every other module
imports the name.

`RAILGEAR_SINGLE_SOURCE_EXCLUDE` (comma-separated paths relative to the package, e.g.
"identification,study/sweep") leaves parts of the package out of the scan; by default the
whole package is scanned.
"""

from __future__ import annotations

import io
import os
import pathlib
import re
import tokenize

import pytest

import railgear_jax

PACKAGE = pathlib.Path(railgear_jax.__file__).parent

#: fact -> (the literal's value, the one module that may write it)
NUMBERS = {
    "DEFAULT_STEP, the integration step (2e-5 s)": (2e-5, "_defaults.py"),
    "DEFAULT_SPALL_SIZE, the spall's default sizes (4 mm)": (4e-3, "_defaults.py"),
    "the paper's high-pass cut-off (350 Hz)": (350.0, "_assumptions.py"),
}

#: fact -> (a pattern of code, the one module that may hold it)
PATTERNS = {
    "KMH, the km/h factor (3.6)": (re.compile(r"[*/]3\.6(?![\d.])|(?<![\d.])3\.6[*/]"), "_units.py"),
    "DEFAULT_POINTS_PER_MESH, 64 table samples per mesh period": (
        re.compile(r"(POINTS_PER_MESH|points_per_mesh)(:[^=]*)?=64(?![\d.])"), "_defaults.py"),
    "N_WHEELSETS, four wheelsets": (
        re.compile(r"range\(4\)|\(4,N_DOF\)|arange\(4\)|int_in\(1,4\)|<=4(?![\d.])|N_WHEELSETS=4(?![\d.])"),
        "vehicle/_bodies.py"),
}


def _excluded() -> tuple[str, ...]:
    text = os.environ.get("RAILGEAR_SINGLE_SOURCE_EXCLUDE", "")
    return tuple(p.strip().strip("/") for p in text.split(",") if p.strip())


def _modules():
    skip = _excluded()
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if not any(rel == s or rel.startswith(s + "/") for s in skip):
            yield rel, path.read_text(encoding="utf-8")


_FIELD = re.compile(r"(?<!\{)\{([^{}]+)\}")


def _code(text: str):
    """Every token that is code: no comments, no string literals (docstrings and messages'
    prose), no f-string text; an f-string's replacement fields are code (their tokens carry
    the f-string's line)."""
    prose = {tokenize.COMMENT, tokenize.STRING, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT}
    prose |= {getattr(tokenize, "FSTRING_MIDDLE", -1)}
    for tok in tokenize.generate_tokens(io.StringIO(text).readline):
        if tok.type == tokenize.STRING and re.match(r"^[rRbB]?[fF]", tok.string):
            for field in _FIELD.findall(tok.string):
                expr = field.split("!")[0].split(":")[0] if not field.lstrip().startswith(("'", '"')) else ""
                try:
                    inner = list(tokenize.generate_tokens(io.StringIO(expr).readline))
                except (tokenize.TokenError, SyntaxError):
                    continue
                for t in inner:
                    if t.type not in prose and t.type != tokenize.ENDMARKER:
                        yield t._replace(start=tok.start, end=tok.start)
        elif tok.type not in prose:
            yield tok


def _code_lines(text: str) -> dict[int, str]:
    """line number -> the code tokens of that line, joined without blanks (strings and comments out)."""
    lines: dict[int, list[str]] = {}
    for tok in _code(text):
        lines.setdefault(tok.start[0], []).append(tok.string)
    return {n: "".join(t) for n, t in lines.items()}


def _number(text: str) -> float | None:
    try:
        return float(text.replace("_", ""))
    except ValueError:
        return None


@pytest.mark.parametrize("fact", list(NUMBERS))
def test_a_default_number_is_written_in_one_module(fact):
    value, home = NUMBERS[fact]
    where = {}
    for rel, text in _modules():
        for tok in _code(text):
            if tok.type == tokenize.NUMBER and _number(tok.string) == value:
                where.setdefault(rel, []).append(tok.start[0])
    assert home in where or any(home == s or home.startswith(s + "/") for s in _excluded()), f"{fact}: not in {home}"
    others = {m: lines for m, lines in where.items() if m != home}
    assert not others, f"{fact} is written outside {home} (import the name instead): {others}"
    if home in where:
        assert len(where[home]) == 1, f"{fact} is written {len(where[home])} times in {home}: lines {where[home]}"


@pytest.mark.parametrize("fact", list(PATTERNS))
def test_a_default_pattern_is_written_in_one_module(fact):
    pattern, home = PATTERNS[fact]
    where = {}
    for rel, text in _modules():
        for n, line in _code_lines(text).items():
            if pattern.search(line):
                where.setdefault(rel, []).append(n)
    assert home in where, f"{fact}: not in {home}"
    others = {m: lines for m, lines in where.items() if m != home}
    assert not others, f"{fact} is written outside {home} (import the name instead): {others}"
    assert len(where[home]) == 1, f"{fact} is written {len(where[home])} times in {home}: lines {where[home]}"


def test_the_scan_sees_code_and_skips_prose():
    """The probe itself: a number in code is found, the same number in a comment, a docstring
    or an f-string's text is not, and one in an f-string's replacement field is."""
    src = '"""2e-5 in a docstring"""\nx = 2e-5  # 3.6 in a comment\ny = f"350 Hz {v * 3.6}"\n'
    numbers = [(t.start[0], _number(t.string)) for t in _code(src) if t.type == tokenize.NUMBER]
    assert (2, 2e-5) in numbers and (3, 3.6) in numbers
    assert all(v not in (350.0,) for _, v in numbers) and sum(v == 3.6 for _, v in numbers) == 1
    assert _code_lines("for i in range(4):  # 64\n    pass\n")[1] == "foriinrange(4):"
    assert PATTERNS["KMH, the km/h factor (3.6)"][0].search(_code_lines(src)[3])
