"""The assumptions calibrated to the paper: the one table behind `Vehicle.calibrated_to_paper()`.

Obtained by `railgear_jax.study.findings.calibrate()` (optax.adam on jax.value_and_grad of the loss on the
paper-sized short form, each value kept in its plausible range by a sigmoid map), run once
with the settings in `CALIBRATION`; `railgear robustness` (full form) runs it again. The
defaults (`railgear_jax.ASSUMPTIONS`) stay the documented ones: this is a named alternative.
It fits the paper form (`paper_form`); the full run at these values moves #3 away from the
paper's size (docs/robustness.md, "Calibration against the paper").
"""

from __future__ import annotations

#: How the calibrated values were obtained: the record of `calibrate()` (the assumptions, the
#: values of the lowest loss, the loss history, the paper form's values per iteration, the short
#: form at the defaults and the carried targets; the defaults and ranges are `ASSUMPTIONS`').
CALIBRATION: dict = {'names': ['gearbox_suspender_lever',
           'primary_bottom_height',
           'primary_longitudinal_stiffness',
           'coupling_torsional_stiffness',
           'face_width'],
 'values': [0.2732069544343736,
            0.5304138088014005,
            8752833.778230138,
            447145.4534131644,
            0.06240924245410858],
 'loss': 0.0007455205727009216,
 'loss_at_defaults': 0.25924099989390964,
 'best_iteration': 10,
 'loss_history': [0.25924099989390964,
                  0.42736530136114803,
                  0.1253186057749778,
                  0.09939977467306767,
                  0.2881809420999775,
                  0.24871749967690163,
                  0.073376188086379,
                  0.019864825467686358,
                  0.05145558262400116,
                  0.015533831243629032,
                  0.0007455205727009216,
                  0.004615453384295289],
 'components': ['cf_vertical', 'rms_vertical', 'kurtosis_vertical', 'variance_vertical', 'cf_longitudinal'],
 'short_at_defaults': [2.297696113747525,
                       0.12045052793331798,
                       0.14319007794366553,
                       0.24106286443325928,
                       1.2169926657823218],
 'targets': [2.596266795194943,
             0.7389602940694354,
             0.4664171919989105,
             0.7371953040772454,
             2.414667987663337],
 'form_history': [[2.297696113989182,
                   0.12045052793221431,
                   0.14319007793240915,
                   0.24106286443104666,
                   1.2169926659884505],
                  [4.1409343729489905,
                   0.1375700547819198,
                   0.1881255187476013,
                   0.27536971305557745,
                   1.7605146321866536],
                  [3.215629381084835,
                   0.14574940402286382,
                   0.20364827574543376,
                   0.291747655701621,
                   1.7831122768961079],
                  [3.071627965789491,
                   0.15176381313295978,
                   0.23092146938227393,
                   0.30377708829986644,
                   1.794910062349658],
                  [3.911608580334527,
                   0.15679900254578355,
                   0.2536717670567799,
                   0.31387008952539114,
                   1.986046514627714],
                  [3.851185217869497,
                   0.1619497563150211,
                   0.272468525056952,
                   0.32418767056966213,
                   2.1180912527336124],
                  [3.24012982017818,
                   0.16607752248011434,
                   0.2858569538507904,
                   0.33245072248692825,
                   2.151543218750414],
                  [2.62548059331644,
                   0.17041612333101758,
                   0.28515400025877896,
                   0.341141201603947,
                   2.0754246423886236],
                  [3.1771346931690543,
                   0.1764041852832203,
                   0.2850482560324558,
                   0.3531466766242264,
                   2.32433274607962],
                  [2.9149108584830437,
                   0.18200940266547563,
                   0.2870812814040824,
                   0.3643873193950967,
                   2.3622759506600564],
                  [2.5630455890039805,
                   0.18785069003681956,
                   0.2913092382554469,
                   0.37610390597338583,
                   2.3564254597523555],
                  [2.6648784963754752,
                   0.19247275062340588,
                   0.3038448777483445,
                   0.3853729692384058,
                   2.2635424883943793]],
 'optimizer': 'optax.adam(learning_rate=0.3), 12 iterations',
 'wall_s': 648.4,
 'machine': 'AMD EPYC, 2 cores shared with other work (load average about 5)',
 'form': 'paper_form defaults: 0.05 s held at 70 km/h, 0.75 s of full traction, indicators over the last 0.5 '
         's, CF_64'}

#: Assumption name -> calibrated value (SI, the entry's unit).
CALIBRATED: dict[str, float] = dict(zip(CALIBRATION["names"], CALIBRATION["values"]))


def calibrated_vehicle(vehicle=None):
    """`vehicle` (default `Vehicle()`) with every `CALIBRATED` assumption set to its value."""
    from ._assumption_model import with_assumption
    from .vehicle import Vehicle

    vehicle = Vehicle() if vehicle is None else vehicle
    for name, value in CALIBRATED.items():
        vehicle = with_assumption(vehicle, name, value)
    return vehicle
