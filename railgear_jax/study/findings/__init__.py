"""The paper's findings as measured quantities with the paper's claim as a predicate.

`FINDINGS` (one registry, key -> `Finding`) reads a study's summary (`reproduce`'s result,
summary.json) and says by how much each finding holds: e.g. "cf_change_20mm" the vertical
CF change at the largest spall (paper: about +8 %), "cf_linear_in_length" the R^2 of the CF
against length, "cf_speed_slope" the log-log slope of the healthy CF against speed,
"longitudinal_cf_oscillates_more" the longitudinal over the vertical CF spread,
"highpass_rms_orders" the ordering margin of the high-passed RMS. `evaluate(summary)` gives
every verdict (True, False, or None where the study cannot measure it); `reproduce` takes
its printed verdicts from here.

`local_sensitivities(finding, names)` differentiates a finding's short form (e.g.
`short_cf_change`: #3 on a constant-speed window, with the smooth crest factor
`smooth_crest_factor`) with respect to physical assumptions by forward mode, each derivative
scaled by the assumption's plausible range.

`paper_form(vehicle)` is the paper-sized short form (a traction window at 70 km/h, the CF as
CF_64) of #3, #4 and #6's gap (`PAPER_FORM_FINDINGS`); `calibrate()` fits `CALIBRATED_NAMES`
to the paper's sizes through it with optax, and `CALIBRATION` / `CALIBRATED` hold the result
behind `Vehicle.calibrated_to_paper()`.

`span_form(vehicle)` is the short form of the findings that need several speeds or lengths
(#2, #5, #8, #10: `SPAN_FINDINGS`), traction windows at `SPAN_SPEEDS_KMH` and the spall
lengths `SPAN_LENGTHS_MM` at the top speed (`SPAN_CASES`), read by `span_measures`.

`design_spec` writes a Latin hypercube over the leading assumptions (`LEADING`) as a sweep
spec, each point at the cases of a `GlobalForm` (`CONSTANT_FORM`: #3, #4, #6's size at
70 km/h; `SPAN_FORM`: #2, #5, #8, #10 on the span form's windows); `global_study` runs it through the sweep engine and `analyse_global` reads the store:
per finding the fraction of the design where the paper's claim holds, the range reached and
the assumptions that decide it (`GlobalStudy`).
"""

from ..._calibrated import CALIBRATED as CALIBRATED
from ..._calibrated import CALIBRATION as CALIBRATION
from ..._calibrated import calibrated_vehicle as calibrated_vehicle
from ._calibration import CALIBRATED_NAMES as CALIBRATED_NAMES
from ._calibration import calibrate as calibrate
from ._calibration import calibration_loss as calibration_loss
from ._calibration import carried_targets as carried_targets
from ._calibration import from_free as from_free
from ._calibration import loss_function as loss_function
from ._calibration import range_distance as range_distance
from ._calibration import to_free as to_free
from ._global import GlobalStudy as GlobalStudy
from ._global import analyse_global as analyse_global
from ._global import case_keys as case_keys
from ._global import decisive as decisive
from ._global import design_points as design_points
from ._global import design_spec as design_spec
from ._global import global_study as global_study
from ._global import latin_hypercube as latin_hypercube
from ._global import rank_significance as rank_significance
from ._global import spec_toml as spec_toml
from ._global_forms import CONSTANT_FORM as CONSTANT_FORM
from ._global_forms import GLOBAL_DURATION_S as GLOBAL_DURATION_S
from ._global_forms import GLOBAL_FINDINGS as GLOBAL_FINDINGS
from ._global_forms import GLOBAL_LENGTHS_MM as GLOBAL_LENGTHS_MM
from ._global_forms import GLOBAL_SPEED_KMH as GLOBAL_SPEED_KMH
from ._global_forms import GLOBAL_WINDOW_S as GLOBAL_WINDOW_S
from ._global_forms import LEADING as LEADING
from ._global_forms import SPAN_FORM as SPAN_FORM
from ._global_forms import SPAN_LEADING as SPAN_LEADING
from ._global_forms import GlobalForm as GlobalForm
from ._paper_form import PAPER_FORM_COMPONENTS as PAPER_FORM_COMPONENTS
from ._paper_form import PAPER_FORM_FINDINGS as PAPER_FORM_FINDINGS
from ._paper_form import paper_form as paper_form
from ._registry import ABOUT as ABOUT
from ._registry import FINDINGS as FINDINGS
from ._registry import MIN_SPEED_SPAN as MIN_SPEED_SPAN
from ._registry import PAPER_CF_CHANGE as PAPER_CF_CHANGE
from ._registry import PAPER_LONGITUDINAL_GAP as PAPER_LONGITUDINAL_GAP
from ._registry import PAPER_OTHERS_BOUND as PAPER_OTHERS_BOUND
from ._registry import Finding as Finding
from ._registry import Verdict as Verdict
from ._registry import evaluate as evaluate
from ._registry import findings_table as findings_table
from ._registry import smallest_rise as smallest_rise
from ._registry import to_json as to_json
from ._sensitivity import SMOOTH_CF_ORDER as SMOOTH_CF_ORDER
from ._sensitivity import local_sensitivities as local_sensitivities
from ._sensitivity import short_cf_change as short_cf_change
from ._sensitivity import smooth_crest_factor as smooth_crest_factor
from ._span_form import SPAN_CASES as SPAN_CASES
from ._span_form import SPAN_FINDINGS as SPAN_FINDINGS
from ._span_form import SPAN_LENGTHS_MM as SPAN_LENGTHS_MM
from ._span_form import SPAN_SPEEDS_KMH as SPAN_SPEEDS_KMH
from ._span_form import span_form as span_form
from ._span_form import span_indicators as span_indicators
from ._span_form import span_measures as span_measures
