"""The validated scenario: geometry, target, initial state, betas, alphas, physics.

A `Scenario` checks itself on construction (`validate`: known names, the model's
lengths, the caps on its numbers, an initial state and a target inside D(V)), so that
one made by `dataclasses.replace` (the sweeps, `with_variant`) is as valid as one read
from a file.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from controller import (
    ArmGeometry,
    AvoidanceTerm,
    ControlLaw,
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
from controller.avoidance import AvoidanceFunction
from controller.kinematics import link_ends
from controller.obstacles import Disc, DiscAvoidance, disc_avoidance_functions
from sim.arm import ArmProperties, ModelFiles, link_count_error, load_arm_spec, read_model_files
from sim.arm_model import ArmDesign
from sim.common import (
    MAX_GAIN,
    MAX_NAME,
    MAX_RATE,
    MAX_STEPS,
    MAX_T_FINAL,
    MODELS_DIR,
    VARIANTS,
    Variant,
    check_keys,
    is_number,
    require_at_most,
    require_positive,
)
from sim.errors import OptionError, OutsideDomain, ScenarioError
from sim.laws import LawEntry, LawSetup, agreeing, law_entry, law_names, switch_law
from sim.scenario.obstacles import check_discs, check_target_clear, obstacle_table, overlap_line

DEFAULT_BETA = 1.0  # the beta of an avoidance function that [beta] does not name


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.

    Attributes:
        name: Short name, used for output files.
        description: One line for humans.
        source: The file it was read from.
        model_path: The arm MJCF; None: the arm is generated from `arm` (`sim.arm_model`).
        arm: Physical properties read from the (given or generated) MJCF.
        geometry: Link lengths (equal to the MJCF's).
        rectangle: Walls, or None.
        obstacles: Discs, fixed or moving (`[[obstacle]]`), beside or instead of the walls.
        target: Planar target.
        theta0: Initial joint angles [rad].
        omega0: Initial joint rates [rad/s].
        theta0_deg: theta0 as written in the file [deg], so a report can restate it exactly.
        omega0_deg: omega0 as written in the file [deg/s].
        ee0: Initial (x1, x2) as printed in the file, or None to start at FK(theta0) [m].
        gains: alpha.
        beta: Control parameter per avoidance function name (the others get
            `DEFAULT_BETA`).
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
    obstacles: tuple[Disc, ...] = ()

    def __post_init__(self) -> None:
        src = f"scenario {self.source}"
        object.__setattr__(self, "entry", agreeing(self.law, self.entry, src))
        validate(self, src)

    @property
    def model_label(self) -> str:
        """How messages name the arm model: "model PATH", or the generated arm."""
        if self.model_path is None:
            return ArmDesign.of(self.arm).label
        return f"model {self.model_path}"

    def arm_spec(self) -> mujoco.MjSpec:
        """The arm alone as an editable spec: its MJCF, or the arm generated from `arm`."""
        if self.model_path is None:
            return ArmDesign.of(self.arm).spec()
        return load_arm_spec(self.model_path)

    def model_files(self) -> ModelFiles:
        """The arm MJCF and its includes as read now (a generated arm's text)."""
        if self.model_path is None:
            return ArmDesign.of(self.arm).files()
        return read_model_files(self.model_path)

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

    def avoidance_functions(self, margins: Margins | None = None) -> dict[str, AvoidanceFunction]:
        """Every avoidance function of the scene by name: the paper's set of the arm and
        the rectangle, then each disc's against every link (`controller.obstacles`),
        with `margins` (none: the paper's literal ones)."""
        m = margins or Margins()
        return {
            **paper_avoidance_functions(self.geometry, self.rectangle, m),
            **disc_avoidance_functions(self.geometry, self.obstacles, m.end_effector),
        }

    def betas(self) -> dict[str, float]:
        """Beta per avoidance function name for the selected variant: those of [beta] in
        its order, then every other function of the scene at `DEFAULT_BETA`; the
        clearance variant's own betas replace either; those `without` names left out."""
        names = self.avoidance_functions()
        betas = dict(self.beta) | {n: DEFAULT_BETA for n in names if n not in dict(self.beta)}
        if self.variant == "clearance":
            betas.update(self.clearance_beta)
        return {n: b for n, b in betas.items() if n not in self.without}

    def controller(self) -> LyapunovController:
        """The Lyapunov controller this scenario describes."""
        functions = self.avoidance_functions(self.margins())
        # The discs' terms after the paper's, whatever [beta]'s order: the compiled table
        # takes them so (`LyapunovController.compiled_table`).
        discs = frozenset(disc_avoidance_functions(self.geometry, self.obstacles))
        betas = sorted(self.betas().items(), key=lambda nb: nb[0] in discs)
        terms = tuple(AvoidanceTerm(functions[name], b) for name, b in betas)
        return LyapunovController(self.geometry, self.target, self.gains, terms)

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

    def law_setup(self) -> LawSetup:
        """The scenario as a law sees it (`sim.laws.LawSetup`)."""
        terms = self.controller().terms
        return LawSetup(
            geometry=self.geometry,
            target=self.target,
            theta0=self.theta0,
            omega0=self.omega0,
            rectangle=self.rectangle,
            alpha=self.gains,
            avoidance=tuple(t.function for t in terms),
            betas=tuple(t.beta for t in terms),
            params=self.entry.setup_params(dict(self.law_params), self.geometry.joints),
        )

    def control_law(self) -> ControlLaw:
        """The law the scenario runs, built by its entry."""
        return self.entry.build(self.law_setup())

    def law_description(self) -> dict[str, Any]:
        """Which law runs, with its parameters, as reports state it."""
        if self.law == "lyapunov":  # its parameters are the scenario's own gains
            return {"name": "lyapunov", "alpha": list(self.gains.alpha)}
        return self.entry.reported(dict(self.law_params), self.geometry.joints)

    def with_law(self, law: str, base: Path | None = None) -> Scenario:
        """The same scenario run by another law (a registered name, or `PATH.py:Class`
        with PATH relative to `base`, the working folder by default), validated again."""
        src, folder = f"scenario {self.source}", Path.cwd() if base is None else base
        return replace(self, law=law, entry=switch_law(self.entry, law, folder, src))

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
            document["obstacle"] = [obstacle_table(disc) for disc in self.obstacles]
        if self.ee0 is not None:
            document["initial"]["ee"] = list(self.ee0)
        return document

    def _arm_document(self) -> dict[str, Any]:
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

    def _law_document(self) -> dict[str, Any]:
        """`[law]` of the resolved scenario: the name and every registered law's table;
        a file law by its absolute path, its hash and its own table."""
        document: dict[str, Any] = {"name": self.law, **self.entry.resolved()}
        for name in law_names():
            entry = law_entry(name)
            if entry.params is not None:
                document[name] = entry.document(self.params_of(name))
        return document

    def with_variant(self, variant: Variant) -> Scenario:
        """The same scenario with another avoidance variant, validated again."""
        return replace(self, variant=variant)


def _model_reference(model_path: Path) -> str:
    """How a scenario document names its model: relative to models/ when it is there."""
    try:
        return str(model_path.resolve().relative_to(MODELS_DIR))
    except ValueError:
        return str(model_path.resolve())


# How far a scenario's printed initial (x1, x2) may sit from FK of its angles [m]:
# Table V rounds FK(7 pi/18, -2 pi/3) = (2.9544, 0.5209) to two decimals.
EE_TOLERANCE = 0.01


def validate(s: Scenario, src: str) -> None:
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
    # Before the discs' functions are keyed by name, where two of one name would be one.
    check_discs(s.obstacles, s.arm_spec, s.model_label, src)
    available = dict.fromkeys(s.avoidance_functions())
    check_keys(dict(s.beta), available, "beta.", src)
    check_keys(dict(s.clearance_beta), available, "avoidance.clearance_beta.", src)
    check_keys(dict.fromkeys(s.without), available, "avoidance.without: ", src)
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
        ends = link_ends(geometry, q0)
        labels = (
            ["elbow", "end-effector"]
            if geometry.joints == 2
            else [f"far end of link {k}" for k in range(1, geometry.joints)] + ["end-effector"]
        )
        for label, point in zip(labels, ends, strict=True):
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
        for term, value in zip(controller.terms, W0, strict=True):
            if not value > 0:
                raise OutsideDomain(
                    f"{src}: {overlap_line(term.function, value, s.variant)}"
                    if isinstance(term.function, DiscAvoidance)
                    else f"{src}: initial state at {start} outside D(V) ({s.variant} variant): "
                    f"W {term.function.name} = {value:.4g}, must be > 0"
                )
        out = controller.evaluate(ee, q0, np.array(s.omega0))
        if not (np.all(np.isfinite(out.u)) and np.isfinite(out.V)):
            raise OutsideDomain(
                f"{src}: the law at the initial state at {start} is not finite "
                f"(u = {out.u.tolist()}, V = {float(out.V)}); allowed: a start where it is"
            )
    try:  # the law's own domain, where it has one (a law from a file)
        s.entry.check_start(s.law_setup, fk, np.array(s.theta0), np.array(s.omega0))
    except ScenarioError as err:  # of its class: a start outside the domain stays one
        raise type(err)(f"{src}: {err}") from None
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
    check_target_clear(s.obstacles, p, s.t_final, s.margins(), s.variant, src)
    if g.joints > 2:  # a redundant arm has no finite set of postures to check: the point
        _check_target_point(s, p, src)
        return
    # Where a moving disc is at t = 0 says nothing of the posture the arm ends in;
    # `check_target_clear` has checked its path against the target itself.
    kept = [not t.function.moving for t in controller.terms]
    W = [controller.avoidance_values(p, q)[kept] for q in inverse_kinematics(g, p)]
    if not max(np.min(w, initial=np.inf) for w in W) > 0:
        raise OutsideDomain(
            f"{src}: target ({p[0]}, {p[1]}) lies outside D(V) of the {s.variant} variant "
            "for both elbow branches (inside an obstacle or its margin)"
        )


def _check_target_point(s: Scenario, p: np.ndarray, src: str) -> None:
    """The target of a redundant arm must lie inside the rectangle by the end-effector's
    margin (its avoidance functions depend on the point alone)."""
    if s.rectangle is None:
        return
    m, a, b = s.margins().end_effector, s.rectangle.a, s.rectangle.b
    if not (m < p[0] < a - m and m < p[1] < b - m):
        raise OutsideDomain(
            f"{src}: target ({p[0]}, {p[1]}) is not inside the rectangle 0 < x < {a}, "
            f"0 < y < {b} by the end-effector's margin {m:g} m ({s.variant} variant)"
        )
