"""What a scenario file says: `ScenarioSpec`, its fields checked on construction
(`check_fields`), and the scenario as a document again (`resolved`), every default
filled in. What is built from it is `arm_files`', `avoidance`'s and `law_setup`'s, and
the checks that need that are `checks`' (`sim.scenario`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Self

import numpy as np

from controller import ArmGeometry, Gains, Rectangle, Target, forward_kinematics
from controller.obstacles import Obstacle
from sim.arm_mjcf import ArmProperties, link_count_error
from sim.arm_model import ArmDesign
from sim.choices import VARIANTS, Variant
from sim.errors import OptionError, ScenarioError
from sim.folders import MODELS_DIR
from sim.json_document import Document
from sim.laws import LawEntry, agreeing, law_entry, law_names, switch_law
from sim.limits import MAX_GAIN, MAX_NAME, MAX_RATE, MAX_STEPS, MAX_T_FINAL
from sim.scenario.obstacles import obstacle_table
from sim.value_checks import is_number, require_at_most, require_positive


@dataclass(frozen=True)
class ScenarioSpec:
    """What a scenario file says, checked field by field (`check_fields`).

    Attributes:
        name: Short name, used for output files.
        description: One line for humans.
        source: The file it was read from.
        model_path: The arm MJCF; None: the arm is generated from `arm` (`sim.arm_model`).
        arm: Physical properties read from the (given or generated) MJCF.
        geometry: Link lengths (equal to the MJCF's).
        rectangle: Walls, or None.
        obstacles: Obstacles of the registered kinds, fixed or moving (`[[obstacle]]`),
            beside or instead of the walls.
        target: Planar target.
        theta0: Initial joint angles [rad].
        omega0: Initial joint rates [rad/s].
        theta0_deg: theta0 as written in the file [deg], so a report can restate it exactly.
        omega0_deg: omega0 as written in the file [deg/s].
        ee0: Initial (x1, x2) as printed in the file, or None to start at FK(theta0) [m].
        gains: alpha.
        beta: Control parameter per avoidance function name (the others get
            `sim.scenario.avoidance.DEFAULT_BETA`).
        clearance_beta: Betas that replace those of `beta` in the clearance variant.
        without: Avoidance functions left out of the law: neither repelled from nor
            watched (to see what one of them prevents).
        variant: "paper" (the literal W_i) or "clearance" (thickness-aware margins).
        safety_margin: Gap kept by the clearance variant beyond the link radius [m].
        t_final: Default end of a run [s].
        dt: Physics timestep of dynamic runs [s].
        gravity: Whether gravity (-9.81 m/s^2 along -y) acts in dynamic runs.
        law: The law that runs: a registered name (`sim.laws`) or `PATH.py:ClassName`.
        law_params: The parameters of every registered law with a table of its own, by
            name (a file's `[law.NAME]`, or the law's defaults).
        entry: The law's entry, registered or of a file (`sim.laws.resolve_law`): what
            the scenario asks of its law.
    """

    name: str
    description: str
    source: Path
    model_path: Path | None
    arm: ArmProperties
    geometry: ArmGeometry
    rectangle: Rectangle | None
    target: Target
    theta0: tuple[float, ...]
    omega0: tuple[float, ...]
    theta0_deg: tuple[float, ...]
    omega0_deg: tuple[float, ...]
    ee0: tuple[float, float] | None
    gains: Gains
    beta: tuple[tuple[str, float], ...]
    clearance_beta: tuple[tuple[str, float], ...]
    variant: Variant
    safety_margin: float
    t_final: float
    dt: float
    gravity: bool
    law: str = "lyapunov"
    law_params: tuple[tuple[str, Any], ...] = ()
    entry: LawEntry = field(default_factory=lambda: law_entry("lyapunov"), hash=False)
    without: tuple[str, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()

    def __post_init__(self) -> None:
        src = f"scenario {self.source}"
        object.__setattr__(self, "entry", agreeing(self.law, self.entry, src))
        check_fields(self, src)

    @property
    def model_label(self) -> str:
        """How messages name the arm model: "model PATH", or the generated arm."""
        if self.model_path is None:
            return ArmDesign.of(self.arm).label
        return f"model {self.model_path}"

    def params_of(self, law: str) -> Any:
        """The parameters of a registered law: the file's table, or its defaults."""
        return law_entry(law).setup_params(dict(self.law_params), self.geometry.joints)

    @property
    def law_label(self) -> str:
        """The law as output names and titles give it: its registered name, or a file
        law's class name."""
        return self.entry.label

    @property
    def batched(self) -> bool:
        """Whether the batched kinematic integrator runs the scenario's law."""
        return self.entry.batched

    def law_description(self) -> Document:
        """Which law runs, with its parameters, as reports state it."""
        if self.law == "lyapunov":  # its parameters are the scenario's own gains
            return {"name": "lyapunov", "alpha": list(self.gains.alpha)}
        return self.entry.reported(dict(self.law_params), self.geometry.joints)

    def with_law(self, law: str, base: Path | None = None) -> Self:
        """The same scenario run by another law (a registered name, or `PATH.py:Class`
        with PATH relative to `base`, the working folder by default), validated again."""
        src, folder = f"scenario {self.source}", Path.cwd() if base is None else base
        return replace(self, law=law, entry=switch_law(self.entry, law, folder, src))

    def with_variant(self, variant: Variant) -> Self:
        """The same scenario with another avoidance variant, validated again."""
        return replace(self, variant=variant)

    def initial_state(self, fk_start: bool) -> np.ndarray:
        """x(0) = (x1, x2, theta1, theta2, omega1, omega2) of system (4) (6,)."""
        return np.concatenate((self.initial_ee(fk_start), self.theta0, self.omega0))

    def initial_ee(self, fk_start: bool) -> np.ndarray:
        """Initial (x1, x2): FK(theta0) when asked or when the file gives none [m]."""
        fk = forward_kinematics(self.geometry, np.array(self.theta0))
        return fk if fk_start or self.ee0 is None else np.array(self.ee0)

    def resolved(self) -> Document:
        """The scenario as a scenario-file document, every default filled in.

        `parse_scenario(scenario.resolved(), path)` gives the same scenario back, which is
        what lets a run be repeated from its report alone.
        """
        document: Document = {
            "name": self.name,
            "description": self.description,
            **({} if self.model_path is None else {"model": _model_reference(self.model_path)}),
            "t_final": self.t_final,
            "arm": self._arm_document(),
            "target": {"x": self.target.x, "y": self.target.y},
            "initial": {"theta_deg": list(self.theta0_deg), "omega_deg": list(self.omega0_deg)},
            "gains": {"alpha": list(self.gains.alpha)},
            "beta": dict(self.beta),
            "avoidance": {
                "variant": self.variant,
                "safety_margin": self.safety_margin,
                "clearance_beta": dict(self.clearance_beta),
                **({"without": list(self.without)} if self.without else {}),
            },
            "physics": {"dt": self.dt, "gravity": self.gravity},
            "law": self._law_document(),
        }
        if self.rectangle is not None:
            document["rectangle"] = {"a": self.rectangle.a, "b": self.rectangle.b}
        if self.obstacles:
            document["obstacle"] = [obstacle_table(o) for o in self.obstacles]
        if self.ee0 is not None:
            document["initial"]["ee"] = list(self.ee0)
        return document

    def _arm_document(self) -> Document:
        """`[arm]` of the resolved scenario: a generated arm's every input; a given
        model's lengths, in the two-link spelling for two (as every committed report)."""
        if self.model_path is None:
            return {
                "lengths": list(self.arm.lengths),
                "radius": self.arm.link_radius,
                "masses": list(self.arm.masses),
            }
        if self.geometry.joints == 2:
            return dict(zip(("l1", "l2"), self.geometry.lengths, strict=True))
        return {"lengths": list(self.geometry.lengths)}

    def _law_document(self) -> Document:
        """`[law]` of the resolved scenario: the name and every registered law's table;
        a file law by its absolute path, its hash and its own table."""
        document: Document = {"name": self.law, **self.entry.resolved()}
        for name in law_names():
            entry = law_entry(name)
            if entry.params is not None:
                document[name] = entry.document(self.params_of(name))
        return document


def _model_reference(model_path: Path) -> str:
    """How a scenario document names its model: relative to models/ when it is there."""
    try:
        return str(model_path.resolve().relative_to(MODELS_DIR))
    except ValueError:
        return str(model_path.resolve())


def check_fields(s: ScenarioSpec, src: str) -> None:
    """What the fields of a scenario must satisfy however it was made (from a file, by
    `replace`): names that name files, known variants, the caps on its numbers, and
    the arm's lengths those of its model. Field types are the parser's business (it
    names the field)."""
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", s.name):
        raise ScenarioError(
            f"{src}: name {s.name!r} must be letters, digits, '_', '-' or '.' (it names files)"
        )
    if s.variant not in VARIANTS:
        raise ScenarioError(
            f"{src}: avoidance.variant must be one of {VARIANTS}, got {s.variant!r}"
        )
    if not (is_number(s.safety_margin) and s.safety_margin >= 0):
        raise ScenarioError(
            f"{src}: avoidance.safety_margin must be >= 0, got {s.safety_margin!r}"
        )
    if len(s.name) > MAX_NAME:
        raise ScenarioError(f"{src}: name has {len(s.name)} characters; allowed: {MAX_NAME}")
    require_positive(f"{src}: t_final", s.t_final, ScenarioError)
    require_positive(f"{src}: physics.dt", s.dt, ScenarioError)
    largest_beta = max((b for _, b in s.beta + s.clearance_beta), default=0.0)
    limits = (
        ("t_final", s.t_final, MAX_T_FINAL, "s"),
        ("t_final / physics.dt", s.t_final / s.dt, MAX_STEPS, "physics steps"),
        ("gains.alpha", max(s.gains.alpha), MAX_GAIN, "1/s"),
        *(
            (f"the largest {law_entry(n).table} gain", max(law_entry(n).numbers(p)), MAX_GAIN, "")
            for n, p in s.law_params
        ),
        ("the largest beta", largest_beta, MAX_GAIN, ""),
        ("initial.omega_deg", max(map(abs, s.omega0_deg)), MAX_RATE, "deg/s"),
    )
    for what, value, cap, unit in limits:
        try:
            require_at_most(f"{src}: {what}", value, cap, unit)
        except OptionError as err:
            raise ScenarioError(str(err)) from None
    if not isinstance(s.gravity, bool):
        raise ScenarioError(f"{src}: physics.gravity must be true or false, got {s.gravity!r}")
    if s.arm.links != s.geometry.joints:
        raise link_count_error(f"{src}: {s.model_label}", s.arm.links, s.geometry.joints)
    pairs = zip(s.geometry.lengths, s.arm.lengths, strict=True)
    for k, (value, in_model) in enumerate(pairs, start=1):
        if abs(value - in_model) > 1e-9:
            key = f"l{k}" if s.geometry.joints == 2 else f"lengths[{k - 1}]"
            raise ScenarioError(
                f"{src}: arm.{key} = {value} but {s.model_label} has l{k} = {in_model}; "
                "the two must agree"
            )
