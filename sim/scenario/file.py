"""The scenario file format: TOML, checked field by field, with the closest valid key.

A scenario is a TOML file (the built-in ones are `models/scenario1.toml` and
`models/scenario2.toml`; copy one to make your own). Angles are in degrees, which writes
the paper's values exactly.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from pathlib import Path
from typing import Any

from controller import (
    ArmGeometry,
    Gains,
    Rectangle,
    Target,
)
from sim.errors import ScenarioError
from sim.folders import MODELS_DIR
from sim.input_files import parse_document, read_text
from sim.json_document import Document
from sim.laws import LawEntry, law_entry, law_names, resolve_law
from sim.scenario.arm_table import arm_of, link_lengths
from sim.scenario.fields import number, numbers, require
from sim.scenario.model import Scenario
from sim.scenario.obstacles import read_obstacles
from sim.value_checks import check_keys

BUILTIN = ("scenario1", "scenario2", "scenario3")


def law_tables() -> tuple[str, ...]:
    """The registered laws with a table `[law.NAME]` of their own."""
    return tuple(n for n in law_names() if law_entry(n).params is not None)


_SCHEMA: Document = {
    "name": str,
    "description": str,
    "model": str,
    "t_final": float,
    "arm": {"lengths": list, "l1": float, "l2": float, "radius": float, "masses": list},
    "rectangle": {"a": float, "b": float},
    "obstacle": list,  # [[obstacle]]: its tables' keys are `sim.scenario.obstacles`'
    "target": {"x": float, "y": float},
    "initial": {"theta_deg": list, "omega_deg": list, "ee": list},
    "gains": {"alpha": list},
    "beta": dict,
    "avoidance": {"variant": str, "safety_margin": float, "clearance_beta": dict, "without": list},
    "physics": {"dt": float, "gravity": bool},
    "law": {"name": str, "params": dict, "sha256": str},  # and each law's [law.NAME]
}
_REQUIRED = ("arm", "target", "initial", "gains")
_SHA256 = re.compile("[0-9a-f]{64}")  # as `hashlib` writes one and reports record it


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
    label = f"scenario file {path}"
    text = read_text(path, label, ScenarioError)
    return parse_scenario(parse_document(tomllib.loads, text, label, "TOML", ScenarioError), path)


def _table(data: Document, key: str, src: str) -> Document:
    table = data.get(key, {})
    if not isinstance(table, dict):
        raise ScenarioError(f"{src}: '{key}' must be a table ([{key}]), got {table!r}")
    schema = _SCHEMA[key]
    if key == "law":  # the registry may have grown since import
        schema = {**schema, **dict.fromkeys(law_tables(), dict)}
    if isinstance(schema, dict):
        check_keys(table, schema, f"{key}.", src)
    return table


def parse_scenario(data: Document, path: Path) -> Scenario:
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
    check_keys(data, _SCHEMA, "", src)
    for key in _REQUIRED:
        if key not in data:
            raise ScenarioError(f"{src}: missing table [{key}]")
    for key in ("name", "description", "model"):
        if key in data and not isinstance(data[key], str):
            raise ScenarioError(f"{src}: '{key}' must be a string, got {data[key]!r}")

    arm_t = _table(data, "arm", src)
    geometry = ArmGeometry(link_lengths(arm_t, src))
    model_path, arm = arm_of(data, arm_t, geometry.lengths, path, src)
    n = geometry.joints

    rectangle = None
    if "rectangle" in data:
        rect_t = _table(data, "rectangle", src)
        rectangle = Rectangle(
            number(require(rect_t, "a", "rectangle", src), "rectangle.a", src, positive=True),
            number(require(rect_t, "b", "rectangle", src), "rectangle.b", src, positive=True),
        )

    obstacles, obstacle_betas = read_obstacles(data.get("obstacle", []), n, src)

    target_t = _table(data, "target", src)
    target = Target(
        number(require(target_t, "x", "target", src), "target.x", src),
        number(require(target_t, "y", "target", src), "target.y", src),
    )

    init_t = _table(data, "initial", src)
    joints = f"one per joint of the {n}"
    theta = require(init_t, "theta_deg", "initial", src)
    theta_deg = numbers(theta, n, "initial.theta_deg", src, joints)
    omega_deg = numbers(init_t.get("omega_deg", [0.0] * n), n, "initial.omega_deg", src, joints)
    ee0 = None
    if "ee" in init_t:
        ee0 = numbers(init_t["ee"], 2, "initial.ee", src, "the end-effector's x, y [m]")

    gains_t = _table(data, "gains", src)
    alpha = numbers(require(gains_t, "alpha", "gains", src), n, "gains.alpha", src, joints)
    for i, value in enumerate(alpha):
        if value <= 0:
            raise ScenarioError(f"{src}: gains.alpha[{i}] must be > 0, got {value!r}")

    avoid_t = _table(data, "avoidance", src)
    variant = avoid_t.get("variant", "paper")
    safety = number(avoid_t.get("safety_margin", 0.005), "avoidance.safety_margin", src)

    phys_t = _table(data, "physics", src)
    dt = number(phys_t.get("dt", 1e-3), "physics.dt", src, positive=True)
    gravity = phys_t.get("gravity", True)
    if not isinstance(gravity, bool):
        raise ScenarioError(f"{src}: physics.gravity must be true or false, got {gravity!r}")

    t_final = number(data.get("t_final", 40.0), "t_final", src, positive=True)
    law, law_params, entry = _law(_table(data, "law", src), path, n, src)

    beta, clearance_beta, without = _betas_and_without(data, avoid_t, obstacle_betas, src)

    return Scenario(
        name=str(data.get("name", path.stem)),
        description=str(data.get("description", "")),
        source=path,
        model_path=model_path,
        arm=arm,
        geometry=geometry,
        rectangle=rectangle,
        target=target,
        theta0=tuple(math.radians(v) for v in theta_deg),
        omega0=tuple(math.radians(v) for v in omega_deg),
        theta0_deg=theta_deg,
        omega0_deg=omega_deg,
        ee0=None if ee0 is None else (ee0[0], ee0[1]),
        gains=Gains(tuple(alpha)),
        beta=beta,
        clearance_beta=clearance_beta,
        variant=variant,
        safety_margin=safety,
        t_final=t_final,
        dt=dt,
        gravity=gravity,
        law=law,
        law_params=law_params,
        entry=entry,
        without=without,
        obstacles=obstacles,
    )


def _law(
    law_t: Document, path: Path, n: int, src: str
) -> tuple[str, tuple[tuple[str, Any], ...], LawEntry]:
    """`[law]`: the law's name, every registered law's table, and the law's entry (a
    file law's read and checked against its `sha256`)."""
    law = law_t.get("name", "lyapunov")
    if not isinstance(law, str):
        raise ScenarioError(f"{src}: law.name must be a string, got {law!r}")
    law_params = tuple(
        (name, law_entry(name).parse(law_t.get(name), src, n)) for name in law_tables()
    )
    sha256 = law_t.get("sha256")
    if sha256 is not None and not (isinstance(sha256, str) and _SHA256.fullmatch(sha256)):
        raise ScenarioError(
            f"{src}: law.sha256: got {sha256!r}; allowed: the law file's SHA-256, "
            "64 lowercase hexadecimal digits"
        )
    table_params = law_t.get("params", {})
    if not isinstance(table_params, dict):
        raise ScenarioError(f"{src}: law.params must be a table ([law.params])")
    entry = resolve_law(law, path.parent, src, sha256, table_params)
    try:  # reports write it: numbers, strings, booleans, lists and tables only
        json.dumps(table_params, allow_nan=False)
    except (TypeError, ValueError) as err:
        raise ScenarioError(f"{src}: law.params must hold plain values ({err})") from None
    return law, law_params, entry


def _betas_and_without(
    data: Document,
    avoid_t: Document,
    obstacle_betas: tuple[tuple[str, float], ...],
    src: str,
) -> tuple[tuple[tuple[str, float], ...], tuple[tuple[str, float], ...], tuple[str, ...]]:
    """`[beta]` (an obstacle's `beta` the default of its functions), the clearance
    variant's betas and the functions left out (`avoidance.without`)."""
    beta_t = data.get("beta", {})
    if not isinstance(beta_t, dict):
        raise ScenarioError(f"{src}: [beta] must be a table of betas by avoidance function")
    beta = _betas(beta_t, "beta", src)
    # An obstacle's `beta` is its functions' default: one [beta] names is [beta]'s.
    named = dict(beta)
    beta += tuple((name, b) for name, b in obstacle_betas if name not in named)
    clearance_t = avoid_t.get("clearance_beta", {})
    if not isinstance(clearance_t, dict):
        raise ScenarioError(
            f"{src}: avoidance.clearance_beta must be a table, got {clearance_t!r}"
        )
    clearance_beta = _betas(clearance_t, "avoidance.clearance_beta", src)
    without = avoid_t.get("without", [])
    if not isinstance(without, list) or not all(isinstance(n, str) for n in without):
        raise ScenarioError(
            f"{src}: avoidance.without must be a list of avoidance function names, got {without!r}"
        )
    return beta, clearance_beta, tuple(without)


def _betas(table: Document, where: str, src: str) -> tuple[tuple[str, float], ...]:
    return tuple(
        (name, number(value, f"{where}.{name}", src, positive=True))
        for name, value in table.items()
    )
