"""The paper's Section 4 study in one call: Figs. 4-6 and 8-14, their data and `summary.json`.

`reproduce(out, config, vehicle=...)` runs three stages, each writing its files into `out`:

1. **tvms** (`_study`) — Figs. 4-6 (TVMS against spall length, width, depth) of the
   vehicle's gear pair, by `_tvms_study.run_study`.
2. **simulation** (`_runs`) — the paper's traction run for every spall length of
   `config.lengths_mm` (width = depth = 4 mm, pinion tooth 0 of the first drive, wheelset 1)
   on a smooth track and on the irregular one, as **one** batched `simulate` call
   (2 x len(lengths) cases, vmapped in lockstep). The solver and step are `simulate`'s
   defaults (recorded in summary.json). Written to `signals.nc`: the first gearbox
   housing's vertical and longitudinal accelerations, the speed, the distance and
   wheelset 1's creep velocity (for its rolling angle); dims track, spall_length_mm, time.
3. **analysis** (`_analysis`: the typed results of `_indicator_results` and `_spectral`) and
   **figures** (`_figures`):

   ====================  ==========================================================  ==========
   file                  content (paper)                                             data
   ====================  ==========================================================  ==========
   fig8_vertical_...     RMS, kurtosis, CF, VAR, eq. (30) change vs length, last      .csv
                         `last_s` s, smooth track, vertical (Fig. 8)
   fig9_cf_vertical      CF every `window_s` s through the run, smooth / irregular    .csv
                         (Fig. 9 a/b)
   fig10_longitudinal..  as Fig. 8, longitudinal (Fig. 10)                            .csv
   fig11_cf_longit...    as Fig. 9, longitudinal (Fig. 11)                            .csv
   fig12_spectrograms    healthy vs the largest spall, smooth track (Fig. 12)         .nc
   fig13_time_histories  raw smooth, raw irregular, 350 Hz high-passed irregular       .nc
                         (Fig. 13)
   fig14_filtered_...    the four indicators of the high-passed irregular-track        .csv
                         signal every `window_s` s (Fig. 14)
   ====================  ==========================================================  ==========

   and `summary.json`: every number behind the figures, the derived findings the paper
   states (monotonicity, linearity, speed dependence, sideband energies) and `headline`,
   the lines `railgear reproduce` prints.

`config` (`_config`): `FULL` (the paper's run) or `QUICK` (a short run at the paper's
speeds). The vehicle: any `Vehicle`; `vehicle_from_spec(path)` reads a TOML file of dotted
leaf paths -> SI values (`railgear reproduce --vehicle-spec FILE.toml`).

Units: SI everywhere in the computation; mm (spall sizes) and km/h (speeds) only in
coordinates, file columns and labels, where the name says so (`..._mm`, `..._kmh`).
"""

from ._analysis import Analysis as Analysis
from ._analysis import analyse as analyse
from ._config import FULL as FULL
from ._config import QUICK as QUICK
from ._config import SIMULATION_FILES as SIMULATION_FILES
from ._config import TVMS_FILES as TVMS_FILES
from ._config import StudyConfig as StudyConfig
from ._config import load_vehicle_spec as load_vehicle_spec
from ._config import vehicle_from_spec as vehicle_from_spec
from ._figures import FIGURES as FIGURES
from ._figures import write_figures as write_figures
from ._runs import faded_profile as faded_profile
from ._runs import run_simulations as run_simulations
from ._runs import study_scenario as study_scenario
from ._runs import study_spalls as study_spalls
from ._runs import study_tracks as study_tracks
from ._spectral import pinion_angle as pinion_angle
from ._spectral import sideband_summary as sideband_summary
from ._statistics import linearity_r2 as linearity_r2
from ._statistics import loglog_slope as loglog_slope
from ._statistics import spread as spread
from ._study import headline as headline
from ._study import reproduce as reproduce
