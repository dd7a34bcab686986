"""The one registry of vibration indicators: name, function, unit, label, requirements.

Sweeps, `railgear reproduce`, identification and the docs read their indicators from
`INDICATORS`; adding an indicator is one `register_indicator(Indicator(...))` call.

An indicator's function reduces a signal over its last axis (time, or angle for an
order-resampled signal) and broadcasts over the leading axes. `unit` is a template in
which "{u}" stands for the signal's unit ("{u}", "({u})^2", "1").
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from types import MappingProxyType

from ._indicators import crest_factor, kurtosis, peak_to_peak, rms, skewness, variance


PAPER_INDICATORS = ("rms", "kurtosis", "crest_factor", "variance")
"""The paper's four indicators (sec. 4.2), in the paper's order."""


@dataclasses.dataclass(frozen=True)
class Indicator:
    """One vibration indicator.

    Attributes:
        name: the key used in specs, stores and result files (snake case).
        fn: x (..., n) -> (...), pure JAX (jit/vmap/grad-safe).
        unit: unit template, "{u}" for the signal's unit.
        label: the name in plots and tables.
        needs_highpass: meaningful only on a high-passed signal (residual features).
        needs_angle: needs an angle-resampled (order-domain) signal rather than a time record.
    """

    name: str
    fn: Callable
    unit: str
    label: str
    needs_highpass: bool = False
    needs_angle: bool = False

    def __post_init__(self):
        if not self.name.isidentifier():
            raise ValueError(f"indicator name must be an identifier, got {self.name!r}")
        if not callable(self.fn):
            raise TypeError(f"indicator {self.name!r}: fn must be callable, got {type(self.fn).__name__}")


_REGISTRY: dict[str, Indicator] = {}

#: name -> Indicator, read-only view; extend with `register_indicator`.
INDICATORS: Mapping[str, Indicator] = MappingProxyType(_REGISTRY)


def register_indicator(indicator: Indicator, *, replace: bool = False) -> Indicator:
    """Add an indicator to `INDICATORS` (refuses to overwrite one unless `replace`)."""
    if not isinstance(indicator, Indicator):
        raise TypeError(f"expected an Indicator, got {type(indicator).__name__}")
    if indicator.name in _REGISTRY and not replace:
        raise ValueError(f"indicator {indicator.name!r} is already registered (pass replace=True to overwrite)")
    _REGISTRY[indicator.name] = indicator
    return indicator


def indicator_unit(name: str, signal_unit: str) -> str:
    """The unit of indicator `name` computed on a signal in `signal_unit`."""
    return INDICATORS[name].unit.format(u=signal_unit)


for _ind in (
    Indicator("rms", rms, "{u}", "RMS"),
    Indicator("kurtosis", kurtosis, "1", "kurtosis"),
    Indicator("crest_factor", crest_factor, "1", "crest factor"),
    Indicator("variance", variance, "({u})^2", "variance"),
    Indicator("peak_to_peak", peak_to_peak, "{u}", "peak-to-peak"),
    Indicator("skewness", skewness, "1", "skewness"),
):
    register_indicator(_ind)
del _ind
