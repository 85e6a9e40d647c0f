"""Scenario files: geometry, target, initial state, beta per avoidance function, alpha.

A scenario is a TOML file (the built-in ones are `models/scenario1.toml` and
`models/scenario2.toml`; copy one to make your own). It names the arm MJCF it runs on;
the MuJoCo scene (`sim.physics.scene`) is built from the two, so both modes read one source.
Angles in the file are in degrees, which writes the paper's values exactly.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from controller import (
    ArmGeometry,
    AvoidanceTerm,
    Gains,
    LyapunovController,
    Margins,
    ParameterError,
    Rectangle,
    Target,
    forward_kinematics,
    inverse_kinematics,
    paper_avoidance_functions,
)
from controller.kinematics import elbow_position
from sim.common import MODELS_DIR, VARIANTS, Variant, is_number, require_positive
from sim.errors import OutsideDomain, ScenarioError
from sim.physics.arm import ArmProperties, read_arm_properties

BUILTIN = ("scenario1", "scenario2")
# How far a scenario's printed initial (x1, x2) may sit from FK of its angles [m]:
# Table V rounds FK(7 pi/18, -2 pi/3) = (2.9544, 0.5209) to two decimals.
EE_TOLERANCE = 0.01

_SCHEMA: dict[str, Any] = {
    "name": str,
    "description": str,
    "model": str,
    "t_final": float,
    "arm": {"l1": float, "l2": float},
    "rectangle": {"a": float, "b": float},
    "target": {"x": float, "y": float},
    "initial": {"theta_deg": list, "omega_deg": list, "ee": list},
    "gains": {"alpha": list},
    "beta": dict,
    "avoidance": {"variant": str, "safety_margin": float, "clearance_beta": dict},
    "physics": {"dt": float, "gravity": bool},
}
_REQUIRED = ("arm", "target", "initial", "gains", "beta")


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.

    Attributes:
        name: Short name, used for output files.
        description: One line for humans.
        source: The file it was read from.
        model_path: The arm MJCF.
        arm: Physical properties read from the MJCF.
        geometry: Link lengths (equal to the MJCF's).
        rectangle: Walls, or None.
        target: Planar target.
        theta0: Initial joint angles [rad].
        omega0: Initial joint rates [rad/s].
        theta0_deg: theta0 as written in the file [deg], so a report can restate it exactly.
        omega0_deg: omega0 as written in the file [deg/s].
        ee0: Initial (x1, x2) as printed in the file, or None to start at FK(theta0) [m].
        gains: alpha.
        beta: Control parameter per avoidance function name.
        clearance_beta: Betas that replace those of `beta` in the clearance variant.
        variant: "paper" (the literal W_i) or "clearance" (thickness-aware margins).
        safety_margin: Gap kept by the clearance variant beyond the link radius [m].
        t_final: Default end of a run [s].
        dt: Physics timestep of dynamic runs [s].
        gravity: Whether gravity (-9.81 m/s^2 along -y) acts in dynamic runs.
    """

    name: str
    description: str
    source: Path
    model_path: Path
    arm: ArmProperties
    geometry: ArmGeometry
    rectangle: Rectangle | None
    target: Target
    theta0: tuple[float, float]
    omega0: tuple[float, float]
    theta0_deg: tuple[float, float]
    omega0_deg: tuple[float, float]
    ee0: tuple[float, float] | None
    gains: Gains
    beta: tuple[tuple[str, float], ...]
    clearance_beta: tuple[tuple[str, float], ...]
    variant: Variant
    safety_margin: float
    t_final: float
    dt: float
    gravity: bool

    def __post_init__(self) -> None:
        _validate(self, f"scenario {self.source}")

    def margins(self) -> Margins:
        """Margins of the selected variant: zero for "paper", from the MJCF for "clearance"."""
        if self.variant == "paper":
            return Margins()
        gap = self.arm.link_radius + self.safety_margin
        return Margins(
            end_effector=gap,
            elbow=gap,
            link1_angle=math.asin(min(1.0, gap / self.arm.link1_start)),
        )

    def betas(self) -> dict[str, float]:
        """Beta per avoidance function name for the selected variant."""
        betas = dict(self.beta)
        if self.variant == "clearance":
            betas.update(self.clearance_beta)
        return betas

    def controller(self) -> LyapunovController:
        """The Lyapunov controller this scenario describes."""
        functions = paper_avoidance_functions(self.geometry, self.rectangle, self.margins())
        terms = tuple(AvoidanceTerm(functions[name], b) for name, b in self.betas().items())
        return LyapunovController(self.geometry, self.target, self.gains, terms)

    def initial_state(self, fk_start: bool) -> np.ndarray:
        """x(0) = (x1, x2, theta1, theta2, omega1, omega2) of system (4) (6,)."""
        return np.concatenate((self.initial_ee(fk_start), self.theta0, self.omega0))

    def initial_ee(self, fk_start: bool) -> np.ndarray:
        """Initial (x1, x2): FK(theta0) when asked or when the file gives none [m]."""
        fk = forward_kinematics(self.geometry, np.array(self.theta0))
        return fk if fk_start or self.ee0 is None else np.array(self.ee0)

    def resolved(self) -> dict[str, Any]:
        """The scenario as a scenario-file document, every default filled in.

        `parse_scenario(scenario.resolved(), path)` gives the same scenario back, which is
        what lets a run be repeated from its report alone.
        """
        document: dict[str, Any] = {
            "name": self.name,
            "description": self.description,
            "model": _model_reference(self.model_path),
            "t_final": self.t_final,
            "arm": {"l1": self.geometry.l1, "l2": self.geometry.l2},
            "target": {"x": self.target.x, "y": self.target.y},
            "initial": {"theta_deg": list(self.theta0_deg), "omega_deg": list(self.omega0_deg)},
            "gains": {"alpha": [self.gains.alpha1, self.gains.alpha2]},
            "beta": dict(self.beta),
            "avoidance": {
                "variant": self.variant,
                "safety_margin": self.safety_margin,
                "clearance_beta": dict(self.clearance_beta),
            },
            "physics": {"dt": self.dt, "gravity": self.gravity},
        }
        if self.rectangle is not None:
            document["rectangle"] = {"a": self.rectangle.a, "b": self.rectangle.b}
        if self.ee0 is not None:
            document["initial"]["ee"] = list(self.ee0)
        return document

    def with_variant(self, variant: Variant) -> Scenario:
        """The same scenario with another avoidance variant, validated again."""
        return replace(self, variant=variant)


def resolve(name_or_path: str) -> Path:
    """A built-in scenario name or the path of a scenario file."""
    if name_or_path in BUILTIN:
        return MODELS_DIR / f"{name_or_path}.toml"
    path = Path(name_or_path)
    if path.suffix != ".toml" and not path.exists():
        raise ScenarioError(
            f"unknown scenario '{name_or_path}'; built-in: {', '.join(BUILTIN)}, "
            "or the path of a .toml scenario file"
        )
    return path


def load_scenario(name_or_path: str) -> Scenario:
    """Load and validate a scenario by built-in name or path.

    Raises:
        ScenarioError: A one-line message naming the file, the field and what is allowed.
    """
    path = resolve(name_or_path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(f"scenario file {path} not found") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ScenarioError(f"scenario file {path} cannot be read: {err}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"scenario file {path} is not valid TOML: {err}") from None
    return parse_scenario(data, path)


def _check_keys(table: dict[str, Any], schema: dict[str, Any], where: str, src: str) -> None:
    for key in table:
        if key not in schema:
            close = difflib.get_close_matches(key, list(schema), n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            allowed = ", ".join(schema)
            raise ScenarioError(f"{src}: unknown key '{where}{key}'{hint} (allowed: {allowed})")


def _number(value: Any, field: str, src: str, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(f"{src}: {field} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ScenarioError(f"{src}: {field} must be finite, got {value!r}")
    if positive and value <= 0:
        raise ScenarioError(f"{src}: {field} must be > 0, got {value!r}")
    return float(value)


def _pair(value: Any, field: str, src: str) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise ScenarioError(f"{src}: {field} must be a list of two numbers, got {value!r}")
    return (_number(value[0], f"{field}[0]", src), _number(value[1], f"{field}[1]", src))


def _table(data: dict[str, Any], key: str, src: str) -> dict[str, Any]:
    table = data.get(key, {})
    if not isinstance(table, dict):
        raise ScenarioError(f"{src}: '{key}' must be a table ([{key}]), got {table!r}")
    schema = _SCHEMA[key]
    if isinstance(schema, dict):
        _check_keys(table, schema, f"{key}.", src)
    return table


def _require(table: dict[str, Any], key: str, where: str, src: str) -> Any:
    if key not in table:
        raise ScenarioError(f"{src}: missing field '{where}.{key}'")
    return table[key]


def parse_scenario(data: dict[str, Any], path: Path) -> Scenario:
    """Validate a parsed scenario file field by field.

    Args:
        data: The TOML document.
        path: Where it came from, for messages and relative model paths.

    Returns:
        The scenario.

    Raises:
        ScenarioError: The first problem found, naming the file and the field.
    """
    src = f"scenario {path}"
    _check_keys(data, _SCHEMA, "", src)
    for key in _REQUIRED:
        if key not in data:
            raise ScenarioError(f"{src}: missing table [{key}]")
    for key in ("name", "description", "model"):
        if key in data and not isinstance(data[key], str):
            raise ScenarioError(f"{src}: '{key}' must be a string, got {data[key]!r}")

    model_path = _model_path(data.get("model", "arm.xml"), path)
    arm = read_arm_properties(model_path)

    arm_t = _table(data, "arm", src)
    geometry = ArmGeometry(
        _number(_require(arm_t, "l1", "arm", src), "arm.l1", src, positive=True),
        _number(_require(arm_t, "l2", "arm", src), "arm.l2", src, positive=True),
    )

    rectangle = None
    if "rectangle" in data:
        rect_t = _table(data, "rectangle", src)
        rectangle = Rectangle(
            _number(_require(rect_t, "a", "rectangle", src), "rectangle.a", src, positive=True),
            _number(_require(rect_t, "b", "rectangle", src), "rectangle.b", src, positive=True),
        )

    target_t = _table(data, "target", src)
    target = Target(
        _number(_require(target_t, "x", "target", src), "target.x", src),
        _number(_require(target_t, "y", "target", src), "target.y", src),
    )

    init_t = _table(data, "initial", src)
    theta_deg = _pair(_require(init_t, "theta_deg", "initial", src), "initial.theta_deg", src)
    omega_deg = _pair(init_t.get("omega_deg", [0.0, 0.0]), "initial.omega_deg", src)
    ee0 = _pair(init_t["ee"], "initial.ee", src) if "ee" in init_t else None

    gains_t = _table(data, "gains", src)
    alpha = _pair(_require(gains_t, "alpha", "gains", src), "gains.alpha", src)
    for i, value in enumerate(alpha):
        if value <= 0:
            raise ScenarioError(f"{src}: gains.alpha[{i}] must be > 0, got {value!r}")

    avoid_t = _table(data, "avoidance", src)
    variant = avoid_t.get("variant", "paper")
    safety = _number(avoid_t.get("safety_margin", 0.005), "avoidance.safety_margin", src)

    phys_t = _table(data, "physics", src)
    dt = _number(phys_t.get("dt", 1e-3), "physics.dt", src, positive=True)
    gravity = phys_t.get("gravity", True)
    if not isinstance(gravity, bool):
        raise ScenarioError(f"{src}: physics.gravity must be true or false, got {gravity!r}")

    t_final = _number(data.get("t_final", 40.0), "t_final", src, positive=True)

    beta_t = data["beta"]
    if not isinstance(beta_t, dict) or not beta_t:
        raise ScenarioError(
            f"{src}: [beta] must be a table with a beta for each avoidance function to use"
        )
    beta = _betas(beta_t, "beta", src)
    clearance_t = avoid_t.get("clearance_beta", {})
    if not isinstance(clearance_t, dict):
        raise ScenarioError(
            f"{src}: avoidance.clearance_beta must be a table, got {clearance_t!r}"
        )
    clearance_beta = _betas(clearance_t, "avoidance.clearance_beta", src)

    return Scenario(
        name=str(data.get("name", path.stem)),
        description=str(data.get("description", "")),
        source=path,
        model_path=model_path,
        arm=arm,
        geometry=geometry,
        rectangle=rectangle,
        target=target,
        theta0=(math.radians(theta_deg[0]), math.radians(theta_deg[1])),
        omega0=(math.radians(omega_deg[0]), math.radians(omega_deg[1])),
        theta0_deg=theta_deg,
        omega0_deg=omega_deg,
        ee0=ee0,
        gains=Gains(*alpha),
        beta=beta,
        clearance_beta=clearance_beta,
        variant=variant,
        safety_margin=safety,
        t_final=t_final,
        dt=dt,
        gravity=gravity,
    )


def _betas(table: dict[str, Any], where: str, src: str) -> tuple[tuple[str, float], ...]:
    return tuple(
        (name, _number(value, f"{where}.{name}", src, positive=True))
        for name, value in table.items()
    )


def _model_reference(model_path: Path) -> str:
    """How a scenario document names its model: relative to models/ when it is there."""
    try:
        return str(model_path.resolve().relative_to(MODELS_DIR))
    except ValueError:
        return str(model_path.resolve())


def _model_path(value: str, scenario_path: Path) -> Path:
    beside = scenario_path.parent / value
    candidate = beside if beside.is_file() else MODELS_DIR / value
    if not candidate.is_file():
        raise ScenarioError(
            f"scenario {scenario_path}: model '{value}' not found beside the scenario "
            f"or in {MODELS_DIR}"
        )
    return candidate


def _validate(s: Scenario, src: str) -> None:
    """What a scenario must satisfy however it was made: from a file, by `replace`.

    Field types are the parser's business (it names the field); this checks what the
    fields mean together: the model agrees, the names are known, and the initial state
    and the target lie inside D(V) of the chosen variant.
    """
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
    require_positive(f"{src}: t_final", s.t_final, ScenarioError)
    require_positive(f"{src}: physics.dt", s.dt, ScenarioError)
    if not isinstance(s.gravity, bool):
        raise ScenarioError(f"{src}: physics.gravity must be true or false, got {s.gravity!r}")
    pairs = (("l1", s.geometry.l1, s.arm.l1), ("l2", s.geometry.l2, s.arm.l2))
    for field, value, in_model in pairs:
        if abs(value - in_model) > 1e-9:
            raise ScenarioError(
                f"{src}: arm.{field} = {value} but the model {s.model_path.name} has "
                f"{field} = {in_model}; the two must agree"
            )
    available = paper_avoidance_functions(s.geometry, s.rectangle)
    _check_keys(dict(s.beta), dict.fromkeys(available), "beta.", src)
    _check_keys(dict(s.clearance_beta), dict(s.beta), "avoidance.clearance_beta.", src)
    _check_domain(s, src)


def _check_domain(s: Scenario, src: str) -> None:
    """The initial state and the target must lie inside D(V) of the chosen variant."""
    geometry, q0 = s.geometry, np.array(s.theta0)
    fk = forward_kinematics(geometry, q0)
    if s.ee0 is not None and np.hypot(*(np.array(s.ee0) - fk)) > EE_TOLERANCE:
        raise ScenarioError(
            f"{src}: initial.ee {list(s.ee0)} is {np.hypot(*(np.array(s.ee0) - fk)):.4f} m "
            f"from FK(theta_deg) = [{fk[0]:.4f}, {fk[1]:.4f}]; allowed: {EE_TOLERANCE} m"
        )
    if s.rectangle is not None:
        a, b = s.rectangle.a, s.rectangle.b
        for label, point in (("end-effector", fk), ("elbow", elbow_position(geometry, q0))):
            if not (0 < point[0] < a and 0 < point[1] < b):
                raise OutsideDomain(
                    f"{src}: initial {label} ({point[0]:.4f}, {point[1]:.4f}) is outside "
                    f"the rectangle 0 < x < {a}, 0 < y < {b}"
                )
    try:
        controller = s.controller()
    except ParameterError as err:
        raise ScenarioError(f"{src}: {err}") from None
    # Both starts must be inside: the printed (x1, x2) and FK(theta), where dynamic runs,
    # comparisons and sweeps begin.
    for start, ee in (("initial.ee", s.initial_ee(fk_start=False)), ("FK(theta)", fk)):
        W0 = controller.avoidance_values(ee, q0)
        for name, value in zip(controller.names, W0, strict=True):
            if not value > 0:
                raise OutsideDomain(
                    f"{src}: initial state at {start} outside D(V) ({s.variant} variant): "
                    f"W {name} = {value:.4g}, must be > 0"
                )
    _check_target(s, controller, src)


def _check_target(s: Scenario, controller: LyapunovController, src: str) -> None:
    """Some inverse-kinematics solution of the target must lie inside D(V)."""
    g, p = s.geometry, np.array((s.target.x, s.target.y))
    r = float(np.hypot(*p))
    if not g.inner_reach < r < g.reach:
        raise ScenarioError(
            f"{src}: target ({p[0]}, {p[1]}) is {r:.4f} m from the shoulder; reachable "
            f"without a singular configuration: {g.inner_reach} < distance < {g.reach}"
        )
    best = max(float(np.min(controller.avoidance_values(p, q))) for q in inverse_kinematics(g, p))
    if not best > 0:
        raise OutsideDomain(
            f"{src}: target ({p[0]}, {p[1]}) lies outside D(V) of the {s.variant} variant "
            "for both elbow branches (inside an obstacle or its margin)"
        )
