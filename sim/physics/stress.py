"""What a dynamic run may do to the ideal loop: torque limits, a wrong model of the
arm's masses, measurement noise and a controller slower than the physics."""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

from sim.errors import OptionError
from sim.json_document import Document
from sim.limits import MAX_STEPS
from sim.value_checks import check_keys, is_positive, require_at_most, require_whole

MAX_MASS_SCALE = 100.0  # a controller model 100 times too heavy is already absurd


@dataclass(frozen=True)
class Stress:
    """What a dynamic run may do to the ideal loop.

    Attributes:
        torque_limit: Saturation of the motors [N m]: one value for every joint, or one
            per joint in joint order (`for_joints` makes it one per joint); None: none.
        mass_scale: Factor on the masses and inertias of the controller's model of the
            arm; 1 is an exact model, anything else a model mismatch.
        noise: Standard deviations of the measurement noise on q [rad] and omega
            [rad/s] that the controller sees; the physics runs on the true state.
        seed: Seed of the measurement noise.
        control_every: The controller updates every this many physics steps and its
            torques are held in between (1: every step).
    """

    torque_limit: tuple[float, ...] | None = None
    mass_scale: float = 1.0
    noise: tuple[float, float] = (0.0, 0.0)
    seed: int = 0
    control_every: int = 1

    def __post_init__(self) -> None:
        limit = self.torque_limit
        if limit is not None and not (len(limit) >= 1 and all(is_positive(v) for v in limit)):
            raise OptionError(f"torque limit must be finite numbers > 0, got {limit}")
        if not (is_positive(self.mass_scale) and self.mass_scale <= MAX_MASS_SCALE):
            raise OptionError(
                f"mass scale must be a number in (0, {MAX_MASS_SCALE:g}], got {self.mass_scale!r}"
            )
        if not (len(self.noise) == 2 and all(is_positive(v) or v == 0 for v in self.noise)):
            raise OptionError(f"noise must be two finite numbers >= 0, got {self.noise}")
        require_whole("seed", self.seed, 0, OptionError)
        require_whole("control_every", self.control_every, 1, OptionError)
        require_at_most("control_every", self.control_every, MAX_STEPS, "physics steps")

    def for_joints(self, joints: int) -> Stress:
        """This stress for an arm of `joints` joints: a single torque limit repeated for
        each joint, one per joint kept.

        Raises:
            OptionError: The torque limit has neither one value nor one per joint.
        """
        limit = self.torque_limit
        if limit is None or len(limit) == joints:
            return self
        if len(limit) != 1:
            raise OptionError(
                f"torque limit has {len(limit)} values for an arm of {joints} joints; "
                f"allowed: one for every joint or {joints}, one per joint"
            )
        return replace(self, torque_limit=limit * joints)

    @classmethod
    def from_dict(cls, data: Document) -> Stress:
        """From its JSON (`sim.json_document.json_value`), read back from a report.

        Raises:
            SimError: A field is missing or of the wrong type.
        """
        if isinstance(data, dict):  # anything else fails below, in one line
            names = [f.name for f in fields(cls)]
            check_keys(data, names, "settings.stress.", "report", OptionError)
        try:
            limit = data["torque_limit"]
            return cls(
                torque_limit=None if limit is None else _numbers("torque_limit", limit),
                mass_scale=float(data["mass_scale"]),
                noise=_pair("noise", data["noise"]),
                seed=data["seed"],
                control_every=data["control_every"],
            )
        except (KeyError, TypeError, ValueError, IndexError) as err:
            raise OptionError(f"stress settings are not valid: {err!r}") from None


def _numbers(name: str, value: Any) -> tuple[float, ...]:
    """A stored list of numbers (a torque limit per joint) as a tuple."""
    if not (isinstance(value, list | tuple) and value):
        raise OptionError(f"stress setting {name} must be a list of numbers, got {value!r}")
    return tuple(float(v) for v in value)


def _pair(name: str, value: Any) -> tuple[float, float]:
    """A stored pair as two numbers; any other length is refused, not cut to two."""
    if not (isinstance(value, list | tuple) and len(value) == 2):
        raise OptionError(f"stress setting {name} must be two numbers, got {value!r}")
    return float(value[0]), float(value[1])
