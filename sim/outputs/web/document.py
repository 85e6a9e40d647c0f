"""The scene document the page plays (`static/viewer.js`): the scene's layout, the
frames of a finished run (none for a live view), the readout's rows and the slider's
marks; and the readout's values of a state, the one computation of them for both the
replays and the live view."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from sim.choices import Array
from sim.json_document import INLINE, TIME, json_value
from sim.outputs.files import strict_json
from sim.outputs.web.scene import SceneLayout
from sim.stop import Stop

VERSION = 1  # of the scene document the page reads
LABELS = ("t [s]", "distance to target [m]", "V", "min W", "contacts")
MarkKind = Literal["contact", "crossing", "stop"]


@dataclass(frozen=True)
class Mark:
    """Something the slider marks.

    Attributes:
        t: When [s].
        kind: "contact" (an episode starts), "crossing" (a barrier reached) or "stop".
        label: What: the pair in contact, the function, the stop's message.
    """

    t: float = field(metadata=TIME)
    kind: MarkKind
    label: str


@dataclass(frozen=True)
class Frames:
    """The run's frames.

    Attributes:
        t: Times (f,) [s].
        poses: Each moving geom's position [m] and quaternion per frame (f, 7 g).
        ee: The end-effector per frame (f, 3) [m].
        values: The readout's values per frame (f, len(LABELS)).
    """

    t: Array
    poses: Array
    ee: Array
    values: Array


@dataclass(frozen=True)
class SceneDocument:
    """What `static/viewer.js` plays (its module docstring has the layout).

    Attributes:
        version: Of the layout.
        title: The scenario's name.
        subtitle: Variant, law and mode.
        layout: Geoms, camera and target, written in place (`INLINE`).
        labels: The readout's rows.
        dt: Between frames [s].
        frames: The frames, or None for a live view.
        marks: The slider's marks.
        status: Lines under the readout.
    """

    version: int
    title: str
    subtitle: str
    layout: SceneLayout = field(metadata=INLINE)
    labels: tuple[str, ...]
    dt: float
    frames: Frames | None
    marks: tuple[Mark, ...]
    status: tuple[str, ...]


def stop_mark(stop: Stop) -> Mark:
    """The mark of a run's early stop: a crossing where a W_i reached 0, else a stop."""
    return Mark(stop.time, "crossing" if stop.crossed else "stop", stop.message)


def readout(t: Array, distance: Array, V: Array, W: Array, contacts: Array) -> Array:
    """`LABELS`' values, a row per state (r, 5): time [s], distance to the target [m],
    V, the smallest W_i (NaN without any: null in the document) and the contacts since
    the state before; of t, distance, V, contacts (r,) and W (r, k)."""
    min_W = W.min(axis=1) if W.shape[1] else np.full(t.size, np.nan)
    values = np.stack((t, distance, V, min_W, contacts), axis=1)
    return np.asarray(np.round(values, 6) + 0.0, np.float64)


def document_json(document: object) -> str:
    """Compact standard JSON of a scene document or a live frame (NaN as null)."""
    return json.dumps(strict_json(json_value(document)), separators=(",", ":"), allow_nan=False)
