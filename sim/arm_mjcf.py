"""What the code reads off an arm's MJCF: the physical properties the controller and
the scenarios depend on, the files it loads, and the checks of its structure."""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn
from xml.etree import ElementTree

import mujoco
import numpy as np

from controller import ParameterError
from controller.params import MAX_LINKS, require_finite, require_per_joint, require_positive
from sim.errors import ModelError, ScenarioError
from sim.input_files import read_regular, read_text
from sim.mujoco_messages import one_line
from sim.value_checks import quote

# Names the code relies on; `tests/test_physics_scene.py` checks the models have each of them.
# A given MJCF names its hinges as it likes (models/arm.xml: shoulder, elbow; a generated
# one: joint1..jointn), each motor after its hinge, and its link k's collision geom `linkK`.
HOUSING_GEOM = "shoulder_housing"
END_EFFECTOR_SITE = "end_effector"
TARGET_SITE = "target"
MAX_INCLUDES = 100  # files an arm MJCF may include (at any depth) or load as assets
# The attributes that name a file MuJoCo would load as an asset, per element, and the
# <compiler> attribute of the folder it is found in.
ASSET_FILES = {
    "mesh": (("file",), "meshdir"),
    "skin": (("file",), "meshdir"),
    "hfield": (("file",), "meshdir"),
    "texture": (
        ("file", "fileright", "fileleft", "fileup", "filedown", "filefront", "fileback"),
        "texturedir",
    ),
}


def link_geom(k: int) -> str:
    """The collision geom of link `k` (1 at the shoulder): `link1`, `link2`, ..."""
    return f"link{k}"


@dataclass(frozen=True)
class ArmProperties:
    """What the controller and the scene must know of the physical arm, link 1 first.

    Attributes:
        lengths: (l1, ..., ln): hinge k's axis to hinge k + 1's, the last to the
            `end_effector` site [m].
        radii: Radius of each link's collision geom [m].
        masses: Mass of each link's body [kg].
        link1_start: Distance from the shoulder axis where link 1's geometry starts [m].
        housing_radius: Radius of the shoulder housing [m] (what a camera keeps in view).
    """

    lengths: tuple[float, ...]
    radii: tuple[float, ...]
    masses: tuple[float, ...]
    link1_start: float
    housing_radius: float

    def __post_init__(self) -> None:
        for name, values in (
            ("link lengths", self.lengths),
            ("link radii", self.radii),
            ("link masses", self.masses),
        ):
            require_per_joint(name, values)
        if not len(self.lengths) == len(self.radii) == len(self.masses):
            raise ParameterError(
                f"{len(self.lengths)} link lengths, {len(self.radii)} radii and "
                f"{len(self.masses)} masses; allowed: one of each per link"
            )
        require_finite("link 1's start", self.link1_start)
        require_positive("housing radius", self.housing_radius)

    @property
    def links(self) -> int:
        """Number of links n (and of hinges)."""
        return len(self.lengths)

    @property
    def link_radius(self) -> float:
        """Largest radius of the link capsules [m]."""
        return max(self.radii)

    @property
    def link_geoms(self) -> tuple[str, ...]:
        """The links' collision geoms, link 1 first."""
        return tuple(link_geom(k) for k in range(1, self.links + 1))


def link_count_error(label: str, hinges: int, links: int) -> ScenarioError:
    """The one line for a model whose hinges are not as many as the scenario's lengths."""
    return ScenarioError(
        f"{label} has {hinges} joints but the scenario's arm gives {links} lengths; "
        "allowed: one hinge per length"
    )


@dataclass(frozen=True)
class ModelFiles:
    """An arm MJCF, every file it `<include>`s and every mesh, skin, height field and
    texture file it names, read before MuJoCo sees them.

    MuJoCo is handed these bytes, never the paths, so that what it loads is what was
    checked (regular files, each within `MAX_INPUT_FILE`) and what the report hashes.
    A generated arm (`sim.arm_model`) has no file: MuJoCo compiles its spec, and `xml` is
    the text `MjSpec.to_xml` writes of it, which only the report's hash reads (it rounds
    to 6 digits; the report's scenario holds the exact lengths).

    Attributes:
        path: The MJCF; None for a generated arm.
        xml: Its text.
        include: Each `<include file>` as written -> the bytes of that file.
        assets: Each asset file as written -> its bytes.
        paths: The MJCF, the included and the asset files on disk (inputs no output may
            replace).
    """

    path: Path | None
    xml: str
    include: dict[str, bytes]
    assets: dict[str, bytes]
    paths: tuple[Path, ...]

    def sha256(self) -> str:
        """SHA-256 of the MJCF itself."""
        return hashlib.sha256(self.xml.encode()).hexdigest()

    def include_sha256(self) -> dict[str, str]:
        """SHA-256 of each included file, by its name in the MJCF."""
        files = self.include | self.assets
        return {name: hashlib.sha256(data).hexdigest() for name, data in files.items()}


def read_model_files(path: Path) -> ModelFiles:
    """The MJCF at `path` and its includes (MuJoCo resolves an include's name, at any
    depth, against the folder of the top file); one line if one cannot be read."""
    xml = read_text(path, f"model {path}", ModelError)
    include: dict[str, bytes] = {}
    paths = [path]
    pending = _includes(xml.encode())
    while pending:
        name = pending.pop(0)
        if name in include:
            continue
        _check_count(path, len(include))
        included = path.parent / name
        label = f"model {path}: included file {quote(name)}"
        include[name] = read_regular(included, label, error=ModelError)
        paths.append(included)
        pending += _includes(include[name])
    assets: dict[str, bytes] = {}
    folders = _folders([xml.encode(), *include.values()])
    for text in [xml.encode(), *include.values()]:
        for name, folder in _asset_files(text, folders):
            if name in assets:
                continue
            _check_count(path, len(include) + len(assets))
            file = path.parent / folder / name
            label = f"model {path}: asset file {quote(name)}"
            assets[name] = read_regular(file, label, error=ModelError)
            paths.append(file)
    return ModelFiles(path, xml, include, assets, tuple(paths))


def _check_count(path: Path, read: int) -> None:
    if read >= MAX_INCLUDES:
        raise ModelError(
            f"model {path} includes or loads more than {MAX_INCLUDES} files; "
            f"allowed: at most {MAX_INCLUDES}"
        )


def _parsed(xml: bytes) -> ElementTree.Element | None:
    """The MJCF's tree; None for one that does not parse (MuJoCo then says what is wrong)."""
    try:
        return ElementTree.fromstring(xml)
    except ElementTree.ParseError:
        return None


def _folders(texts: list[bytes]) -> dict[str, str]:
    """The <compiler> meshdir and texturedir of the model's files (empty: beside it)."""
    found = {"meshdir": "", "texturedir": ""}
    for text in texts:
        root = _parsed(text)
        for compiler in [] if root is None else root.iter("compiler"):
            found |= {k: v for k, v in compiler.attrib.items() if k in found}
    return found


def _asset_files(xml: bytes, folders: dict[str, str]) -> list[tuple[str, str]]:
    """(file as written, its folder) of every asset file an MJCF text names."""
    root = _parsed(xml)
    out = []
    for tag, (attributes, folder) in ASSET_FILES.items():
        for element in [] if root is None else root.iter(tag):
            out += [
                (element.attrib[a], folders[folder]) for a in attributes if a in element.attrib
            ]
    return out


def _includes(xml: bytes) -> list[str]:
    """The `file` of every `<include>` in an MJCF text; none in one that does not parse
    (MuJoCo then says what is wrong with it)."""
    root = _parsed(xml)
    return (
        []
        if root is None
        else [e.attrib["file"] for e in root.iter("include") if "file" in e.attrib]
    )


def load_arm_spec(path: Path) -> mujoco.MjSpec:
    """Parse an arm MJCF from its files' bytes (`read_model_files`), naming the file in
    the error if MuJoCo rejects it."""
    files = read_model_files(path)
    try:
        spec = mujoco.MjSpec.from_string(files.xml, include=files.include, assets=files.assets)
    except (ValueError, OSError) as err:
        raise ModelError(f"model {path}: MuJoCo cannot load it: {one_line(err)}") from None
    # Asset files are handed over above; a kind this reader does not know is still found
    # beside the MJCF, as from_file finds it.
    spec.modelfiledir = str(path.parent) + os.sep
    return spec


def read_arm_properties(path: Path, links: int | None = None) -> ArmProperties:
    """Read lengths, thickness and masses off a compiled arm MJCF (`arm_properties`).

    Args:
        path: MJCF file of the arm.
        links: The number of lengths the caller has for it; None: any (2 to `MAX_LINKS`).

    Raises:
        SimError: The file does not load, is not the chain the code relies on, or has
            another number of hinges than `links` (ScenarioError).
    """
    return arm_properties(load_arm_spec(path), f"model {path}", links)


def arm_properties(spec: mujoco.MjSpec, label: str, links: int | None = None) -> ArmProperties:
    """Read lengths, thickness and masses off an arm's spec, compiled and checked.

    The hinges are read in kinematic-tree order, shoulder first (`_check_structure`
    says what the chain must be); link k is the hinge's geom `linkK`, its length the
    distance to the next hinge's axis, the last to the `end_effector` site.

    Args:
        spec: The arm (a given MJCF, or a generated one).
        label: How messages name it: "model PATH".
        links: The number of lengths the caller has for it; None: any.

    Raises:
        SimError: MuJoCo does not compile it, it is not the chain the code relies on, or
            it has another number of hinges than `links` (ScenarioError).
    """
    try:
        model = spec.compile()
    except ValueError as err:
        raise ModelError(f"{label}: MuJoCo cannot compile it: {one_line(err)}") from None
    if links is not None and model.njnt != links:
        raise link_count_error(label, model.njnt, links)
    _check_structure(model, label)
    _check_memory(spec, model, label)
    bodies = model.jnt_bodyid
    link1 = model.geom(link_geom(1))
    try:
        return ArmProperties(
            lengths=(
                *(float(model.body_pos[b][0]) for b in bodies[1:]),
                float(model.site(END_EFFECTOR_SITE).pos[0]),
            ),
            radii=tuple(float(model.geom(link_geom(k + 1)).size[0]) for k in range(model.njnt)),
            masses=tuple(float(model.body_mass[b]) for b in bodies),
            # A capsule's frame is centred on its segment with z along it; link 1 lies along x.
            link1_start=float(link1.pos[0] - link1.size[1]),
            housing_radius=float(model.geom(HOUSING_GEOM).rbound[0]),
        )
    except ParameterError as err:
        raise ModelError(f"{label}: {err}") from None


def _check_memory(spec: mujoco.MjSpec, model: mujoco.MjModel, label: str) -> None:
    """No arena smaller than MuJoCo's own choice: an overflow is an mju_error, which in
    the compiled loop would end the process instead of raising."""
    if spec.memory == -1:
        return
    default = spec.copy()
    default.memory = -1
    needed = default.compile().narena
    if model.narena < needed:
        raise ModelError(
            f"{label}: <size memory> gives an arena of {model.narena} bytes; allowed: "
            f"at least MuJoCo's default for this model, {needed}"
        )


def _check_structure(model: mujoco.MjModel, label: str) -> None:
    """What the controller assumes of the arm, checked on the compiled model.

    A serial chain of 2 to `MAX_LINKS` hinges, each about +z in a frame not rotated
    against the world's (the paper's plane), each on its own body, a child of the
    previous hinge's, the first at the world's origin; hinge k + 1's body at (l_k, 0, 0)
    from hinge k's, the `end_effector` site at (l_n, 0, 0) on the last; link k's geom on
    hinge k's body; one motor per hinge, named after it, on it, with a finite nonzero
    gear.
    """

    def fail(what: str) -> NoReturn:
        raise ModelError(f"{label}: {what}")

    if model.nsensor:
        fail("the arm MJCF must define no sensors: the scene adds its own distance sensors")
    if model.npair or model.opt.enableflags & mujoco.mjtEnableBit.mjENBL_OVERRIDE:
        fail("contact <pair>s and the override flag are not supported: margins come from geoms")
    n = model.njnt
    if not (2 <= n <= MAX_LINKS and model.nv == n):
        fail(f"the arm must be a chain of 2 to {MAX_LINKS} hinges, found {n} joints")
    joints = [model.joint(j).name for j in range(n)]
    if not all(joints):
        fail("every hinge needs a name: its motor is named after it")
    names = {
        mujoco.mjtObj.mjOBJ_GEOM: (*(link_geom(k + 1) for k in range(n)), HOUSING_GEOM),
        mujoco.mjtObj.mjOBJ_SITE: (END_EFFECTOR_SITE, TARGET_SITE),
        mujoco.mjtObj.mjOBJ_ACTUATOR: joints,
    }
    for obj, required in names.items():
        for name in required:
            if mujoco.mj_name2id(model, obj, name) < 0:
                fail(f"missing {obj.name[6:].lower()} named {quote(name)}")
    bodies = model.jnt_bodyid
    for j, name in enumerate(joints):
        if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
            fail(f"joint {quote(name)} must be a hinge")
        if not np.allclose(model.jnt_axis[j], (0.0, 0.0, 1.0), atol=1e-9):
            fail(
                f"joint {quote(name)} must turn about +z, its axis is {model.jnt_axis[j].tolist()}"
            )
        if not np.allclose(model.body_quat[bodies[j]], (1.0, 0.0, 0.0, 0.0), atol=1e-9):
            fail(f"the body of joint {quote(name)} must not be rotated")
        if j and model.body_parentid[bodies[j]] != bodies[j - 1]:
            fail(
                f"the body of joint {quote(name)} must be a child of that of "
                f"{quote(joints[j - 1])}"
            )
        if model.geom_bodyid[model.geom(link_geom(j + 1)).id] != bodies[j]:
            fail(f"geom {quote(link_geom(j + 1))} must be on the body of joint {quote(name)}")
    end_effector = model.site(END_EFFECTOR_SITE)
    if end_effector.bodyid[0] != bodies[-1]:
        fail(f"site {quote(END_EFFECTOR_SITE)} must be on the body of joint {quote(joints[-1])}")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)  # at qpos0: where the shoulder sits in the world
    if not (
        np.allclose(data.xpos[bodies[0]], 0.0, atol=1e-9)
        and np.allclose(data.xquat[bodies[0]], (1.0, 0.0, 0.0, 0.0), atol=1e-9)
    ):
        fail("the shoulder's body must sit at the world's origin, not rotated")
    offsets = [
        (f"the body of joint {quote(name)}", model.body_pos[b])
        for name, b in zip(joints[1:], bodies[1:], strict=True)
    ]
    offsets.append((f"site {quote(END_EFFECTOR_SITE)}", end_effector.pos))
    for what, pos in offsets:
        if not (pos[0] > 0 and abs(pos[1]) < 1e-9 and abs(pos[2]) < 1e-9):
            fail(f"{what} must lie on its link's x axis, at (l, 0, 0); it is at {pos.tolist()}")
    if model.nu != n:
        fail(f"the arm must have one motor per joint ({n}), found {model.nu} actuators")
    for j, name in enumerate(joints):
        actuator = model.actuator(name)
        if actuator.trntype[0] != mujoco.mjtTrn.mjTRN_JOINT or actuator.trnid[0] != j:
            fail(f"actuator {quote(name)} must drive joint {quote(name)}")
        gear = float(actuator.gear[0])
        if not (math.isfinite(gear) and abs(gear) > 1e-9):
            fail(f"actuator {quote(name)} needs a finite nonzero gear, has {gear!r}")
