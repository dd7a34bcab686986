"""Status codes of a simulated case, as data: one table for the simulator, sweeps and
identification.

A case's `status` is 0 when its numbers can be trusted; any other value says why not.
Codes >= 1 are diffrax's failure results (`diffrax.RESULTS`, fixed steps make them rare);
negative codes are the package's own.
"""

from __future__ import annotations

import enum


class Status(enum.IntEnum):
    """Why a case's numbers can or cannot be trusted (stored as int32 per case)."""

    OK = 0
    SOLVER_FAILED = 1
    NONFINITE = -1
    NO_STEADY_STATE = -2
    DIVERGED = -3
    INVALID_INPUT = -10
    NOT_COMPUTED = -11

    @property
    def meaning(self) -> str:
        return STATUS_MEANING[int(self)]


#: code -> one-line meaning, for attributes, logs and messages.
STATUS_MEANING: dict[int, str] = {
    Status.OK: "success",
    Status.SOLVER_FAILED: "the ODE solver reported a failure (diffrax RESULTS code >= 1)",
    Status.NONFINITE: "non-finite state during the run",
    Status.NO_STEADY_STATE: "the steady state at t = 0 was not found (equilibrium residual above tolerance)",
    Status.DIVERGED: "the state left its physical bound during the run (step too large or unstable model)",
    Status.INVALID_INPUT: "invalid input: the case was refused before the run",
    Status.NOT_COMPUTED: "not computed (yet)",
}


def status_message(code: int) -> str:
    """The meaning of a status code; codes >= 1 are diffrax failure results."""
    code = int(code)
    if code in STATUS_MEANING:
        return STATUS_MEANING[code]
    if code > 0:
        return f"{STATUS_MEANING[Status.SOLVER_FAILED]}: code {code}"
    return f"unknown status {code}"
