"""The law registry: each law's name, scenario table, parameters and factory.

As SciPy's `solve_ivp` takes a method by name or a user's class through one door, a
scenario's `[law] name` and `--law` take a registered name (`register` adds one) or
`FILE.py:ClassName`, a user's class loaded from a file (`sim.laws.from_file`). Every
place that needs a law asks here; nothing branches on a law's name.

A law is built from a `LawSetup`: the resolved scenario as a law sees it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from controller import ArmGeometry, AvoidanceFunction, Gains, Rectangle, Target
from controller.laws.base import ControlLaw
from sim.choices import Array
from sim.errors import ScenarioError
from sim.json_document import Document


@dataclass(frozen=True)
class LawSetup:
    """What a law is built from: the resolved scenario, as the law sees it.

    Attributes:
        geometry: Link lengths [m].
        target: The end-effector target p* [m].
        theta0: The initial joint angles [rad].
        omega0: The initial joint rates [rad/s].
        rectangle: The room 0 < x < a, 0 < y < b [m], or None.
        alpha: The scenario's convergence gains `[gains] alpha` [1/s].
        avoidance: The scenario's avoidance functions W_i (its obstacles and singular
            configurations, margins of the chosen variant applied), by `name`.
        betas: The beta of each avoidance function, in the same order.
        params: The law's own parameters: its table `[law.NAME]` as the entry parsed
            it, or for a law from a file the table `[law.params]` as given.
    """

    geometry: ArmGeometry
    target: Target
    theta0: tuple[float, ...]
    omega0: tuple[float, ...]
    rectangle: Rectangle | None
    alpha: Gains
    avoidance: tuple[AvoidanceFunction, ...]
    betas: tuple[float, ...]
    params: Any


@dataclass(frozen=True)
class LawEntry:
    """A registered law.

    Attributes:
        name: What `[law] name` and `--law` call it.
        description: One line for `--help` and the docs.
        table: Where a scenario file sets its parameters (`law.NAME`, or the tables of
            the scenario itself for a law whose parameters are the paper's).
        params: A frozen dataclass of the law's parameters, validated on construction
            (tuple fields are per joint), or None for a law without a table of its own.
        default: The parameters a two-link scenario without the table gets; a longer
            arm's repeat each per-joint value's last (`defaults`).
        build: The factory: the law for a setup.
        batched: Whether the batched kinematic integrator takes it (a map's starts all
            at once); otherwise each start is integrated on its own, by LSODA.
    """

    name: str
    description: str
    table: str
    params: type | None
    default: Any
    build: Callable[[LawSetup], ControlLaw]
    batched: bool = False

    @property
    def label(self) -> str:
        """The law as output names and titles give it: its name."""
        return self.name

    @property
    def kinematic_fk_start(self) -> bool:
        """Whether its kinematic runs start at FK(theta0), whatever the scenario prints
        (a law that sees q and w only): no."""
        return False

    def answers_to(self, name: str) -> bool:
        """Whether `[law] name` names this entry."""
        return name == self.name

    def setup_params(self, law_params: Document, joints: int) -> Any:
        """The parameters a `LawSetup` carries: the scenario's table of this law, or the
        defaults for an arm of `joints` joints."""
        return law_params.get(self.name, self.defaults(joints))

    def reported(self, law_params: Document, joints: int) -> Document:
        """Which law runs, with its parameters, as reports state it."""
        return {"name": self.name, **self.document(self.setup_params(law_params, joints))}

    def resolved(self) -> Document:
        """What `[law]` of a resolved scenario says of the law besides every registered
        law's table: its name."""
        return {"name": self.name}

    def inputs(self) -> tuple[tuple[str, Path], ...]:
        """The files the law is read from, which a command must not overwrite: none."""
        return ()

    def check_start(self, setup: Callable[[], LawSetup], p: Array, q: Array, w: Array) -> None:
        """What the law refuses at the initial state, before any run, built from the
        setup `setup` gives (a registered law's domain is the scenario's own, which
        `sim.scenario` checks): nothing."""

    def defaults(self, joints: int) -> Any:
        """The default parameters for an arm of `joints` joints: each per-joint tuple of
        `default` with its last value repeated for the joints it lacks."""
        if not dataclasses.is_dataclass(self.default) or isinstance(self.default, type):
            return self.default
        return dataclasses.replace(
            self.default,
            **{
                k: v + v[-1:] * (joints - len(v))
                for k, v in vars(self.default).items()
                if isinstance(v, tuple)
            },
        )

    def parse(self, table: Any, src: str, joints: int = 2) -> Any:
        """The table `[law.NAME]` of a scenario file for an arm of `joints` joints as
        parameters; the defaults fill in what it leaves out. One line naming the key for
        anything wrong."""
        default = self.defaults(joints)
        if self.params is None or table is None:
            return default
        where = f"{self.table}."
        if not isinstance(table, Mapping):
            raise ScenarioError(f"{src}: {self.table} must be a table ([{self.table}])")
        fields = {f.name: f for f in dataclasses.fields(self.params)}
        for key in table:
            if key not in fields:
                raise ScenarioError(
                    f"{src}: unknown key '{where}{key}' (allowed: {', '.join(fields)})"
                )
        values = {}
        for name in fields:
            given = table.get(name, getattr(default, name))
            values[name] = _value(given, getattr(default, name), where + name, src)
        try:
            return self.params(**values)
        except (ValueError, TypeError) as err:
            raise ScenarioError(f"{src}: {self.table}: {err}") from None

    def document(self, params: Any) -> Document:
        """Parameters back as a scenario-file table (what reports and resolved scenarios
        write)."""
        if self.params is None:
            return {}
        return {
            k: list(v) if isinstance(v, tuple) else v
            for k, v in dataclasses.asdict(params).items()
        }

    def numbers(self, params: Any) -> list[float]:
        """Every number of the parameters (the caps on gains apply to them)."""
        out: list[float] = []
        for value in self.document(params).values():
            out += value if isinstance(value, list) else [value]
        return out


def _value(given: Any, default: Any, where: str, src: str) -> Any:
    """A table's value in the type of the default: a number, or a list of numbers."""

    def number(v: Any) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ScenarioError(f"{src}: {where} must be a number, got {v!r}")
        return float(v)

    if isinstance(default, tuple):
        if not isinstance(given, list | tuple) or len(given) != len(default):
            raise ScenarioError(
                f"{src}: {where} must be a list of {len(default)} numbers, got {given!r}"
            )
        return tuple(number(v) for v in given)
    return number(given)


_REGISTRY: dict[str, LawEntry] = {}


def register(entry: LawEntry) -> None:
    """Add a law under its name (a name already taken is refused)."""
    if entry.name in _REGISTRY or ":" in entry.name:
        raise ValueError(f"law name {entry.name!r} is taken or holds ':'")
    _REGISTRY[entry.name] = entry


def law_names() -> tuple[str, ...]:
    """The registered laws' names, in the order they were registered."""
    return tuple(_REGISTRY)


def law_entry(name: str) -> LawEntry:
    """The registered law of that name; one line naming the allowed ones if none."""
    try:
        return _REGISTRY[name]
    except KeyError:
        allowed = ", ".join(_REGISTRY)
        raise ScenarioError(
            f"unknown law {name!r}; allowed: {allowed}, or FILE.py:ClassName"
        ) from None


def is_law_name(name: str) -> bool:
    """Whether `name` can name a law: a registered one, or `FILE.py:ClassName`."""
    return name in _REGISTRY or is_file_law(name)


def is_file_law(name: str) -> bool:
    """Whether a law's name is `FILE.py:ClassName`, a user's class in a file."""
    path, _, cls = name.rpartition(":")
    return path.endswith(".py") and cls.isidentifier()
