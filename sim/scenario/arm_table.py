"""A scenario file's `[arm]` table and its `model` key: the link lengths, and the arm's
MJCF (read for as many hinges) or the arm generated from the table."""

from __future__ import annotations

from pathlib import Path

from controller import ParameterError
from controller.params import MAX_LINKS
from sim.arm_mjcf import ArmProperties, read_arm_properties
from sim.arm_model import LINK_MASS, LINK_RADIUS, ArmDesign
from sim.errors import ScenarioError
from sim.folders import MODELS_DIR
from sim.json_document import Document
from sim.scenario.fields import number, require


def link_lengths(arm_t: Document, src: str) -> tuple[float, ...]:
    """The link lengths of `[arm]`: `lengths`, or the two-link spelling `l1`, `l2` [m]."""
    if "lengths" not in arm_t:
        if "l1" not in arm_t and "l2" not in arm_t:
            raise ScenarioError(
                f"{src}: missing field 'arm.lengths' (or, for two links, 'arm.l1' and 'arm.l2')"
            )
        return tuple(
            number(require(arm_t, key, "arm", src), f"arm.{key}", src, positive=True)
            for key in ("l1", "l2")
        )
    if "l1" in arm_t or "l2" in arm_t:
        raise ScenarioError(
            f"{src}: arm.lengths and arm.l1, arm.l2 given; allowed: one of the two"
        )
    value = arm_t["lengths"]
    if not isinstance(value, list) or not 2 <= len(value) <= MAX_LINKS:
        got = f"{len(value)} values" if isinstance(value, list) else repr(value)
        raise ScenarioError(
            f"{src}: arm.lengths must be a list of 2 to {MAX_LINKS} link lengths [m], got {got}"
        )
    return tuple(number(v, f"arm.lengths[{i}]", src, positive=True) for i, v in enumerate(value))


def arm_of(
    data: Document,
    arm_t: Document,
    lengths: tuple[float, ...],
    path: Path,
    src: str,
) -> tuple[Path | None, ArmProperties]:
    """The arm's MJCF (None: generated) and its properties: the file `model` names, read
    for as many hinges as `lengths`; without one, an arm generated from `[arm]`."""
    if "model" in data:
        for key in ("radius", "masses"):
            if key in arm_t:
                raise ScenarioError(
                    f"{src}: arm.{key} is an input of a generated arm, and 'model' names "
                    f"an MJCF, which gives its own; allowed: one of the two"
                )
        model_path = _model_path(data["model"], path)
        return model_path, read_arm_properties(model_path, len(lengths))
    radius = number(arm_t.get("radius", LINK_RADIUS), "arm.radius", src, positive=True)
    masses = arm_t.get("masses", [LINK_MASS] * len(lengths))
    if not isinstance(masses, list) or len(masses) != len(lengths):
        got = f"{len(masses)} values" if isinstance(masses, list) else repr(masses)
        raise ScenarioError(
            f"{src}: arm.masses must be a list of {len(lengths)} masses [kg], one per "
            f"link, got {got}"
        )
    try:
        design = ArmDesign(
            lengths,
            radius,
            tuple(number(m, f"arm.masses[{i}]", src, positive=True) for i, m in enumerate(masses)),
        )
    except ParameterError as err:
        raise ScenarioError(f"{src}: arm: {err}") from None
    return None, design.properties()


def _model_path(value: str, scenario_path: Path) -> Path:
    beside = scenario_path.parent / value
    candidate = beside if beside.is_file() else MODELS_DIR / value
    if not candidate.is_file():
        raise ScenarioError(
            f"scenario {scenario_path}: model '{value}' not found beside the scenario "
            f"or in {MODELS_DIR}"
        )
    return candidate
