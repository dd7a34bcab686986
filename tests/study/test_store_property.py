"""Property: whatever is done to a sweep store, `open_sweep` never reports a lost case as done
nor a done case as lost, and never a result under another case's label.

A hypothesis state machine runs random sequences of: run (all chunks or `max_chunks`), a
run killed or interrupted at a random write or computation (SIGKILL, SIGINT, a crash, a
full disk), a chunk file deleted, truncated, swapped with another or changed in place,
manifest.json edited (torn, its spec hash zeroed, a value changed, counts added), and
opening the store with and without `allow_partial`. The model is what was written: the
chunk files moved into place (their sha256 as written) and what was done to them since.
Invariants: every case `open_sweep` returns as finished equals the same case computed alone
(a spec of that one case); the cases it reports not computed are exactly those of the
chunks not intact; a damaged store raises `SweepStoreError` naming each damaged chunk and
the repair (run the same sweep again), or with `allow_partial` returns the rest, the lost
cases marked NOT_COMPUTED; a run never recomputes or loses an intact chunk; and after a
final full run the store equals a clean run. The chunks are computed by a cheap
deterministic stand-in (tests/study/_store_model.py), so hundreds of sequences fit in CI.
"""

from __future__ import annotations

import functools
import os
import re
import shutil
import tempfile
import warnings

import numpy as np
import pytest
from _store_model import (
    SPECS,
    Faults,
    Killed,
    alone,
    edit_manifest,
    labels,
    sha,
    spec_of,
    tamper,
    truncate,
)
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import (
    RuleBasedStateMachine,
    initialize,
    precondition,
    rule,
    run_state_machine_as_test,
)

import railgear_jax as rg
from railgear_jax import SweepStoreError, open_sweep, run_sweep
from railgear_jax.study.sweep import (
    SweepInterrupted,
    SweepStoreWarning,
    _compute,
    _store,
)

N_EXAMPLES = 200
NOT_COMPUTED = rg.Status.NOT_COMPUTED
LISTING = re.compile(r"chunk\(s\) (.*) are missing or damaged")


def listed(message: str) -> dict[int, str]:
    """{chunk: reason} of a SweepStoreError or SweepStoreWarning listing damaged chunks."""
    m = LISTING.search(message)
    assert m, message
    return {int(c): r for c, r in re.findall(r"(\d+) \(((?:[^()]|\([^()]*\))*)\)", m.group(1))}


class StoreMachine(RuleBasedStateMachine):
    faults: Faults  # installed by the test

    def __init__(self):
        super().__init__()
        self.tmp = tempfile.mkdtemp(prefix="rg-store-prop-")
        self.root = _store.Store(f"{self.tmp}/store")
        self.versions: dict[int, set[str]] = {}  # chunk -> sha256 of each file written for it
        self.tampered: dict[str, tuple[int, str]] = {}  # sha256 -> (chunk, indicator changed in place)
        self.manifest = "absent"  # "ok", "absent" or "damaged"

    @initialize(name=st.sampled_from(sorted(SPECS)))
    def choose(self, name):
        self.name, self.spec = name, spec_of(name)

    def path(self, k: int):
        return self.root.chunk_path(k)

    def state(self, k: int):
        """What the file in chunk k's place is: "intact" (a file written for chunk k), "missing",
        "damaged" (any other bytes), or ("tampered", indicator)."""
        if not self.path(k).exists():
            return "missing"
        digest = sha(self.path(k))
        if digest in self.versions.get(k, ()):
            return "intact"
        if self.tampered.get(digest, (None,))[0] == k:
            return ("tampered", self.tampered[digest][1])
        return "damaged"

    def states(self) -> dict[int, object]:
        return {k: self.state(k) for k in range(self.spec.n_chunks)}

    # -- runs ----------------------------------------------------------------------------------
    def _run(self, max_chunks, where=None, kind=None, k=0):
        spec, f = self.spec, self.faults
        before = self.states()
        f.written.clear()
        f.arm(where, kind, k)
        rep = err = None
        try:
            rep = run_sweep(SPECS[self.name], self.root.root, progress=False, max_chunks=max_chunks)
        except Killed:
            Faults.after_kill(self.root.root)
        except (SweepInterrupted, RuntimeError) as e:  # SweepStoreError is a RuntimeError
            err = e
        hit = f.hit
        f.arm(None, None, 0)
        if self.manifest == "damaged":
            assert isinstance(err, SweepStoreError) and "manifest.json is damaged" in str(err), err
            assert "the same spec again" in str(err) and f.written == {}, err
            return
        if isinstance(err, SweepStoreError):
            assert hit is not None and kind == "enospc" and re.search(rf"cannot write .*{hit.name}.*No space left", str(err)), err
        elif isinstance(err, RuntimeError):
            assert where == "compute" and kind == "crash" and "injected" in str(err), err
        for p, digest in f.written.items():
            if p.parent == self.root.chunk_dir:
                self.versions.setdefault(int(p.stem.split("_")[1]), set()).add(digest)
        if self.root.manifest_path.exists():
            self.manifest = "ok"
        after = self.states()
        intact = sorted(c for c, s in before.items() if s == "intact")
        for c in intact:  # an intact chunk is never lost, moved or rewritten
            assert after[c] == "intact" and self.path(c) not in f.written, f"intact chunk {c} was lost or recomputed: {after[c]}"
        if hit != self.root.manifest_path:  # the run held every file to the spec: the damaged ones are set aside
            assert all(s in ("intact", "missing") for s in after.values()), after
        if rep is not None:
            pending = [c for c in range(spec.n_chunks) if c not in intact]
            assert rep.skipped == intact
            assert rep.computed == pending[: len(pending) if max_chunks is None else max_chunks]
            assert set(rep.repaired) >= {c for c, s in before.items() if s not in ("intact", "missing")}
            assert not set(rep.repaired) & set(intact)
            assert rep.complete == all(s == "intact" for s in after.values())

    @rule(max_chunks=st.none() | st.integers(0, 3))
    def run(self, max_chunks):
        self._run(max_chunks)

    @rule(kind=st.sampled_from(["kill_mid", "kill_after", "signal", "enospc"]), k=st.integers(1, 5))
    def run_killed_at_a_write(self, kind, k):
        self._run(None, "write", kind, k)

    @rule(kind=st.sampled_from(["signal", "crash"]), k=st.integers(1, 4))
    def run_killed_in_a_computation(self, kind, k):
        self._run(None, "compute", kind, k)

    @precondition(lambda self: self.manifest == "damaged")
    @rule()
    def repair_manifest_as_told(self):
        """The refusal says: move manifest.json aside and run the same spec again."""
        self.root.manifest_path.replace(self.root.root / "manifest.json.bad")
        self.manifest = "absent"
        self._run(None)

    # -- damage ----------------------------------------------------------------------------------
    def _chunk(self, data):
        return data.draw(st.integers(0, self.spec.n_chunks - 1))

    @rule(data=st.data())
    def delete_chunk(self, data):
        self.path(self._chunk(data)).unlink(missing_ok=True)

    @rule(data=st.data(), fraction=st.sampled_from([0.0, 0.1, 0.5, 0.9, 0.99]))
    def truncate_chunk(self, data, fraction):
        k = self._chunk(data)
        if self.path(k).exists():
            truncate(self.path(k), fraction)

    @rule(data=st.data())
    def change_a_number_in_a_chunk(self, data):
        k = self._chunk(data)
        if self.state(k) == "intact":
            var = data.draw(st.sampled_from(self.spec.settings.indicators))
            tamper(self.path(k), var)
            self.tampered[sha(self.path(k))] = (k, var)

    @rule(data=st.data(), copy=st.booleans())
    def swap_chunks(self, data, copy):
        """Exchange two chunk files (or copy one over another): any checksum travels with its file."""
        a = self._chunk(data)
        b = data.draw(st.integers(0, self.spec.n_chunks - 1).filter(lambda x: x != a))
        pa, pb = self.path(a), self.path(b)
        if not pa.exists():
            return
        if copy:
            shutil.copy(pa, pb)
            return
        tmp = pa.with_name("swap.tmp")
        if pb.exists():
            pb.replace(tmp)
        pa.replace(pb)
        if tmp.exists():
            tmp.replace(pa)

    @precondition(lambda self: self.manifest == "ok")
    @rule(how=st.sampled_from(["torn", "zero_hash", "change_value", "counts"]))
    def edit_the_manifest(self, how):
        if edit_manifest(self.root.manifest_path, how):
            self.manifest = "damaged"

    @precondition(lambda self: self.manifest == "ok")
    @rule()
    def delete_the_manifest(self):
        self.root.manifest_path.unlink()
        self.manifest = "absent"

    # -- reading ---------------------------------------------------------------------------------
    @rule(allow_partial=st.booleans())
    def open(self, allow_partial):
        self.check_open(allow_partial)

    def check_open(self, allow_partial):
        """Open the store; the values read, where it opens."""
        if self.manifest != "ok":
            with pytest.raises(SweepStoreError) as e:
                open_sweep(self.root.root, allow_partial=allow_partial)
            if self.manifest == "damaged":
                assert "manifest.json is damaged" in str(e.value) and "the same spec again" in str(e.value)
            elif self.root.chunk_dir.is_dir() and any(self.root.chunk_dir.iterdir()):
                # a store whose description is lost: said so, with the repair
                assert "manifest.json" in str(e.value) and "railgear sweep" in str(e.value), e.value
            return
        n = self.spec.n_chunks
        states = self.states()
        lost = {k: s for k, s in states.items() if s in ("missing", "damaged")}
        tampered = {k: s[1] for k, s in states.items() if isinstance(s, tuple)}
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                ds = open_sweep(self.root.root, allow_partial=allow_partial)
            except SweepStoreError as e:
                assert lost and not allow_partial, e
                self._check_listing(str(e), lost)
                assert "run the same `railgear sweep`" in str(e)
                return
        assert allow_partial or not lost
        told = [w for w in caught if issubclass(w.category, SweepStoreWarning)]
        if lost:
            assert len(told) == 1
            self._check_listing(str(told[0].message), lost)
        else:
            assert not told
        done = {i for k in range(n) if k not in lost for i in self.spec.chunk(k)}
        assert ds.attrs["complete"] == int(not lost) and ds.attrs["n_done"] == len(done)
        return self._check_values(ds, done, tampered)

    def _check_listing(self, message, lost):
        got = listed(message)
        assert set(got) == set(lost), (message, lost)
        for k, why in lost.items():
            assert (got[k] == "missing") == (why == "missing"), (message, lost)

    def _check_values(self, ds, done, tampered):
        spec = self.spec
        index = ds["case_index"].values
        names = [v for v in ds.data_vars if v not in ("chunk", "case_index")]
        values = {}
        for v in names:
            files = [self.path(k).name for k, var in tampered.items() if var == v]
            if files:  # the changed number is refused when its variable is read
                with pytest.raises(SweepStoreError, match=rf"({'|'.join(files)}): variable {v} does not match its checksum.*railgear sweep"):
                    ds[v].values  # noqa: B018
            else:
                values[v] = ds[v].values
        for pos, case in labels(ds, spec):
            i = int(index[pos])
            want = alone(self.name, case)
            if i in done:
                for v, a in values.items():
                    np.testing.assert_array_equal(a[pos], want[v], err_msg=f"{v} of case {i} {case}")
            else:
                assert values["status"][pos] == NOT_COMPUTED and values["message"][pos] == _compute.case_message(NOT_COMPUTED)
                for v in set(values) - {"status", "message"}:
                    assert np.all(np.isnan(values[v][pos])), (v, i)
        return values

    def teardown(self):
        try:
            if getattr(self, "spec", None) is None:
                return
            if self.manifest == "damaged":
                self.repair_manifest_as_told()
            self._run(None)
            assert all(s == "intact" for s in self.states().values()) and not self.root.lock_path.exists()
            got, want = self.check_open(False), _clean(self.name)
            assert sorted(got) == sorted(want)
            for v in want:
                np.testing.assert_array_equal(got[v], want[v], err_msg=v)
        finally:
            shutil.rmtree(self.tmp, ignore_errors=True)


_CLEAN: dict = {}


def _clean(name):
    """The sweep run once, untouched, into its own store."""
    if name not in _CLEAN:
        root = tempfile.mkdtemp(prefix="rg-store-clean-")
        assert run_sweep(SPECS[name], f"{root}/s", progress=False).complete
        ds = open_sweep(f"{root}/s")
        _CLEAN[name] = {v: ds[v].values for v in ds.data_vars if v not in ("chunk", "case_index")}
        shutil.rmtree(root)
    return _CLEAN[name]


@pytest.fixture
def faults(monkeypatch):
    """The stand-in computation and the fault plan, in place of the real ones in every module that holds them."""
    from railgear_jax.study import sweep

    f = Faults(_store.atomic_write)
    monkeypatch.setattr(_store, "atomic_write", f.atomic_write)
    real = _compute.compute_chunk
    for mod in [getattr(sweep, m) for m in dir(sweep) if m.startswith("_") and hasattr(getattr(sweep, m), "__file__")]:
        if getattr(mod, "compute_chunk", None) is real:
            monkeypatch.setattr(mod, "compute_chunk", f.compute_chunk)
    return f


def test_store_reports_exactly_what_it_holds(faults):
    StoreMachine.faults = faults
    run_state_machine_as_test(
        StoreMachine,
        settings=settings(
            max_examples=N_EXAMPLES, stateful_step_count=8, deadline=None, derandomize=True, database=None,
            suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
        ),
    )


# ---- the same steps on the real simulator --------------------------------------------------------
@pytest.mark.slow  # 77 s of CPU (compilation, and each case simulated twice: in the sweep and alone)
def test_interrupted_damaged_and_resumed_real_sweep_holds_each_case_as_computed_alone(tmp_path, monkeypatch):
    """Run one chunk, SIGINT in the next computation, resume one chunk, truncate the first,
    add counts to the manifest, open, resume: every case the store
    reports done equals the simulator's result for that case alone (a spec of it twice, the
    same compiled program), and the lost ones are named, then recomputed."""
    import signal

    from test_sweep_faults import SPEC

    from railgear_jax.study.sweep import ChunkContext, SweepSpec, _runner, compute_chunk

    spec, root = SweepSpec.from_dict(SPEC), tmp_path / "s"
    st_ = _store.Store(root)

    @functools.cache
    def _alone(case):
        one = SweepSpec.from_dict({"sweep": SPEC["sweep"], "fixed": SPEC["fixed"], "case": [dict(case)] * 2})
        ds = compute_chunk(ChunkContext(one), 0)
        return {v: ds[v].values[0] for v in ds.data_vars if v != "chunk"}

    def alone_real(case):
        return _alone(tuple(sorted(case.items())))

    def check(ds, done):
        for pos, case in labels(ds, spec):
            i = int(ds["case_index"].values[pos])
            if i in done:
                want = alone_real(case)
                for v in want:
                    np.testing.assert_array_equal(ds[v].values[pos], want[v], err_msg=f"{v} of {case}")
            else:
                assert ds["status"].values[pos] == NOT_COMPUTED and np.all(np.isnan(ds["rms"].values[pos]))

    assert run_sweep(SPEC, root, progress=False, max_chunks=1).computed == [0]

    def interrupted(ctx, k):
        os.kill(os.getpid(), signal.SIGINT)
        return compute_chunk(ctx, k)

    monkeypatch.setattr(_runner, "compute_chunk", interrupted)
    with pytest.raises(SweepInterrupted):
        run_sweep(SPEC, root, progress=False)
    monkeypatch.undo()
    assert sorted(st_.chunk_files()) == [0]
    assert run_sweep(SPEC, root, progress=False, max_chunks=1).computed == [1]
    truncate(st_.chunk_path(0), 0.5)
    assert not edit_manifest(st_.manifest_path, "counts")
    with pytest.raises(SweepStoreError) as e:
        open_sweep(root)
    assert listed(str(e.value)).keys() == {0, 2} and listed(str(e.value))[2] == "missing"
    with pytest.warns(SweepStoreWarning):
        ds = open_sweep(root, allow_partial=True)
    assert ds.attrs["complete"] == 0
    check(ds, set(spec.chunk(1)))
    rep = run_sweep(SPEC, root, progress=False)
    assert rep.repaired == [0] and rep.computed == [0, 2] and rep.skipped == [1] and rep.complete
    check(open_sweep(root), set(range(spec.n_cases)))
