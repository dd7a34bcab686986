"""Which of the paper's findings survive the parameters it does not give.

`robustness(out, config)` writes into folder `out`, in four resumable stages:

1. **sensitivities** — `sensitivities.csv` and `tornado_<finding>.png`: for each finding a
   short form measures (the paper-sized form, `railgear_jax.study.findings.PAPER_FORM_FINDINGS`:
   #3, #4, #6's gap; the span form, `SPAN_FINDINGS`: #2, #5, #8, #10), (high - low)
   dF/dtheta of each assumption by forward mode, ranked, and the finding with that
   assumption at its low and at its high end, one at a time.
2. **calibration** — `calibration.json`, `calibration.csv`: the assumptions fitted to the
   paper's sizes (`calibrate`; the quick form reports the stored table `CALIBRATION`), each
   value's distance from its default in units of its range, the loss.
3. **global** — `global.csv`, `global_indices.png`: a Latin hypercube over the leading six
   (`LEADING`) at each global form (`CONSTANT_FORM`: #3, #4, #6's gap; `SPAN_FORM`: #2, #5,
   #8, #10) through the sweep engine (its stores resume on their own); per finding the
   fraction of the design where the claim holds, its range, and the rank correlation and
   standardized regression coefficient of each assumption.
4. **comparison** — `comparison.csv`: every finding's verdict (the findings registry on
   `reproduce`) at the defaults and at the calibrated values, and "holds across the plausible
   ranges?" to first order (the value at the defaults +- its summed |scaled sensitivities|
   against the predicate), one at a time ("holds at every range end?": the value carried to
   each end by the short form's ratio) and globally (the global study's fraction); each only
   for the findings with a short form.

`QUICK` (the leading six assumptions, the stored calibration, 8 global points, `reproduce`'s
quick form) and `FULL` (every physical Vehicle assumption, the calibration run again, 64
global points, the paper's run);
`railgear robustness --out DIR [--quick]` runs them.
"""

from ._config import FULL as FULL
from ._config import LEADING_NAMES as LEADING_NAMES
from ._config import QUICK as QUICK
from ._config import RobustnessConfig as RobustnessConfig
from ._config import vehicle_assumptions as vehicle_assumptions
from ._outputs import CALIBRATION_COLUMNS as CALIBRATION_COLUMNS
from ._outputs import COMPARISON_COLUMNS as COMPARISON_COLUMNS
from ._outputs import GLOBAL_COLUMNS as GLOBAL_COLUMNS
from ._outputs import SENSITIVITY_COLUMNS as SENSITIVITY_COLUMNS
from ._study import compute_global as compute_global
from ._study import compute_sensitivities as compute_sensitivities
from ._study import robustness as robustness
from ._study import sensitivity_findings as sensitivity_findings
