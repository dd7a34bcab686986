"""The global study of the leading assumptions: a Latin hypercube through the sweep engine.

    python benchmarks/global_study.py [--form constant|span] [--names leading|form] [--n 64]
                                      [--seed 0] [--store DIR] [--chunk-size 16] [--duration S]
                                      [--window S] [--workers N]

Writes the design (`design_spec`: n points over `LEADING`, or with `--names form` over the
form's own leading six (`GlobalForm.leading`: `LEADING` for the constant form,
`SPAN_LEADING` for the span form), each at the cases of the form:
`constant` (`CONSTANT_FORM`) 0 and 20 mm at 70 km/h from the steady state, `span`
(`SPAN_FORM`) the span form's traction windows, the healthy pinion at 10-70 km/h and the
paper's lengths at 70 km/h; `--duration` and `--window` replace the form's) as
STORE.toml (beside the store), runs it with `run_sweep` exactly as `railgear sweep STORE.toml
--out STORE` does, runs it again (the resume: it must compute 0 chunks), and reads the store
with `analyse_global`.

Reports: the CPU, load, wall time, the first chunk (which compiles) and the steady cost per
case, the time the 3-hour target would take at that rate (the leading six in at most 3 h:
the design points 3 h hold, and the time of a 256-point hypercube and of a Saltelli design
for Sobol indices of N = 64, 64 (2k + 2) points), each as a ratio to the 3 h budget, and per
finding the fraction of the design where the paper's claim holds, its range with the
assumption values at the ends, and the ranking.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import tempfile
import time

BUDGET_S = 3 * 3600.0


def main() -> None:
    import jax

    jax.config.update("jax_enable_x64", True)
    from _machine import (
        cpu_name,  # here, not at the top: the tests load this file by path
    )

    from railgear_jax import run_sweep
    from railgear_jax.study.findings import (
        CONSTANT_FORM,
        LEADING,
        SPAN_FORM,
        analyse_global,
        design_spec,
    )

    forms = {"constant": CONSTANT_FORM, "span": SPAN_FORM}

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--form", choices=sorted(forms), default="constant")
    p.add_argument("--names", choices=("leading", "form"), default="leading")
    p.add_argument("--n", type=int, default=64)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--store", type=pathlib.Path, default=None)
    p.add_argument("--chunk-size", type=int, default=16)
    p.add_argument("--duration", type=float, default=None)
    p.add_argument("--window", type=float, default=None)
    p.add_argument("--workers", type=int, default=None)
    a = p.parse_args()
    store = a.store or pathlib.Path(tempfile.mkdtemp(prefix="global_study_"))
    store.mkdir(parents=True, exist_ok=True)
    spec_path = store.parent / f"{store.name}.toml"
    form = forms[a.form]
    names = LEADING if a.names == "leading" else form.leading
    spec = design_spec(names, a.n, seed=a.seed, form=form, duration_s=a.duration, window_s=a.window,
                       chunk_size=a.chunk_size, path=spec_path)
    per_point = len(form.cases)
    print(f"CPU: {cpu_name()} ({os.cpu_count()} cores), load average {os.getloadavg()[0]:.2f}")
    print(f"design: {a.n} points over {', '.join(names)} x {per_point} cases of the {form.name} form ((speed km/h, length mm): {list(form.cases)}), "
          f"{spec['sweep']['duration_s']:g} s, indicators over the last {spec['sweep']['window_s']:g} s; "
          f"spec {spec_path}, store {store}")
    t0, c0 = time.perf_counter(), time.process_time()
    rep = run_sweep(spec_path, store, workers=a.workers)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    again = run_sweep(spec_path, store, progress=False)
    ev = [json.loads(line) for line in (store / "log.jsonl").read_text().splitlines() if line.strip()]
    chunks = [e for e in ev if e["event"] == "chunk_done"]
    first, rest = chunks[0], chunks[1:]
    steady = sum(e["wall_s"] for e in rest) / max(1, sum(e["n"] for e in rest)) if rest else first["wall_s"] / first["n"]
    print(f"run: {rep.n_cases} cases in {rep.n_chunks} chunks, wall {wall:.1f} s (CPU {cpu:.1f} s in this process), "
          f"{rep.n_failed} failed; first chunk {first['wall_s']:.1f} s for {first['n']} cases (compiles), "
          f"then {steady:.3f} s per case; load average after {os.getloadavg()[0]:.2f}")
    print(f"resume: the same run again computed {len(again.computed)} chunks, skipped {len(again.skipped)}, {again.wall_s:.1f} s")
    k = len(names)
    fit = int((BUDGET_S - first["wall_s"]) / steady) // per_point
    print(f"target (the leading six in <= 3 h) at {steady:.3f} s per case: 3 h hold {fit} design points x {per_point} cases")
    for label, pts in (("256-point hypercube", 256), (f"Saltelli N=64 (Sobol indices, {64 * (2 * k + 2)} points)", 64 * (2 * k + 2))):
        t = first["wall_s"] + per_point * pts * steady
        print(f"  {label}: {t / 3600:.2f} h = {t / BUDGET_S:.2f} x the 3 h budget")
    t1 = time.perf_counter()
    g = analyse_global(store, form=form)
    print(f"analysis from the store: {time.perf_counter() - t1:.2f} s\n")
    print(g.report())


if __name__ == "__main__":
    main()
