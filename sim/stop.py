"""Why a run ended before its end time: a value to test, with its one-line message.

As SciPy's `solve_ivp` keeps `status` apart from `message`, a `Stop` keeps its kind and
time apart from the sentence a user reads, so that no caller parses the sentence.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, get_args

StopKind = Literal["crossed", "nonfinite", "warning", "solver"]
STOP_KINDS: tuple[StopKind, ...] = get_args(StopKind)


@dataclass(frozen=True)
class Stop:
    """Why a run stopped early.

    Attributes:
        kind: "crossed" (a W_i reached 0: the state left D(V)), "nonfinite" (the state
            turned NaN or infinite), "warning" (MuJoCo warned) or "solver" (the ODE
            solver gave up).
        time: When [s].
        message: The whole sentence, as a report and the terminal show it.
        function: The avoidance function that reached 0, for "crossed".
    """

    kind: StopKind
    time: float
    message: str
    function: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in STOP_KINDS:
            raise ValueError(f"stop kind {self.kind!r} unknown; allowed: {STOP_KINDS}")

    def __str__(self) -> str:
        return self.message

    def to_json(self) -> dict[str, Any]:
        """The stop as every report, map and stress summary writes it: kind, time [s]
        (to 1 ns), the function that reached 0 (a crossing), and the sentence."""
        out: dict[str, Any] = {"kind": self.kind, "t": round(self.time, 9)}
        if self.function is not None:
            out["function"] = self.function
        return out | {"message": self.message}

    @property
    def crossed(self) -> bool:
        """True when the state left D(V), rather than the run failing."""
        return self.kind == "crossed"
