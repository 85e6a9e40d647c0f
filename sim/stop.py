"""Why a run ended before its end time: a value to test, with its one-line message.

As SciPy's `solve_ivp` keeps `status` apart from `message`, a `Stop` keeps its kind and
time apart from the sentence a user reads, so that no caller parses the sentence.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, get_args

from sim.json_document import OMIT_NONE, TIME, named

StopKind = Literal["crossed", "nonfinite", "warning", "solver"]
STOP_KINDS: tuple[StopKind, ...] = get_args(StopKind)


@dataclass(frozen=True, kw_only=True)
class Stop:
    """Why a run stopped early, as every report, map and stress summary writes it.

    Attributes:
        kind: "crossed" (a W_i reached 0: the state left D(V)), "nonfinite" (the state
            turned NaN or infinite), "warning" (MuJoCo warned) or "solver" (the ODE
            solver gave up).
        time: When [s] (written as `t`, to 1 ns).
        function: The avoidance function that reached 0, for "crossed".
        message: The whole sentence, as a report and the terminal show it.
    """

    kind: StopKind
    time: float = field(metadata=named("t") | TIME)
    function: str | None = field(default=None, metadata=OMIT_NONE)
    message: str

    def __post_init__(self) -> None:
        if self.kind not in STOP_KINDS:
            raise ValueError(f"stop kind {self.kind!r} unknown; allowed: {STOP_KINDS}")

    def __str__(self) -> str:
        return self.message

    @property
    def crossed(self) -> bool:
        """True when the state left D(V), rather than the run failing."""
        return self.kind == "crossed"
