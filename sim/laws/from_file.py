"""A user's control law from a Python file: `--law FILE.py:ClassName`.

The class is written against a small protocol (`docs/write-your-own-law.md`):

    class MyLaw:
        def __init__(self, setup):            # a `LawSetup`; setup.params is [law.params]
            ...
        def acceleration(self, t, q, w):      # joint accelerations (n,) [rad/s^2]
            ...                               # for q [rad], w [rad/s] (n,), time t [s]

and optionally `barrier_names` (a tuple of names) with `barriers(self, t, q, w)` (their
values, kept positive: a run stops where one reaches 0), and `uses_dynamics = True` with
`acceleration(self, t, q, w, dynamics)`, which then gets M(q), b(q, w) and the torque
limits (`controller.laws.base.TorqueBounds`) on MuJoCo under a torque limit, else None.

The file is read once, hashed (SHA-256) and executed from those bytes, so the hash a
report records is that of the code that ran; a report names the file and its hash, and
a rerun from it refuses a file that changed. On Dask workers the law is loaded again
from its path and checked against the hash: the path and the hash travel, not the class.

A law from a file has no Lyapunov function of its own: its runs report as V the energy
1/2 |p - p*|^2 + 1/2 |w|^2, and stop on its own `barriers` (or a non-finite state).
"""

from __future__ import annotations

import copy
import hashlib
import inspect
import sys
import types
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from controller import ArmGeometry, Target, forward_kinematics
from controller.kernel import Kernel
from controller.laws.base import Command, ControlLaw, ControlOutput, TorqueBounds
from sim.choices import Array
from sim.errors import OutsideDomain, RunFailed, ScenarioError
from sim.input_files import read_regular
from sim.json_document import Document
from sim.laws.file_kernel import check_kernel, user_kernel
from sim.laws.registry import LawEntry, LawSetup, is_file_law, law_names
from sim.value_checks import quote

MAX_LAW_FILE = 1_000_000  # [bytes]: a law is code a person wrote, not data
# (path, sha256) -> the file's bytes and its module's namespace
_LOADED: dict[tuple[Path, str], tuple[bytes, Document]] = {}


@dataclass(frozen=True)
class LawFile:
    """`FILE.py:ClassName`, resolved: the file, the class and the file's SHA-256.

    Attributes:
        path: The file, absolute.
        class_name: The class it defines.
        sha256: SHA-256 of the file's bytes when it was read.
    """

    path: Path
    class_name: str
    sha256: str

    @classmethod
    def of(cls, spec: str, base: Path, expect_sha256: str | None = None) -> LawFile:
        """The law `spec` names, its path relative to `base`; one line if the file cannot
        be read, is not a regular file, is too large, or differs from `expect_sha256`."""
        name, _, class_name = spec.rpartition(":")
        path = (base / name).resolve()
        label = f"law file {quote(name)}"
        if not path.exists():
            raise ScenarioError(f"{label} does not exist (resolved: {path})")
        data = read_regular(path, label, MAX_LAW_FILE, ScenarioError)
        digest = hashlib.sha256(data).hexdigest()
        if expect_sha256 is not None and digest != expect_sha256:
            raise ScenarioError(
                f"{label} is not the file the run names (sha256 {digest[:12]}..., expected "
                f"{expect_sha256[:12]}...): it changed since; allowed: the file as it was"
            )
        if (path, digest) not in _LOADED:  # executed once per process and content
            # The module is named by the content (numba's cache of a kernel finds it by
            # that name), so the same bytes at another path are the module already run.
            same = [loaded for (_, d), loaded in _LOADED.items() if d == digest]
            _LOADED[(path, digest)] = same[0] if same else (data, _execute(path, data, label))
        return cls(path, class_name, digest)

    @property
    def spec(self) -> str:
        """`PATH:ClassName` with the absolute path (what a resolved scenario writes)."""
        return f"{self.path}:{self.class_name}"

    def build(self, setup: LawSetup) -> FileLaw:
        """The user's law for this setup, wrapped for the loops."""
        label = f"law file {self.path.name}"
        if (self.path, self.sha256) not in _LOADED:  # a worker process: read it again
            LawFile.of(str(self.path), Path("/"), self.sha256)
        source, namespace = _LOADED[(self.path, self.sha256)]
        user_class: Any = namespace.get(self.class_name)
        if not inspect.isclass(user_class):
            raise ScenarioError(f"{label} defines no class {quote(self.class_name)}")
        if not callable(getattr(user_class, "acceleration", None)):
            raise ScenarioError(
                f"{label}: class {self.class_name} has no method acceleration(self, t, q, w)"
            )
        factory: Any = user_class  # the user's class, whatever its signature says
        try:
            law = factory(setup)
        except BaseException as err:  # the user's code: any failure is one line
            raise ScenarioError(
                f"{label}: {self.class_name}(setup) raised {_failure(err)}"
            ) from None
        label = f"{self.path.name}:{self.class_name}"
        return FileLaw(setup.geometry, setup.target, law, label, source, self.sha256)


def _execute(path: Path, data: bytes, label: str) -> Document:
    """Run the file's code as a module of its own; one line for any failure."""
    module = types.ModuleType(f"lyapunov_arm_law_{hashlib.sha256(data).hexdigest()[:12]}")
    module.__file__ = str(path)
    # In sys.modules as an imported module is: dataclasses and typing look it up there.
    sys.modules[module.__name__] = module
    try:
        exec(compile(data, str(path), "exec"), module.__dict__)
    except BaseException as err:  # the user's code: a syntax error, an import
        del sys.modules[module.__name__]
        raise ScenarioError(f"{label} fails to load: {_failure(err)}") from None
    return module.__dict__


def _failure(err: BaseException) -> str:
    """What the user's code raised, as a message says it; an interrupt (Ctrl-C, a signal
    as `sim.signals` raises it) is raised on, so that it still ends the command. Any other
    exception, of whatever class the user derived it from, is the law's failure."""
    if isinstance(err, KeyboardInterrupt):
        raise err
    return f"{type(err).__name__}: {err}"


@dataclass(frozen=True)
class FileLaw(ControlLaw):
    """A user's law as the loops take a law (`controller.laws.base.ControlLaw`).

    The loops ask a law for u only through `command`, once per control update (so a law
    with state, an integrator or a filter, sees each update once); `watch` gives the
    energy and the barriers without calling it. On the kinematic model `evaluate` calls
    it with the dynamics None.

    Attributes:
        geometry: Link lengths [m].
        target: The end-effector target [m].
        law: The user's object.
        label: `FILE.py:ClassName`, for messages.
        source: The file's bytes; sha256: their SHA-256 (where its kernel is cached).
    """

    geometry: ArmGeometry
    target: Target
    law: Any
    label: str
    source: bytes = field(default=b"", repr=False)
    sha256: str = ""
    _names: tuple[str, ...] = field(init=False, repr=False)
    _kernel: list[Kernel | None] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        names = getattr(self.law, "barrier_names", ())
        valid = isinstance(names, tuple | list) and all(isinstance(n, str) and n for n in names)
        if not valid or len(set(names)) != len(names):
            raise ScenarioError(
                f"{self.label}: barrier_names must be a tuple of distinct names, got {names!r}"
            )
        if names and not callable(getattr(self.law, "barriers", None)):
            raise ScenarioError(f"{self.label}: barrier_names without a method barriers(t, q, w)")
        object.__setattr__(self, "_names", tuple(names))
        object.__setattr__(self, "_kernel", [])

    def __getstate__(self) -> Document:
        """The law without its compiled kernel, which a process compiles or loads itself."""
        return {**self.__dict__, "_kernel": []}

    def __setstate__(self, state: Document) -> None:
        self.__dict__.update(state)

    @property
    def names(self) -> tuple[str, ...]:
        """The law's own barriers, by name (`barrier_names`), or none."""
        return self._names

    @property
    def uses_dynamics(self) -> bool:
        """True: u comes from `command` alone (with M, b and the limits under a torque
        limit, for a user's law that asks for them with `uses_dynamics = True`)."""
        return True

    @property
    def wants_dynamics(self) -> bool:
        """Whether the user's `acceleration` takes the dynamics as a fourth argument."""
        return bool(getattr(self.law, "uses_dynamics", False))

    def kernel(self) -> Kernel | None:
        """The user's kernel (`kernel(self)`, `sim.laws.file_kernel`), compiled once; None
        for a class without one, which the physics loop evaluates in Python."""
        if not self._kernel:
            found = user_kernel(
                self.law, self.label, self.source, self.sha256, self.wants_dynamics
            )
            self._kernel.append(found)
        return self._kernel[0]

    def avoidance_values(self, p: Array, q: Array, t: float | Array = 0.0) -> Array:
        """The law's barriers at q (n,) (zero rates), or an empty array."""
        return self._barriers(float(t), q, np.zeros_like(q))

    def watch(self, p: Array, q: Array, w: Array, t: float = 0.0) -> ControlOutput:
        """The energy V and the barriers at one state; u is NaN (it comes from `command`)."""
        V = np.array(self._energy(q, w))
        nan = np.full(self.geometry.joints, np.nan)
        return ControlOutput(nan, nan.copy(), V, self._barriers(t, q, w))

    def evaluate(self, p: Array, q: Array, w: Array, t: float | Array = 0.0) -> ControlOutput:
        """u, V and the barriers at each state of a batch (..., n), at one time or one per
        state [s]: the kinematic model's right-hand side (the dynamics None)."""
        lead, n = q.shape[:-1], self.geometry.joints
        times = np.broadcast_to(np.asarray(t, dtype=float), lead).reshape(-1)
        u, V, W = [], [], []
        for qi, wi, ti in zip(q.reshape(-1, n), w.reshape(-1, n), times, strict=True):
            u.append(self._acceleration(float(ti), qi, wi, None))
            V.append(self._energy(qi, wi))
            W.append(self._barriers(float(ti), qi, wi))
        return ControlOutput(
            np.array(u).reshape(*lead, n),
            np.full((*lead, n), np.nan),
            np.array(V).reshape(lead),
            np.array(W).reshape(*lead, len(self.names)),
        )

    def check_start(self, p: Array, q: Array, w: Array) -> None:
        """The law answers at the initial state (the dynamics None) and its barriers are
        positive there: a start outside the law's own domain is bad input, as a built-in
        W_i <= 0 at the start is, not a run that stops (or, on the kinematic model, never
        looks) at t = 0."""
        try:
            barriers = self.watch(p, q, w).W
            self.command(p, q, w, None)
        except RunFailed as err:
            raise ScenarioError(f"at the initial state: {err}") from None
        kernel = self.kernel()
        if kernel is not None:
            check_kernel(kernel, p, q, w, len(self.names))
        for name, value in zip(self.names, barriers, strict=True):
            if not value > 0:
                raise OutsideDomain(
                    f"{self.label}: barrier {name} = {value:.4g} at the initial state; "
                    "allowed: a start where every barrier is > 0"
                )

    def command(
        self, p: Array, q: Array, w: Array, torque: TorqueBounds | None = None, t: float = 0.0
    ) -> Command:
        """The user's acceleration at one state, with the dynamics if it asks for them."""
        return Command(self._acceleration(t, q, w, torque))

    def _acceleration(self, t: float, q: Array, w: Array, torque: TorqueBounds | None) -> Array:
        dynamics = (torque,) if self.wants_dynamics else ()
        u = self._call("acceleration", t, t, q.copy(), w.copy(), *dynamics)
        n = self.geometry.joints
        if u.shape != (n,):
            raise RunFailed(
                f"{self.label}: acceleration returned shape {u.shape} at t = {t:.4f} s; "
                f"allowed: ({n},), one per joint [rad/s^2]"
            )
        self._check_finite("acceleration", u, t)
        return u

    def _barriers(self, t: float, q: Array, w: Array) -> Array:
        if not self.names:
            return np.zeros(0)
        values = self._call("barriers", t, t, q.copy(), w.copy())
        if values.shape != (len(self.names),):
            raise RunFailed(
                f"{self.label}: barriers returned shape {values.shape} at t = {t:.4f} s; "
                f"allowed: ({len(self.names)},), one per name in barrier_names"
            )
        self._check_finite("barriers", values, t)
        return values

    def _call(self, method: str, t: float, *args: Any) -> Array:
        """The user's method, its answer as floats; any failure one line with the time."""
        try:
            answer = np.asarray(getattr(self.law, method)(*args))
        except BaseException as err:  # the user's code: a bug is one line
            raise RunFailed(
                f"{self.label}: {method} raised {_failure(err)} at t = {t:.4f} s"
            ) from None
        # Only real numbers: a cast to float would read strings as numbers and drop the
        # imaginary part of a complex one.
        if answer.dtype.kind not in "iuf":
            raise RunFailed(
                f"{self.label}: {method} returned {answer.tolist()!r} at t = {t:.4f} s; "
                "allowed: real numbers (int or float)"
            )
        return answer.astype(float)

    def _check_finite(self, method: str, values: Array, t: float) -> None:
        if not np.all(np.isfinite(values)):
            raise RunFailed(
                f"{self.label}: {method} returned {values.tolist()} at t = {t:.4f} s; "
                "allowed: finite values"
            )

    def _energy(self, q: Array, w: Array) -> float:
        e = forward_kinematics(self.geometry, q) - np.array((self.target.x, self.target.y))
        return 0.5 * float(e @ e) + 0.5 * float(w @ w)


@dataclass(frozen=True)
class FileLawEntry(LawEntry):
    """A law from a file as the registry's entries are: the same questions, its answers.

    Attributes:
        file: The file, read and hashed.
        user_params: Its own table `[law.params]`, as given.
    """

    file: LawFile | None = None
    user_params: Document = field(default_factory=dict, hash=False)

    @classmethod
    def of(cls, file: LawFile, user_params: Document, src: str) -> FileLawEntry:
        """The entry of `file`'s class; one line if the class takes a registered name."""
        if file.class_name in law_names():
            raise ScenarioError(
                f"{src}: law class {file.class_name!r} takes a registered law's name "
                "(outputs are named after it); allowed: another name"
            )
        return cls(
            name=file.spec,
            description=f"{file.class_name} of {file.path.name}",
            table="law.params",
            params=None,
            default=None,
            build=file.build,
            file=file,
            user_params=user_params,
        )

    def __eq__(self, other: object) -> bool:
        """The same file and table: `build`, the file's bound method, compares the file
        by identity, which a pickled copy on a worker is not."""
        if not isinstance(other, FileLawEntry):
            return NotImplemented
        return (self.file, self.user_params) == (other.file, other.user_params)

    def __hash__(self) -> int:
        return hash(self.file)

    @property
    def _file(self) -> LawFile:
        assert self.file is not None  # set by `of`, the only way one is made
        return self.file

    @property
    def label(self) -> str:
        """The class's name."""
        return self._file.class_name

    @property
    def kinematic_fk_start(self) -> bool:
        """Yes: the law sees q and w only, so its end-effector is FK(q) from the start."""
        return True

    def answers_to(self, name: str) -> bool:
        """Whether `name` is `FILE.py:ClassName` of this class."""
        return is_file_law(name) and name.rpartition(":")[2] == self._file.class_name

    def setup_params(self, law_params: Document, joints: int) -> Any:
        """`[law.params]`, a copy for each law built: a user's law may change it."""
        return copy.deepcopy(self.user_params)

    def reported(self, law_params: Document, joints: int) -> Document:
        """The file by its absolute path, its hash and its own table."""
        return self.resolved()

    def resolved(self) -> Document:
        """The file by its absolute path, its hash and its own table."""
        return {"name": self._file.spec, "sha256": self._file.sha256, "params": self.user_params}

    def inputs(self) -> tuple[tuple[str, Path], ...]:
        """The law's file."""
        return (("law file", self._file.path),)

    def check_start(self, setup: Callable[[], LawSetup], p: Array, q: Array, w: Array) -> None:
        """The law answers at the initial state, inside its own domain
        (`FileLaw.check_start`)."""
        self._file.build(setup()).check_start(p, q, w)
