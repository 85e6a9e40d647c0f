"""Objects several test modules build their cases from."""

from __future__ import annotations

import os
import signal
import tomllib
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
import pytest

from controller import AvoidanceFunction, AvoidanceValue, forward_kinematics
from controller.laws.cbf import CbfFilter
from sim.folders import MODELS_DIR
from sim.scenario import Scenario, parse_scenario


class BlindRoof(AvoidanceFunction):
    """W = 5 - y with its gradient withheld: the controller cannot feel this roof.

    A valid avoidance function keeps the state inside D(V) in continuous time, so a run
    that leaves the domain needs one like this, whose repulsion the law does not see.
    """

    name = "blind_roof"
    description = "a roof at y = 5 whose repulsion the controller does not see"

    def evaluate(self, p: np.ndarray, q: np.ndarray, t: float = 0.0) -> AvoidanceValue:
        value = (5.0 - p[..., 1])[..., None]
        zero = np.zeros((*p.shape[:-1], 1, 2))
        return AvoidanceValue(value, zero, zero)


def assert_barrier_terms_are_derivatives(
    cbf: CbfFilter, states: list[tuple[np.ndarray, ...]]
) -> None:
    """The filter's a = dh/dq and c = w^T H w at each state (p, q, w) against the first
    and second central differences of h(q + s w), h(q) = W(FK(q), q)."""

    def h(q: np.ndarray) -> np.ndarray:
        return cbf.barrier_terms(forward_kinematics(cbf.geometry, q), q, np.zeros_like(q))[0]

    eps = 1e-5
    for p, q, w in states:
        _, a, c = cbf.barrier_terms(p, q, w)
        along = (h(q + eps * w) - h(q - eps * w)) / (2 * eps)
        curvature = (h(q + eps * w) - 2 * h(q) + h(q - eps * w)) / eps**2
        np.testing.assert_allclose(a @ w, along, rtol=1e-7, atol=1e-8)
        np.testing.assert_allclose(c, curvature, rtol=1e-4, atol=1e-4)


def default_signals() -> None:
    """`preexec_fn` of a command a test signals: SIGINT, SIGTERM and SIGHUP at their
    defaults, as a user's shell leaves them, whatever the test runner inherited (a job
    started in the background of a non-interactive shell ignores SIGINT, and a command
    keeps a signal its parent ignored)."""
    for number in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(number, signal.SIG_DFL)


SCENARIO1 = (MODELS_DIR / "scenario1.toml").read_text()
ARM = (MODELS_DIR / "arm.xml").read_text()
# What the copies of the arm include: a number an edit changes.
INCLUDED = "<mujoco><custom><numeric name='inc' data='0'/></custom></mujoco>\n"

Setup = Callable[[Path], None]


def scenario(name: str = "s.toml", called: str = "x", model: str = "arm.xml") -> Setup:
    """Scenario 1 named `called` at DIR/`name`, on DIR/`model`, a copy of arm.xml that
    includes DIR/inc.xml."""

    def make(folder: Path) -> None:
        text = SCENARIO1.replace('name = "scenario1"', f'name = "{called}"', 1)
        (folder / name).write_text(text.replace('model = "arm.xml"', f'model = "{model}"'))
        (folder / model).write_text(_including(ARM))
        (folder / "inc.xml").write_text(INCLUDED)

    return make


# The short run of the scenario `scenario` writes, its folder as {dir}.
RUN = ["run", "{dir}/s.toml", "--t-final", "0.5"]


def _including(arm: str) -> str:
    head, sep, tail = arm.partition("<compiler")
    return head + '<include file="inc.xml"/>\n  ' + sep + tail


def folder_snapshot(folder: Path) -> dict[str, bytes | str]:
    """Every entry's bytes (a FIFO or a link by what it is, never read)."""
    return {
        str(p.relative_to(folder)): (
            f"link to {os.readlink(p)}"
            if p.is_symlink()
            else p.read_bytes()
            if p.is_file()
            else "not a file"
        )
        for p in sorted(folder.rglob("*"))
    }


def then(*steps: Setup) -> Setup:
    """The set-ups one after the other."""

    def make(folder: Path) -> None:
        for step in steps:
            step(folder)

    return make


def filled(argv: list[str], folder: Path) -> list[str]:
    """A table's command line with `{dir}` put as `folder`."""
    return [a.replace("{dir}", str(folder)) for a in argv]


def each_case(cases: Mapping[str, Mapping[str, object]]) -> pytest.MarkDecorator:
    """The test once per case of a table class -> case -> row, as (cls, name), its id
    "class: case"."""
    flat = [(cls, name) for cls, rows in cases.items() for name in rows]
    return pytest.mark.parametrize(("cls", "name"), flat, ids=[f"{c}: {n}" for c, n in flat])


def assert_refused(
    argv: list[str], folder: Path, capsys: pytest.CaptureFixture[str], code: int, named: str
) -> None:
    """The command line, run in this process after its files are made in `folder`: exit
    `code`, one line on stderr naming `named`, no traceback, every file there unchanged."""
    from sim.cli import main

    capsys.readouterr()
    before = folder_snapshot(folder)
    exit_code = main(argv)
    err = capsys.readouterr().err
    assert exit_code == code, err
    assert err.count("\n") == 1 and err.startswith("error: "), err
    assert "Traceback" not in err and named in err, err
    assert folder_snapshot(folder) == before


# A three-link arm of 2 + 2 + 2 m in Scenario 2's room, reaching for a target low in it.
# A generated three-link arm in Scenario 2's room, as a scenario file (the commands' tests
# write it) and as its document.
THREE_LINKS_TOML = """
name = "three"
description = "a generated three-link arm in Scenario 2's room"
t_final = 40.0

[arm]
lengths = [2.0, 2.0, 2.0]

[rectangle]
a = 3.2
b = 5.5

[target]
x = 1.0
y = 1.0

[initial]
theta_deg = [80.0, -60.0, -100.0]

[gains]
alpha = [100.0, 100.0, 100.0]
"""
THREE_LINKS = tomllib.loads(THREE_LINKS_TOML)


def three_links(room: bool = True) -> Scenario:
    """The generated three-link arm of `THREE_LINKS`, in its room or without one."""
    document = {k: v for k, v in THREE_LINKS.items() if room or k != "rectangle"}
    return parse_scenario(document, MODELS_DIR / "three.toml")


def arm_points(lengths: tuple[float, ...], q: np.ndarray) -> np.ndarray:
    """The shoulder and every link's far end (..., n + 1, 2) [m], from the absolute angles
    q_1 + ... + q_j written out here, apart from `controller.compiled`."""
    phi = np.cumsum(q, axis=-1)
    steps = np.stack((np.cos(phi), np.sin(phi)), axis=-1) * np.array(lengths)[:, None]
    ends = np.cumsum(steps, axis=-2)
    return np.concatenate((np.zeros((*ends.shape[:-2], 1, 2)), ends), axis=-2)


def segment_distance(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distance from c to the segments a-b (...,) [m]: the perpendicular one |cross| / |d|
    where the foot of the perpendicular falls between the ends, else the nearer end's
    (a closed form apart from the code's clamped projection)."""
    d, e = b - a, c - a
    along = np.sum(e * d, axis=-1)
    length = np.hypot(d[..., 0], d[..., 1])
    perpendicular = np.abs(d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]) / length
    ends = np.minimum(np.linalg.norm(e, axis=-1), np.linalg.norm(c - b, axis=-1))
    return np.where((along >= 0.0) & (along <= length**2), perpendicular, ends)


def link_distances(lengths: tuple[float, ...], q: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distance of each link's axis to the points c (..., 2) at joint angles q (..., n):
    (..., n) [m]."""
    x = arm_points(lengths, q)
    return segment_distance(x[..., :-1, :], x[..., 1:, :], np.asarray(c)[..., None, :])


def link_parameters(lengths: tuple[float, ...], q: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The unclamped segment parameter of each link's point nearest c (..., 2), (..., n):
    in [0, 1] where the nearest point is inside the link."""
    x = arm_points(lengths, q)
    d, e = x[..., 1:, :] - x[..., :-1, :], np.asarray(c)[..., None, :] - x[..., :-1, :]
    return np.sum(e * d, axis=-1) / np.sum(d * d, axis=-1)
