"""Every law through one door: a user's law with a compiled kernel, and what it refuses."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from helpers import folder_snapshot
from sim import Scenario, load_scenario, run
from sim.cli import main
from sim.folders import MODELS_DIR

EXAMPLE = MODELS_DIR / "examples" / "joint_pd.py"


def joint_pd(scenario: Scenario, compiled: bool) -> Scenario:
    name = "CompiledJointPD" if compiled else "JointPD"
    return scenario.with_law(f"{EXAMPLE}:{name}")


def test_the_compiled_joint_pd_runs_its_python_form_on_mujoco_to_1e_12() -> None:
    """Scenario 1 under a torque limit with noise: the run the kernel gives, compiled,
    is the one its Python form gives at the hand-backs, sample for sample."""
    from sim.physics.stress import Stress

    s = load_scenario("scenario1").with_variant("clearance")
    stress = Stress(torque_limit=(40.0,), noise=(1e-3, 1e-3), seed=3)
    forms = [
        run(joint_pd(s, compiled), "dynamic", t_final=2.0, stress=stress)
        for compiled in (False, True)
    ]
    python, kernel = (r.trajectory for r in forms)
    for name in ("q", "w", "tau", "V", "W", "p"):
        assert np.max(np.abs(getattr(python, name) - getattr(kernel, name))) <= 1e-12, name
    assert python.saturated_steps == kernel.saturated_steps > 0
    assert python.stop is None and kernel.stop is None


def test_the_compiled_joint_pd_gives_its_python_forms_physics_map() -> None:
    """A 4 x 4 physics map of Scenario 2 (two workers): the same outcome and final
    distance, to 1e-12, in every cell."""
    from sim.studies.sweep.options import SweepOptions
    from sim.studies.sweep.physics import physics_map
    from sim.studies.sweep.plan import map_plan

    s = load_scenario("scenario2").with_variant("clearance")
    python, kernel = (
        physics_map(
            map_plan(joint_pd(s, c), SweepOptions(grid=4, t_final=1.0, tolerance=0.01)), workers=2
        )
        for c in (False, True)
    )
    assert len(python.runs) == len(kernel.runs) > 0
    for a, b in zip(python.runs, kernel.runs, strict=True):
        assert a.outcome == b.outcome and a.steps == b.steps
        assert a.final_distance is not None and b.final_distance is not None
        assert abs(a.final_distance - b.final_distance) <= 1e-12


def test_on_a_dask_cluster_the_compiled_joint_pd_gives_its_python_forms_map() -> None:
    """A 3 x 3 map of Scenario 1 on a LocalCluster's worker, which loads the law from its
    path and hash and compiles its kernel there, against the Python form on this process:
    the same outcome and final distance, to 1e-12, in every cell."""
    import distributed

    from sim.studies.parallel import FREE_PORTS
    from sim.studies.sweep.options import SweepOptions
    from sim.studies.sweep.physics import physics_map
    from sim.studies.sweep.plan import map_plan

    s = load_scenario("scenario1").with_variant("clearance")
    python = physics_map(
        map_plan(joint_pd(s, False), SweepOptions(grid=3, t_final=0.5, tolerance=0.01)), workers=1
    )
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, **FREE_PORTS) as c:
        kernel = physics_map(
            map_plan(joint_pd(s, True), SweepOptions(grid=3, t_final=0.5, tolerance=0.01)),
            scheduler=c.scheduler_address,
        )
    assert len(python.runs) == len(kernel.runs) > 0
    for a, b in zip(python.runs, kernel.runs, strict=True):
        assert a.outcome == b.outcome and a.steps == b.steps
        assert a.final_distance is not None and b.final_distance is not None
        assert abs(a.final_distance - b.final_distance) <= 1e-12


def test_a_kernel_is_cached_in_the_projects_cache_not_beside_the_users_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The law's folder holds its file and the report, nothing else; the kernel's cache
    lies in the project's cache, under the file's SHA-256."""
    import hashlib

    folder, cache = tmp_path / "law", tmp_path / "cache"
    folder.mkdir()
    law = folder / "pd.py"
    law.write_bytes(EXAMPLE.read_bytes())
    monkeypatch.setenv("LYAPUNOV_ARM_CACHE", str(cache))
    argv = ["run", "scenario1", "--mode", "dynamic", "--t-final", "0.2"]
    report = folder / "run.json"
    assert main([*argv, "--law", f"{law}:CompiledJointPD", "--json", str(report)]) == 0
    capsys.readouterr()
    assert sorted(p.name for p in folder.iterdir()) == ["pd.py", "run.json"]
    digest = hashlib.sha256(law.read_bytes()).hexdigest()
    (copy,) = (cache / "laws").glob(f"*/{digest}.py")  # one build of the project's
    assert copy.read_bytes() == law.read_bytes()
    cached = {p.name.split(".")[1] for p in (copy.parent / "__pycache__").glob("*.nbi")}
    assert {"watch", "command"} <= {name.split("-")[0] for name in cached}


KERNEL_HEAD = """
import numpy as np
from controller.kernel import Kernel

class K:
    def __init__(self, setup):
        self.n = len(setup.theta0)

    def acceleration(self, t, q, w):
        return -w

    def kernel(self):
        return Kernel(watch, command, np.zeros(1), work=0)
"""
WATCH = """
def watch(t, p, q, w, data, work, W):
    return 1.0
"""
COMMAND = """
def command(t, p, q, w, watched, M, b, limit, data, work, u):
{body}
    return 0
"""
U_IS_W = "    for j in range(q.shape[0]):\n        u[j] = -w[j]"
BAD_KERNELS = {
    "kernel() gives no Kernel": (
        KERNEL_HEAD.replace("Kernel(watch, command, np.zeros(1), work=0)", "42")
        + WATCH
        + COMMAND.format(body=U_IS_W),
        "kernel() returned a int; allowed: a controller.kernel.Kernel",
        2,
    ),
    "a watch of the wrong arguments": (
        KERNEL_HEAD + WATCH.replace("data, work, W", "data, W") + COMMAND.format(body=U_IS_W),
        "kernel watch takes 6 arguments; allowed: watch(t, p, q, w, data, work, W) -> V",
        2,
    ),
    "a command that does not compile": (
        KERNEL_HEAD + WATCH + COMMAND.format(body="    u[0] = {'a': 1}['a'] + 'x'"),
        "kernel command does not compile as command(t, p, q, w, watched, M, b, limit, data, "
        "work, u) -> status: ",
        2,
    ),
    "a write outside u": (
        KERNEL_HEAD + WATCH + COMMAND.format(body="    u[q.shape[0]] = 1.0"),
        "its kernel raised IndexError at the initial state: index 2 is out of bounds for axis "
        "0 with size 2 (W has 0 entries, u 2, work 0)",
        2,
    ),
    "a non-finite u at the start": (
        KERNEL_HEAD + WATCH + COMMAND.format(body="    u[0] = np.nan"),
        "its kernel gave V = 1.0, W = [], u = [nan, 0.0] at the initial state; allowed: "
        "finite values",
        2,
    ),
    "a non-finite u later": (
        KERNEL_HEAD + WATCH + COMMAND.format(body="    if t > 0.1:\n        u[1] = np.inf"),
        "its kernel's command gave u = [0.0, inf] at t = 0.1010 s; allowed: finite values "
        "[rad/s^2]",
        1,
    ),
    "a command that raises in compiled code": (
        KERNEL_HEAD
        + WATCH
        + COMMAND.format(body=U_IS_W + "\n    if t > 0.1:\n        raise ValueError('too late')"),
        "its kernel raised ValueError at t = 0.1010 s: too late",
        1,
    ),
    "a kernel that asks for the dynamics its class does not take": (
        KERNEL_HEAD.replace("work=0)", "work=0, uses_dynamics=True)")
        + WATCH
        + COMMAND.format(body=U_IS_W),
        "the kernel says uses_dynamics=True and the class does not; allowed: "
        "uses_dynamics = True on the class",
        2,
    ),
    "a status other than the two": (
        KERNEL_HEAD + WATCH + COMMAND.format(body="    if t > 0.1:\n        return 7"),
        "its kernel's command returned 7 at t = 0.1010 s; allowed: 0 (u written) or 1 "
        "(Python answers the update)",
        1,
    ),
}


@pytest.mark.parametrize("case", BAD_KERNELS)
def test_a_bad_kernel_is_one_line_naming_the_file_and_nothing_written(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Before any work (exit 2), or at the step (exit 1): one line naming the file and
    what is wrong, no traceback, no report."""
    source, message, code = BAD_KERNELS[case]
    (tmp_path / "k.py").write_text(source)
    out = tmp_path / "out"
    out.mkdir()
    before = folder_snapshot(tmp_path)
    argv = ["run", "scenario1", "--mode", "dynamic", "--t-final", "0.3", "--law"]
    assert main([*argv, f"{tmp_path / 'k.py'}:K", "--json", str(out / "r.json")]) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert "k.py:K: " + message in err, err
    assert folder_snapshot(tmp_path) == before


def test_the_paper_law_through_a_file_kernel_is_the_built_in_to_the_bit() -> None:
    """`paper_kernel.py`, whose kernel is the built-in's own functions and data: the door
    adds nothing to what a built-in computes (the same samples, bit for bit)."""
    law = MODELS_DIR / "examples" / "paper_kernel.py"
    s = load_scenario("scenario2").with_variant("clearance")
    built_in = run(s, "dynamic", t_final=1.0).trajectory
    from_file = run(s.with_law(f"{law}:PaperKernel"), "dynamic", t_final=1.0).trajectory
    for name in ("q", "w", "tau", "V", "W"):
        assert np.array_equal(getattr(built_in, name), getattr(from_file, name)), name
    assert math.isclose(built_in.t[-1], 1.0)


def test_with_kernels_in_python_a_later_write_outside_u_is_one_line_with_the_time(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """LYAPUNOV_ARM_KERNELS=python runs the kernel as Python code: a write outside u,
    which compiled code would not see, is the IndexError NumPy raises, as one line with
    the time (exit 1), after the one line that says the mode."""
    body = "    for j in range(q.shape[0]):\n        u[j] = -w[j]\n    if t > 0.1:\n"
    source = KERNEL_HEAD + WATCH + COMMAND.format(body=body + "        u[q.shape[0] + 3] = 1.0")
    (tmp_path / "k.py").write_text(source)
    monkeypatch.setenv("LYAPUNOV_ARM_KERNELS", "python")
    argv = ["run", "scenario1", "--mode", "dynamic", "--t-final", "0.3"]
    assert main([*argv, "--law", f"{tmp_path / 'k.py'}:K"]) == 1
    note, error = capsys.readouterr().err.splitlines()
    assert note.startswith("note: LYAPUNOV_ARM_KERNELS=python: ")
    assert error == (
        "error: k.py:K: its kernel's command raised IndexError at t = 0.1010 s: index 5 is "
        "out of bounds for axis 0 with size 2"
    )


def test_with_kernels_in_python_the_joint_pd_runs_as_compiled(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The compiled joint PD's kernel as Python code gives the compiled run to 1e-12."""
    s = joint_pd(load_scenario("scenario1").with_variant("clearance"), compiled=True)
    compiled = run(s, "dynamic", t_final=0.2).trajectory
    monkeypatch.setenv("LYAPUNOV_ARM_KERNELS", "python")
    python = run(s, "dynamic", t_final=0.2).trajectory
    for name in ("q", "w", "tau", "V", "W"):
        assert np.max(np.abs(getattr(python, name) - getattr(compiled, name))) <= 1e-12, name


def test_an_unknown_kernels_mode_is_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("LYAPUNOV_ARM_KERNELS", "fast")
    assert main(["run", "scenario1", "--mode", "dynamic", "--t-final", "0.1"]) == 2
    assert capsys.readouterr().err == (
        "error: LYAPUNOV_ARM_KERNELS='fast'; allowed: compiled, python\n"
    )


def test_a_kernel_barrier_that_turns_nan_stops_the_run_as_non_finite(tmp_path: Path) -> None:
    """A NaN is no W > 0: the loop stops at that step, and says the state turned
    non-finite rather than that a barrier was crossed."""
    watch = (
        "def watch(t, p, q, w, data, work, W):\n"
        "    W[0] = np.nan if t > 0.1 else 1.0\n"
        "    return 1.0\n"
    )
    source = KERNEL_HEAD.replace(
        "        self.n = len(setup.theta0)\n",
        "        self.n = len(setup.theta0)\n        self.barrier_names = ('b',)\n"
        "        self.barriers = lambda t, q, w: [1.0]\n",
    )
    (tmp_path / "k.py").write_text(source + watch + COMMAND.format(body=U_IS_W))
    s = load_scenario("scenario1").with_law(f"{tmp_path / 'k.py'}:K")
    stop = run(s, "dynamic", t_final=0.3).trajectory.stop
    assert stop is not None and stop.kind == "nonfinite" and math.isclose(stop.time, 0.101)


# A computed-torque law that reads the dynamics, and its data through `matrix`: the
# kernel of the same formulas as its Python form, which hands the updates after 0.2 s
# back to Python.
DYNAMICS_LAW = """
import numpy as np
from controller.kernel import ANSWERED, HAND_BACK, Kernel, matrix
from sim.studies.sweep.options import SweepOptions
from sim.studies.sweep.plan import map_plan

class Torque:
    uses_dynamics = True

    def __init__(self, setup):
        self.gains = np.array([[3.0, 2.0], [0.5, 0.25]])  # (kp, kd), the share of b

    def acceleration(self, t, q, w, dynamics):
        u = -self.gains[0, 0] * q - self.gains[0, 1] * w
        if dynamics is not None:
            u = u - self.gains[1, 0] * dynamics.b / np.diag(dynamics.M)
        return u

    def kernel(self):
        return Kernel(watch, command, self.gains.ravel(), work=0, uses_dynamics=True)


def watch(t, p, q, w, data, work, W):
    return 0.5 * (w[0] * w[0] + w[1] * w[1])


def command(t, p, q, w, watched, M, b, limit, data, work, u):
    if t > 0.2:
        return HAND_BACK
    gains = matrix(data, 0, 2, 2)
    for j in range(q.shape[0]):
        u[j] = -gains[0, 0] * q[j] - gains[0, 1] * w[j]
        if limit.shape[0]:
            u[j] = u[j] - gains[1, 0] * b[j] / M[j, j]
    return ANSWERED
"""


def test_a_kernel_under_a_torque_limit_gets_m_b_and_the_limits_and_hands_updates_back(
    tmp_path: Path,
) -> None:
    """Under a torque limit the kernel gets the arm's M, b and limits, reads its data as
    a matrix, and hands the updates after 0.2 s back: the run is the Python form's,
    which gets the dynamics at every update, to 1e-12."""
    from sim.physics import loop
    from sim.physics.stress import Stress

    (tmp_path / "torque.py").write_text(DYNAMICS_LAW)
    s = load_scenario("scenario1").with_law(f"{tmp_path / 'torque.py'}:Torque")
    stress = Stress(torque_limit=(60.0,))
    kernel = run(s, "dynamic", t_final=0.4, stress=stress).trajectory
    loop.COMPILED = False
    try:
        python = run(s, "dynamic", t_final=0.4, stress=stress).trajectory
    finally:
        loop.COMPILED = True
    for name in ("q", "w", "tau"):  # V is each form's own (the kernel's: |w|^2 / 2)
        assert np.max(np.abs(getattr(python, name) - getattr(kernel, name))) <= 1e-12, name
    unlimited = run(s, "dynamic", t_final=0.4).trajectory
    assert np.max(np.abs(unlimited.q - kernel.q)) > 1e-6  # b mattered: it is read


def test_the_built_in_laws_kernels_run_as_python_as_compiled(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """LYAPUNOV_ARM_KERNELS=python on the built-in laws' kernels (the paper's, the CBF
    filter's at a torque limit): the compiled run, to 1e-12."""
    from sim.physics.stress import Stress

    s = load_scenario("scenario2").with_variant("clearance")
    for law, stress in (("lyapunov", None), ("cbf", Stress(torque_limit=(500.0,)))):
        compiled = run(s.with_law(law), "dynamic", t_final=0.02, stress=stress).trajectory
        monkeypatch.setenv("LYAPUNOV_ARM_KERNELS", "python")
        python = run(s.with_law(law), "dynamic", t_final=0.02, stress=stress).trajectory
        monkeypatch.delenv("LYAPUNOV_ARM_KERNELS")
        for name in ("q", "w", "tau", "V", "W"):
            gap = np.max(np.abs(getattr(python, name) - getattr(compiled, name)))
            assert gap <= 1e-12, (law, name)


def test_a_file_law_whose_kernel_compiled_still_pickles() -> None:
    """The compiled kernel stays in its process: the law pickles (for a pool or Dask) and
    compiles or loads its kernel again where it is unpickled."""
    import pickle

    law = joint_pd(load_scenario("scenario1"), compiled=True).control_law()
    assert law.kernel() is not None
    again = pickle.loads(pickle.dumps(law))
    assert (
        again.kernel() is not None and again.kernel().data.tolist() == law.kernel().data.tolist()
    )
