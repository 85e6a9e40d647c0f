"""Physical properties of an arm MJCF that the controller and the scenarios depend on."""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn
from xml.etree import ElementTree

import mujoco
import numpy as np

from sim.common import quote, read_regular, read_text
from sim.errors import ModelError

# Names the code relies on; `tests/test_physics_scene.py` checks the model has each of them.
JOINTS = ("shoulder", "elbow")
ARM_GEOMS = ("link1", "link2")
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


@dataclass(frozen=True)
class ArmProperties:
    """What the kinematic controller must know of the physical arm.

    Attributes:
        l1: Shoulder axis to elbow axis [m].
        l2: Elbow axis to the end-effector site [m].
        link_radius: Largest radius of the link capsules [m].
        link1_start: Distance from the shoulder axis where link 1's geometry starts [m].
        masses: Link masses (link 1, link 2) [kg].
        housing_radius: Radius of the shoulder housing [m] (what a camera keeps in view).
    """

    l1: float
    l2: float
    link_radius: float
    link1_start: float
    masses: tuple[float, float]
    housing_radius: float


@contextlib.contextmanager
def quiet_warnings() -> Iterator[None]:
    """MuJoCo's warning handler silenced inside the block, restored after it.

    MuJoCo's own handler prints to stderr and writes MUJOCO_LOG.TXT into the working
    folder. The dynamic loop reads the same warnings from MjData.warning and reports them
    in one line, so while it runs the handler is a no-op; outside, a user's program
    keeps whatever handler it had.
    """
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda _message: None)
    try:
        yield
    finally:
        mujoco.set_mju_user_warning(previous)


def one_line(err: BaseException) -> str:
    """MuJoCo's multi-line messages (error, then the element) as one line."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    return "; ".join(lines) or type(err).__name__


@dataclass(frozen=True)
class ModelFiles:
    """An arm MJCF, every file it `<include>`s and every mesh, skin, height field and
    texture file it names, read before MuJoCo sees them.

    MuJoCo is handed these bytes, never the paths, so that what it loads is what was
    checked (regular files, each within `MAX_INPUT_FILE`) and what the report hashes.

    Attributes:
        path: The MJCF.
        xml: Its text.
        include: Each `<include file>` as written -> the bytes of that file.
        assets: Each asset file as written -> its bytes.
        paths: The MJCF, the included and the asset files on disk (inputs no output may
            replace).
    """

    path: Path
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


def read_arm_properties(path: Path) -> ArmProperties:
    """Read lengths, thickness and masses off a compiled arm model.

    Args:
        path: MJCF file of the arm.

    Returns:
        The arm's properties.

    Raises:
        SimError: The file does not load or lacks an element the code refers to.
    """
    spec = load_arm_spec(path)
    try:
        model = spec.compile()
    except ValueError as err:
        raise ModelError(f"model {path}: MuJoCo cannot compile it: {one_line(err)}") from None
    names = {
        mujoco.mjtObj.mjOBJ_JOINT: JOINTS,
        mujoco.mjtObj.mjOBJ_GEOM: (*ARM_GEOMS, HOUSING_GEOM),
        mujoco.mjtObj.mjOBJ_SITE: (END_EFFECTOR_SITE, TARGET_SITE),
        mujoco.mjtObj.mjOBJ_ACTUATOR: JOINTS,
    }
    for obj, required in names.items():
        for name in required:
            if mujoco.mj_name2id(model, obj, name) < 0:
                raise ModelError(f"model {path}: missing {obj.name[6:].lower()} named '{name}'")
    _check_structure(model, path)
    _check_memory(spec, model, path)
    elbow_body = model.jnt_bodyid[model.joint("elbow").id]
    link1 = model.geom("link1")
    # A capsule's frame is centred on its segment with z along it; link 1 lies along x.
    link1_start = float(link1.pos[0] - link1.size[1])
    return ArmProperties(
        l1=float(model.body_pos[elbow_body][0]),
        l2=float(model.site("end_effector").pos[0]),
        link_radius=float(max(model.geom(g).size[0] for g in ARM_GEOMS)),
        link1_start=link1_start,
        masses=(
            float(model.body_mass[model.jnt_bodyid[model.joint("shoulder").id]]),
            float(model.body_mass[elbow_body]),
        ),
        housing_radius=float(model.geom(HOUSING_GEOM).rbound[0]),
    )


def _check_memory(spec: mujoco.MjSpec, model: mujoco.MjModel, path: Path) -> None:
    """No arena smaller than MuJoCo's own choice: an overflow is an mju_error, which in
    the compiled loop would end the process instead of raising."""
    if spec.memory == -1:
        return
    default = spec.copy()
    default.memory = -1
    needed = default.compile().narena
    if model.narena < needed:
        raise ModelError(
            f"model {path}: <size memory> gives an arena of {model.narena} bytes; allowed: "
            f"at least MuJoCo's default for this model, {needed}"
        )


def _check_structure(model: mujoco.MjModel, path: Path) -> None:
    """What the controller assumes of the arm, checked on the compiled model.

    Exactly the two hinges `shoulder` and `elbow`, both about +z in frames not rotated
    against the world's (the plane of the paper); the elbow's body at (l1, 0, 0) from the
    shoulder's and the end-effector at (l2, 0, 0) from the elbow's; one motor per joint,
    on that joint, with a finite nonzero gear.
    """

    def fail(what: str) -> NoReturn:
        raise ModelError(f"model {path}: {what}")

    if model.nsensor:
        fail("the arm MJCF must define no sensors: the scene adds its own distance sensors")
    if model.npair or model.opt.enableflags & mujoco.mjtEnableBit.mjENBL_OVERRIDE:
        fail("contact <pair>s and the override flag are not supported: margins come from geoms")
    if model.njnt != 2 or model.nv != 2:
        fail(f"the arm must have exactly the two hinges {JOINTS}, found {model.njnt} joints")
    for name in JOINTS:
        joint = model.joint(name)
        if joint.type[0] != mujoco.mjtJoint.mjJNT_HINGE:
            fail(f"joint {quote(name)} must be a hinge")
        if not np.allclose(joint.axis, (0.0, 0.0, 1.0), atol=1e-9):
            fail(f"joint {quote(name)} must turn about +z, its axis is {joint.axis.tolist()}")
        body = model.jnt_bodyid[joint.id]
        if not np.allclose(model.body_quat[body], (1.0, 0.0, 0.0, 0.0), atol=1e-9):
            fail(f"the body of joint {quote(name)} must not be rotated")
    shoulder_body = model.jnt_bodyid[model.joint("shoulder").id]
    elbow_body = model.jnt_bodyid[model.joint("elbow").id]
    if model.body_parentid[elbow_body] != shoulder_body:
        fail("the elbow's body must be a child of the shoulder's")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)  # at qpos0: where the shoulder sits in the world
    if not (
        np.allclose(data.xpos[shoulder_body], 0.0, atol=1e-9)
        and np.allclose(data.xquat[shoulder_body], (1.0, 0.0, 0.0, 0.0), atol=1e-9)
    ):
        fail("the shoulder's body must sit at the world's origin, not rotated")
    offsets = (
        ("the elbow's body", model.body_pos[elbow_body]),
        ("site 'end_effector'", model.site(END_EFFECTOR_SITE).pos),
    )
    for what, pos in offsets:
        if not (pos[0] > 0 and abs(pos[1]) < 1e-9 and abs(pos[2]) < 1e-9):
            fail(f"{what} must lie on its link's x axis, at (l, 0, 0); it is at {pos.tolist()}")
    if model.nu != 2:
        fail(f"the arm must have one motor per joint (2), found {model.nu} actuators")
    for name in JOINTS:
        actuator = model.actuator(name)
        if actuator.trntype[0] != mujoco.mjtTrn.mjTRN_JOINT or (
            actuator.trnid[0] != model.joint(name).id
        ):
            fail(f"actuator {quote(name)} must drive joint {quote(name)}")
        gear = float(actuator.gear[0])
        if not (math.isfinite(gear) and abs(gear) > 1e-9):
            fail(f"actuator {quote(name)} needs a finite nonzero gear, has {gear!r}")
