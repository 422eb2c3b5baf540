"""The PR2 model: found through the installed example-robot-data package.

PyBullet cannot resolve ``package://`` mesh paths, and the simulator moves the
base by three planar joints (x, y, yaw) under physics, so the URDF is rewritten
once into a cache directory with absolute mesh paths and a planar root. The
same file feeds Pinocchio, so kinematics and physics share one model.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
import re
import tempfile
from functools import lru_cache
from pathlib import Path

from roboflow.atomic import atomic_write_text

_PACKAGE = "example-robot-data"
_URDF = "pr2_description/urdf/pr2.urdf"

_PLANAR = """
  <link name="world_root"/>
  <link name="base_x_link">{inertial}</link>
  <link name="base_y_link">{inertial}</link>
  <joint name="base_x_joint" type="prismatic">
    <parent link="world_root"/><child link="base_x_link"/><axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="2000" velocity="1.0"/>
  </joint>
  <joint name="base_y_joint" type="prismatic">
    <parent link="base_x_link"/><child link="base_y_link"/><axis xyz="0 1 0"/>
    <limit lower="-100" upper="100" effort="2000" velocity="1.0"/>
  </joint>
  <joint name="base_yaw_joint" type="continuous">
    <parent link="base_y_link"/><child link="base_footprint"/><axis xyz="0 0 1"/>
    <limit effort="2000" velocity="1.0"/>
  </joint>
""".replace(
    "{inertial}",
    '<inertial><mass value="1.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" '
    'ixy="0" ixz="0" iyz="0"/></inertial>',
)


class AssetError(RuntimeError):
    """The robot model cannot be found: the package is missing or incomplete."""


@lru_cache(maxsize=1)
def pr2_source_urdf() -> Path:
    """The PR2 URDF shipped by the installed example-robot-data package."""
    try:
        dist = importlib.metadata.distribution(_PACKAGE)
    except importlib.metadata.PackageNotFoundError:
        raise AssetError(
            f"the package {_PACKAGE} is not installed: run 'make setup' "
            f"(or pip install {_PACKAGE})"
        ) from None
    for f in dist.files or ():
        if str(f).endswith(_URDF):
            path = Path(str(dist.locate_file(f)))
            if path.is_file():
                return path
    raise AssetError(f"{_PACKAGE} is installed but has no {_URDF}: reinstall it")


def cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(tempfile.gettempdir(),
                                                            f"roboflow-{os.getuid()}")
    path = Path(base) / "roboflow"
    path.mkdir(parents=True, exist_ok=True)
    return path


_VISUAL = re.compile(r"<visual>.*?</visual>", re.S)
# Joints that only follow others on the real robot (finger tips and parallel links
# move with the fingers; the tilting laser is not used): fixed, so the physics has
# 8 fewer joints to solve at every step.
_PASSIVE = re.compile(
    r'(<joint name="(?:[lr]_gripper_[lr]_(?:finger_tip|parallel_root)_joint|'
    r'laser_tilt_mount_joint)" type=)"(?:revolute|continuous)"')
_TIP = re.compile(r'(<joint name="[lr]_gripper_([lr])_finger_tip_joint".*?<origin rpy=")0 0 0"',
                  re.S)
_FRAME = re.compile(r'<link name="([^"]+)"\s*/>')
_MASSLESS = ('<inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" '
             'iyz="0"/></inertial>')
PADS_PARALLEL_AT = 0.28
"""The finger angle (rad) at which the fixed finger tips hold their pads parallel:
on the PR2 a linkage turns each tip back by its finger's angle, so the pads stay
parallel at any opening. Fixed, they are parallel at a 5 cm grasp (a block, a
cup's side) and within 0.25 rad of it from a handle's 2 cm to fully open."""


def _fixed_tip(m: re.Match[str]) -> str:
    """A finger tip turned back as the linkage turns it at ``PADS_PARALLEL_AT``:
    each tip's axis is the opposite of its finger's, so the left tip turns about
    -z and the right one about +z (in the URDF's axes)."""
    turn = -PADS_PARALLEL_AT if m.group(2) == "l" else PADS_PARALLEL_AT
    return f'{m.group(1)}0 0 {turn}"'
_MESH = re.compile(r'<mesh filename="([^"]+)\.stl"')


def _light_visual(block: str) -> str:
    """Draw a link with its low-polygon collision mesh where the package has one
    (``X_L.stl``), and wheels as plain cylinders: the camera renders on the CPU."""
    m = _MESH.search(block)
    if m is None:
        return block
    if m.group(1).endswith("/wheel"):
        return _MESH.sub('<cylinder radius="0.04" length="0.03"', block).replace(
            'scale="1 1 1"', "")
    low = Path(m.group(1) + "_L.stl")
    return block.replace(m.group(0), f'<mesh filename="{low}"') if low.is_file() else block


@lru_cache(maxsize=1)
def pr2_planar_urdf() -> Path:
    """The PR2 URDF with absolute mesh paths, light visual meshes and a planar
    (x, y, yaw) base."""
    source = pr2_source_urdf()
    robots = source.parents[2]
    text = source.read_text(encoding="utf-8")
    text = text.replace(f"package://{_PACKAGE}/robots/", f"{robots}/")
    text = _VISUAL.sub(lambda m: _light_visual(m.group(0)), text)
    text = _PASSIVE.sub(r'\1"fixed"', text)
    text = _TIP.sub(_fixed_tip, text)
    # A link with no <inertial> weighs 1 kg with a 1 kg m^2 inertia in PyBullet,
    # and merged into its parent it hung 2 kg on each palm (tool and LED frames),
    # 1 kg on the right finger (the gripper's virtual gap joint) and 4 kg on the head
    # (camera frames): the wrists lagged and the right finger drove through what it
    # held. They are frames, massless.
    text = _FRAME.sub(lambda m: f'<link name="{m.group(1)}">{_MASSLESS}</link>', text)
    start = text.index(">", text.index("<robot")) + 1
    text = text[:start] + _PLANAR + text[start:]
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    path = cache_dir() / f"pr2_planar_{digest}.urdf"
    if not path.exists():
        atomic_write_text(path, text)
    return path
