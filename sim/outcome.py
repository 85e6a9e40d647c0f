"""How a run ended: one vocabulary for the kinematic model and MuJoCo, one priority rule.

Every run, on either model, for a single run, a map, a stress ladder or grid, ends in
exactly one of `OUTCOMES`:

| outcome     | meaning                                                            | where  |
|-------------|--------------------------------------------------------------------|--------|
| `reached`   | at t_final within the reach tolerance of the target                | both   |
| `trapped`   | at t_final at rest, not at the target                              | both   |
| `moving`    | at t_final neither                                                 | both   |
| `crossed`   | a W_i reached 0 at a step: the state left D(V) and the run stopped | both   |
| `contact`   | an arm geom touched an obstacle (the first contact decides)        | MuJoCo |
| `saturated` | a torque limit was hit and the run did not reach the target        | MuJoCo |
| `failed`    | the run could not go on: solver, non-finite state, MuJoCo warned   | both   |

How a run stood at its last state (`end_state`) is one rule on both models, with the
thresholds of this module: `reached` near the target (within `REACH_TOLERANCE`) where
what the model knows says it stays there, `trapped` elsewhere at rest, else `moving`. At
rest is every |w_j| below `REST_SPEED`. The kinematic model knows more: the curvature of
the potential says whether a slow state settles at the target, and whether it stopped by
a minimum (a Newton step to it below `REST_ANGLE`) rather than creeps past a saddle
(`sim.integrate.judge`, which calls the rule compiled); a fast state there is neither
settled nor at rest. MuJoCo's runs have no potential to consult: near counts as settled.

A run that is several at once takes the first of: contact, failed, saturated, crossed,
then how it stood at t_final (reached, trapped, moving). Saturation outranks crossing and
the end state because a law whose torques were cut is not the law that was derived, but
a run that reached the target under a limit is `reached`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, get_args

import numba
import numpy as np
from numpy.typing import ArrayLike

from sim.json_document import named
from sim.stop import Stop

Outcome = Literal["reached", "trapped", "moving", "contact", "saturated", "crossed", "failed"]
OUTCOMES: tuple[Outcome, ...] = get_args(Outcome)
# The outcomes a kinematic run can have (no contact, no torque): its maps list these.
KINEMATIC_OUTCOMES: tuple[Outcome, ...] = ("reached", "trapped", "moving", "crossed", "failed")
# One letter per outcome, for the grids of the JSON summaries.
LETTERS = dict(zip(OUTCOMES, "RTMCSXF", strict=True))
EndState = Literal["reached", "trapped", "moving"]
# The end states lead OUTCOMES in the same order: one index names both.
END_STATES: tuple[EndState, ...] = get_args(EndState)
# The kinematic outcomes as indices into OUTCOMES: a batch keeps them in an int8 array.
REACHED, TRAPPED, MOVING, CROSSED, FAILED = (OUTCOMES.index(o) for o in KINEMATIC_OUTCOMES)

REACH_TOLERANCE = 0.01  # [m]: a run that ends this near the target has reached it
REST_SPEED = 1e-3  # [rad/s]: joint rates below which a state can be at rest
# [rad]: the Newton step to the potential's nearby minimum below which a slow kinematic
# state has stopped there
REST_ANGLE = 1e-3
# A redundant arm's H away from the target: eigenvalues within this fraction of the
# largest count as flat, not as descent (H comes from forward differences).
FLAT = 1e-6


def end_state(near: bool, settles: bool, at_rest: bool) -> int:
    """How a run stood at its last state: REACHED, TRAPPED or MOVING (module docstring).

    Args:
        near: The end-effector is within the reach tolerance of the target.
        settles: What the model knows says it stays there (the kinematic model: slow,
            the potential's curvature at a minimum and the point it settles at near too).
        at_rest: It has stopped (every |w_j| < REST_SPEED; the kinematic model: by a
            minimum of the potential too).
    """
    if near and settles:
        return REACHED
    if not near and at_rest:
        return TRAPPED
    return MOVING


# The same rule for the compiled integrator's judge.
end_state_compiled = numba.njit(cache=True)(end_state)


def judge_end(
    distance: float,
    w: ArrayLike,
    tolerance: float = REACH_TOLERANCE,
    rest_speed: float = REST_SPEED,
) -> EndState:
    """`end_state` of a run whose model has no potential to consult (MuJoCo, and a
    kinematic law other than the paper's): near counts as settled.

    Args:
        distance: The end-effector's last distance to the target [m].
        w: The last joint rates [rad/s].
        tolerance: The reach tolerance [m].
        rest_speed: The rest speed [rad/s].
    """
    at_rest = bool(np.all(np.abs(np.asarray(w, dtype=float)) < rest_speed))
    return END_STATES[end_state(bool(distance < tolerance), True, at_rest)]


def decide(
    end: EndState, stop: Stop | None = None, contact: bool = False, saturated: bool = False
) -> Outcome:
    """The outcome of a run by the module's priority rule.

    Args:
        end: How the run stood at its last state (ignored when it stopped early).
        stop: Why it stopped early, or None.
        contact: An arm geom touched an obstacle.
        saturated: A torque limit was hit at some step.
    """
    if contact:
        return "contact"
    if stop is not None and stop.kind != "crossed":
        return "failed"
    if saturated and (stop is not None or end != "reached"):
        return "saturated"
    if stop is not None:
        return "crossed"
    return end


def legend(outcomes: tuple[Outcome, ...] = OUTCOMES) -> dict[str, str]:
    """Letter -> outcome, for a JSON grid of letters."""
    return {LETTERS[o]: o for o in outcomes}


@dataclass(frozen=True)
class OutcomeFlags:
    """What decided an outcome (`decide`), as a report's `outcome_flags` holds it.

    Attributes:
        end: How the run stood at its last state.
        contact: An arm geom touched an obstacle.
        saturated: A torque limit was hit at some step.
        stop: Why it stopped early (`Stop.kind`), or None.
    """

    end: EndState
    contact: bool
    saturated: bool
    stop: str | None


@dataclass(frozen=True)
class Verdict:
    """How a run ended, and what decided it; a report writes `outcome` and
    `outcome_flags` at its top level.

    Attributes:
        outcome: The outcome by the priority rule.
        flags: What decided it.
    """

    outcome: Outcome
    flags: OutcomeFlags = field(metadata=named("outcome_flags"))

    @classmethod
    def of(
        cls,
        end: EndState,
        stop: Stop | None = None,
        contact: bool = False,
        saturated: bool = False,
    ) -> Verdict:
        """The verdict of a run that stood as `end` at its last state (`decide`'s args)."""
        outcome = decide(end, stop, contact, saturated)
        kind = None if stop is None else stop.kind
        return cls(outcome, OutcomeFlags(end, contact, saturated, kind))
