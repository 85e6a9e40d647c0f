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

"At rest" is |w_j| below a rest speed on both models; on the kinematic model the
curvature of the potential also has to say that the state stopped by a minimum rather
than creeps past a saddle (`sim.integrate.judge.judge`).

A run that is several at once takes the first of: contact, failed, saturated, crossed,
then how it stood at t_final (reached, trapped, moving). Saturation outranks crossing and
the end state because a law whose torques were cut is not the law that was derived, but
a run that reached the target under a limit is `reached`.
"""

from __future__ import annotations

from typing import Literal, get_args

from sim.stop import Stop

Outcome = Literal["reached", "trapped", "moving", "contact", "saturated", "crossed", "failed"]
OUTCOMES: tuple[Outcome, ...] = get_args(Outcome)
# The outcomes a kinematic run can have (no contact, no torque): its maps list these.
KINEMATIC_OUTCOMES: tuple[Outcome, ...] = ("reached", "trapped", "moving", "crossed", "failed")
# One letter per outcome, for the grids of the JSON summaries.
LETTERS = dict(zip(OUTCOMES, "RTMCSXF", strict=True))
EndState = Literal["reached", "trapped", "moving"]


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
