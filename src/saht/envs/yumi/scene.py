"""The ``yumi-table`` scene for MuJoCo, built from the shipped YuMi URDF (docs/environments/yumi-table.md).

The URDF (``saht/data/yumi.urdf``, BSD-2, ``saht/data/YUMI-LICENSE.txt``) gives the links' frames,
masses, inertias, joint limits, efforts and damping, but its meshes are not distributed with it.
We therefore parse it here and write an MJCF model ourselves (not MuJoCo's URDF importer, which
would look for the missing mesh files and fuse the fixed joints its own way):

- every link keeps its URDF frame, mass and inertia; the right arm's 7 revolute joints keep their
  limits and damping; the left arm is parked (its joints are frozen at :data:`LEFT_PARK`, baked into
  the body frames) and the gripper's fingers are welded closed;
- the links get capsules from each joint origin to the next (radii from the YuMi's outer
  dimensions), for drawing and mass-free geometry only; the gripper gets a box (its base) and two
  capsules (the closed fingers) whose lowest point is the tool point, 0.13 m along link 7's z;
- the right arm is under joint position control (one ``position`` actuator per joint, force
  limited to the URDF's effort) with gravity compensation of its links (``gravcomp``);
- the table is a plane at ``table_height``; the interactive area has a low rim that only the
  objects meet (it keeps them inside, as the kinematic table clamps them); the two objects are
  cylinders (discs) on free joints, with mass and friction;
- collisions are **explicit pairs only** (every geom has ``contype = conaffinity = 0``): each
  gripper geom with the table and both objects, each object with the table, the other object and
  the rim. Nothing else is ever tested, which keeps a control step at a few microseconds;
- sensors: the tool point's position, a touch sensor around the gripper (the total normal force
  of its contacts, which can only be with the table or an object on it) and the objects'
  positions.

The MJCF is plain XML text, readable by every MuJoCo 3.x (``pyproject.toml``: ``mujoco>=3.2,<4``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import numpy as np

from saht.envs.yumi.kinematics import rpy_matrix

__all__ = [
    "LEFT_PARK",
    "RIGHT_JOINTS",
    "URDF_FILE",
    "SceneConfig",
    "UrdfJoint",
    "UrdfLink",
    "build_model",
    "parse_urdf",
    "scene_xml",
    "urdf_text",
]

URDF_FILE = "yumi.urdf"

#: The right arm's joints in chain order (the URDF's: 1, 2, 7, 3, 4, 5, 6).
RIGHT_JOINTS = tuple(f"yumi_joint_{i}_r" for i in (1, 2, 7, 3, 4, 5, 6))

#: Parked posture of the left arm (rad, chain order 1, 2, 7, 3, 4, 5, 6): stretched out to the
#: robot's left and up, its gripper at (0.44, 0.50, 0.48), every link at least 9.6 cm outside the
#: space over the play area (the best of 200,000 random postures for that clearance). Its links
#: collide with nothing; the posture only matters for drawing.
LEFT_PARK = (-0.406, -1.5254, 0.7935, 0.292, -2.758, -0.1194, -1.5884)

# Capsule radii of the arm links (m), from the YuMi's outer dimensions (upper arm ~9 cm across,
# forearm ~7 cm, wrist ~6 cm); they are drawn, never collided.
_OBJECT_COLOURS = ("0.1 0.3 0.9 1", "0.1 0.7 0.2 1")  # object 1 blue, object 2 green
_LINK_RADIUS = {1: 0.045, 2: 0.045, 3: 0.04, 4: 0.04, 5: 0.035, 6: 0.03, 7: 0.03}


@dataclass(frozen=True)
class UrdfLink:
    """A URDF link's inertial part: mass (kg), centre of mass and inertia tensor in its frame."""

    name: str
    mass: float
    com: tuple[float, float, float]
    com_rpy: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]  # ixx, iyy, izz, ixy, ixz, iyz


@dataclass(frozen=True)
class UrdfJoint:
    """A URDF joint: type, parent and child links, origin (xyz, rpy), axis, limits, damping."""

    name: str
    kind: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float
    upper: float
    effort: float
    damping: float


def urdf_text() -> str:
    """The shipped YuMi URDF (``saht/data/yumi.urdf``)."""
    return resources.files("saht").joinpath("data", URDF_FILE).read_text(encoding="utf-8")


def _floats(text: str | None, n: int, default: float = 0.0) -> tuple[float, ...]:
    if text is None:
        return (default,) * n
    values = tuple(float(v) for v in text.split())
    if len(values) != n:
        raise ValueError(f"expected {n} numbers in the URDF, got {text!r}")
    return values


def parse_urdf(text: str) -> tuple[dict[str, UrdfLink], dict[str, UrdfJoint]]:
    """The links (by name, with their inertials) and joints (by name) of a URDF document."""
    root = ET.fromstring(text)
    links: dict[str, UrdfLink] = {}
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            links[link.get("name")] = UrdfLink(link.get("name"), 0.0, (0, 0, 0), (0, 0, 0), (0,) * 6)
            continue
        origin = inertial.find("origin")
        inertia = inertial.find("inertia")
        keys = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
        links[link.get("name")] = UrdfLink(
            link.get("name"),
            float(inertial.find("mass").get("value")),
            _floats(None if origin is None else origin.get("xyz"), 3),
            _floats(None if origin is None else origin.get("rpy"), 3),
            tuple(float(inertia.get(k, 0.0)) for k in keys),
        )
    joints: dict[str, UrdfJoint] = {}
    for joint in root.iter("joint"):
        if joint.find("parent") is None:  # <joint> inside <transmission>: a reference, not a joint
            continue
        origin, axis = joint.find("origin"), joint.find("axis")
        limit, dynamics = joint.find("limit"), joint.find("dynamics")
        joints[joint.get("name")] = UrdfJoint(
            joint.get("name"),
            joint.get("type"),
            joint.find("parent").get("link"),
            joint.find("child").get("link"),
            _floats(None if origin is None else origin.get("xyz"), 3),
            _floats(None if origin is None else origin.get("rpy"), 3),
            _floats(None if axis is None else axis.get("xyz"), 3, 1.0) if axis is not None else (1, 0, 0),
            float(limit.get("lower", 0.0)) if limit is not None else 0.0,
            float(limit.get("upper", 0.0)) if limit is not None else 0.0,
            float(limit.get("effort", 0.0)) if limit is not None else 0.0,
            float(dynamics.get("damping", 0.0)) if dynamics is not None else 0.0,
        )
    return links, joints


@dataclass(frozen=True)
class SceneConfig:
    """The physical parameters of the scene (docs/environments/yumi-table.md gives the reasons).

    Attributes:
        table_height: the table surface's height (m), the environment's.
        play_low, play_high: the interactive area (x, y); the rim keeps object centres inside it.
        object_radius: the objects' radius (m), the environment's.
        object_starts: the objects' start centres ``((x1, y1), (x2, y2))``.
        object_height: thickness of the disc-shaped objects (m): the kinematic contact margin, so
            the gripper resting on an object is as high as the kinematic table's touch limit.
        object_mass: mass of each object (kg).
        friction_gripper_table, friction_gripper_object, friction_object_table,
            friction_object_object: sliding friction coefficients of the contact pairs.
        rim_height: height of the rim around the interactive area (m).
        timestep: physics time step (s).
        control_rate: joint targets per second (Hz); a multiple of ``1 / timestep`` divides it.
        kp: position gain of every joint actuator (N m / rad).
        damping_ratio: actuator damping as a fraction of critical for the start posture's inertia.
        armature: rotor inertia added to every arm joint (kg m²).
        contact_timeconst: contact stiffness as MuJoCo's ``solref`` time constant (s).
        start_joints: the right arm's start posture, chain order.
    """

    table_height: float = 0.10
    play_low: tuple[float, float] = (0.20, -0.55)
    play_high: tuple[float, float] = (0.65, 0.25)
    object_radius: float = 0.03
    object_starts: tuple[tuple[float, float], tuple[float, float]] = ((0.35, -0.25), (0.45, -0.05))
    object_height: float = 0.01
    object_mass: float = 0.05
    friction_gripper_table: float = 0.2
    friction_gripper_object: float = 1.0
    friction_object_table: float = 0.3
    friction_object_object: float = 0.3
    rim_height: float = 0.02
    timestep: float = 0.0025
    control_rate: float = 200.0
    kp: float = 600.0
    damping_ratio: float = 1.0
    armature: float = 0.05
    contact_timeconst: float = 0.01
    start_joints: tuple[float, ...] = (1.2767, -1.1292, -1.2163, 0.3816, -1.7342, 1.322, -0.987)

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return max(1, round(1.0 / (self.control_rate * self.timestep)))


def _num(v: float) -> str:
    return repr(float(v))


def _vec(values) -> str:
    return " ".join(_num(v) for v in values)


def _quat(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    m = rotation
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    return q / np.linalg.norm(q)


def _frame(xyz, rpy, turn: float = 0.0) -> str:
    """``pos``/``quat`` attributes of a joint origin, optionally turned by ``turn`` about its z."""
    rot = rpy_matrix(rpy)
    if turn:
        c, s = np.cos(turn), np.sin(turn)
        rot = rot @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return f'pos="{_vec(xyz)}" quat="{_vec(_quat(rot))}"'


def _inertial(link: UrdfLink) -> str:
    """``<inertial>`` of a URDF link: its inertia tensor turned from the inertial frame into the link's."""
    ixx, iyy, izz, ixy, ixz, iyz = link.inertia
    rot = rpy_matrix(link.com_rpy)
    tensor = rot @ np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]) @ rot.T
    full = (tensor[0, 0], tensor[1, 1], tensor[2, 2], tensor[0, 1], tensor[0, 2], tensor[1, 2])
    return f'<inertial pos="{_vec(link.com)}" mass="{_num(link.mass)}" fullinertia="{_vec(full)}"/>'


def _children(joints: dict[str, UrdfJoint]) -> dict[str, list[UrdfJoint]]:
    out: dict[str, list[UrdfJoint]] = {}
    for joint in joints.values():
        out.setdefault(joint.parent, []).append(joint)
    return out


def _arm_xml(
    links: dict[str, UrdfLink],
    joints: dict[str, UrdfJoint],
    side: str,
    posture: tuple[float, ...] | None,
    config: SceneConfig,
) -> str:
    """The bodies of one arm, from ``yumi_link_1_<side>`` to its gripper.

    ``posture`` ``None``: hinge joints (the moving arm, gravity-compensated); a tuple: the joints
    frozen at those angles (chain order), baked into the body frames (the parked arm).
    """
    children = _children(joints)
    order = [f"yumi_joint_{i}_{side}" for i in (1, 2, 7, 3, 4, 5, 6)]
    angle = dict(zip(order, posture, strict=True)) if posture is not None else {}
    gravcomp = ' gravcomp="1"' if posture is None else ""
    parts: list[str] = []
    depth = 0
    for k, name in enumerate(order):
        joint = joints[name]
        link = links[joint.child]
        parts.append(
            f'<body name="{joint.child}" {_frame(joint.xyz, joint.rpy, angle.get(name, 0.0))}{gravcomp}>'
        )
        parts.append(_inertial(link))
        if posture is None:
            parts.append(
                f'<joint name="{name}" type="hinge" axis="{_vec(joint.axis)}" '
                f'range="{_num(joint.lower)} {_num(joint.upper)}" damping="{_num(joint.damping)}" '
                f'armature="{_num(config.armature)}"/>'
            )
        # a capsule from this joint's origin to the next joint's (the link's extent in the URDF)
        following = [j for j in children.get(joint.child, []) if j.kind == "revolute"]
        end = following[0].xyz if following else (0.0, 0.0, 0.007)
        if np.linalg.norm(end) > 1e-6:
            parts.append(
                f'<geom name="{joint.child}_shape" type="capsule" fromto="0 0 0 {_vec(end)}" '
                f'size="{_num(_LINK_RADIUS[k + 1])}" contype="0" conaffinity="0" mass="0" '
                f'group="1" rgba="0.75 0.75 0.75 1"/>'
            )
        depth += 1
    parts.append(_gripper_xml(links, joints, side, gravcomp))
    parts.append("</body>" * depth)
    return "\n".join(parts)


def _gripper_xml(links: dict[str, UrdfLink], joints: dict[str, UrdfJoint], side: str, gravcomp: str) -> str:
    """The gripper as one rigid body: its base and both fingers (welded closed), tool site, touch site.

    Its base frame is the URDF's ``gripper_<side>_base`` (0.007 m along link 7, turned by π);
    the fingers' URDF origins are 0.0837 m further, 6.5 mm either side. The finger capsules end at
    the tool point (0.13 m along link 7's z, 0.123 m in this frame), where the tool site is.
    """
    mount = joints[f"yumi_link_7_{side}_joint"]
    finger = joints[f"gripper_{side}_joint"]
    base = links[f"gripper_{side}_base"]
    fingers_mass = links[f"gripper_{side}_finger_r"].mass + links[f"gripper_{side}_finger_l"].mass
    reach = 0.13 - mount.xyz[2]  # the tool point in this frame
    bottom = finger.xyz[2]  # where the fingers leave the base
    radius = abs(finger.xyz[1])
    box_half = (0.035, 0.025, bottom / 2)
    tip = f"tool_{side}"
    geoms = [
        f'<geom name="gripper_{side}_base_shape" type="box" pos="0 0 {_num(bottom / 2)}" '
        f'size="{_vec(box_half)}" contype="0" conaffinity="0" mass="0" rgba="0.3 0.3 0.35 1"/>'
    ]
    for label, y in (("r", finger.xyz[1]), ("l", -finger.xyz[1])):
        geoms.append(
            f'<geom name="gripper_{side}_finger_{label}_shape" type="capsule" '
            f'fromto="0 {_num(y)} {_num(bottom)} 0 {_num(y)} {_num(reach - radius)}" '
            f'size="{_num(radius)}" contype="0" conaffinity="0" mass="0" rgba="0.2 0.2 0.2 1"/>'
        )
    ixx, iyy, izz, _, _, _ = base.inertia
    # the sensor zone: a box enclosing every gripper geom, 5 mm larger (contact points lie
    # between the surfaces, up to the penetration depth outside a geom)
    zone = (box_half[0] + 0.005, box_half[1] + 0.005, (reach + 0.005) / 2)
    return (
        f'<body name="gripper_{side}" {_frame(mount.xyz, mount.rpy)}{gravcomp}>'
        f'<inertial pos="0 0 {_num(bottom / 2)}" mass="{_num(base.mass + fingers_mass)}" '
        f'diaginertia="{_vec((ixx, iyy, izz))}"/>'
        + "".join(geoms)
        + f'<site name="{tip}" pos="0 0 {_num(reach)}" size="0.004" rgba="1 0 0 1"/>'
        f'<site name="gripper_{side}_zone" type="box" pos="0 0 {_num(zone[2])}" size="{_vec(zone)}" '
        f'rgba="0 0 0 0"/>'
        "</body>"
    )


def scene_xml(config: SceneConfig | None = None, urdf: str | None = None) -> str:
    """The MJCF text of the scene (see the module's docstring)."""
    config = SceneConfig() if config is None else config
    links, joints = parse_urdf(urdf_text() if urdf is None else urdf)
    world = joints["world_joint"]
    body = links["yumi_body"]
    lo, hi = np.asarray(config.play_low, float), np.asarray(config.play_high, float)
    r, h, table = config.object_radius, config.object_height, config.table_height
    # rim: four planes (half-spaces, their normals pointing inwards) one object radius outside the
    # interactive area, so that object centres stay inside it; only the objects meet them, and a
    # plane-cylinder contact is analytic (a box would take the general convex collider)
    inner_lo, inner_hi = lo - r, hi + r
    mid = (inner_lo + inner_hi) / 2
    half = (inner_hi - inner_lo) / 2
    rz = table + config.rim_height / 2
    walls = {  # name: (position, normal)
        "rim_xlo": ((inner_lo[0], mid[1], rz), (1.0, 0.0, 0.0)),
        "rim_xhi": ((inner_hi[0], mid[1], rz), (-1.0, 0.0, 0.0)),
        "rim_ylo": ((mid[0], inner_lo[1], rz), (0.0, 1.0, 0.0)),
        "rim_yhi": ((mid[0], inner_hi[1], rz), (0.0, -1.0, 0.0)),
    }
    rim = "".join(
        f'<geom name="{name}" type="plane" pos="{_vec(pos)}" zaxis="{_vec(normal)}" '
        f'size="{_num(max(half) + 0.02)} {_num(config.rim_height / 2)} 0.01" contype="0" conaffinity="0" '
        f'rgba="0.55 0.45 0.35 1"/>'
        for name, (pos, normal) in walls.items()
    )
    objects = "".join(
        f'<body name="object{i + 1}" pos="{_vec((*start, table + h / 2))}">'
        f'<freejoint name="object{i + 1}_free"/>'
        f'<geom name="object{i + 1}_shape" type="cylinder" size="{_num(r)} {_num(h / 2)}" '
        f'mass="{_num(config.object_mass)}" contype="0" conaffinity="0" rgba="{rgba}"/>'
        "</body>"
        for i, (start, rgba) in enumerate(zip(config.object_starts, _OBJECT_COLOURS, strict=True))
    )
    solref = f'solref="{_num(config.contact_timeconst)} 1"'
    pairs = []
    gripper = ["gripper_r_base_shape", "gripper_r_finger_r_shape", "gripper_r_finger_l_shape"]
    for g in gripper:
        pairs.append((g, "table", config.friction_gripper_table))
        pairs += [(g, f"object{i}_shape", config.friction_gripper_object) for i in (1, 2)]
    for i in (1, 2):
        pairs.append((f"object{i}_shape", "table", config.friction_object_table))
        pairs += [(f"object{i}_shape", name, config.friction_object_table) for name in walls]
    pairs.append(("object1_shape", "object2_shape", config.friction_object_object))
    contact = "".join(
        f'<pair geom1="{a}" geom2="{b}" condim="3" friction="{_num(mu)} {_num(mu)} 0.005 0.0001 0.0001" '
        f"{solref}/>"
        for a, b, mu in pairs
    )
    actuators = "".join(
        f'<position name="{name}_servo" joint="{name}" kp="{_num(config.kp)}" '
        f'forcerange="{_num(-joints[name].effort)} {_num(joints[name].effort)}" forcelimited="true"/>'
        for name in RIGHT_JOINTS
    )
    sensors = (
        '<framepos name="tool" objtype="site" objname="tool_r"/>'
        '<touch name="gripper_touch" site="gripper_r_zone"/>'
        '<framepos name="object1" objtype="body" objname="object1"/>'
        '<framepos name="object2" objtype="body" objname="object2"/>'
    )
    size = 2.0
    return f"""<mujoco model="yumi-table">
<compiler angle="radian" autolimits="true"/>
<option timestep="{_num(config.timestep)}" integrator="implicitfast" cone="pyramidal"/>
<visual><global offwidth="640" offheight="480"/></visual>
<worldbody>
<light pos="0.4 -0.2 1.5" dir="0 0 -1"/>
<geom name="table" type="plane" pos="0 0 {_num(table)}" size="{size} {size} 0.01" contype="0"
 conaffinity="0" rgba="0.85 0.8 0.7 1"/>
<geom name="play_area" type="box" pos="{_vec(((lo + hi) / 2).tolist() + [table + 1e-4])}"
 size="{_vec(((hi - lo) / 2).tolist() + [1e-4])}" contype="0" conaffinity="0" group="1"
 rgba="0.95 0.95 0.9 1"/>
{rim}
<body name="yumi_body" {_frame(world.xyz, world.rpy)}>
{_inertial(body)}
<geom name="yumi_body_shape" type="box" pos="-0.05 0 0.2" size="0.1 0.12 0.2" contype="0" conaffinity="0"
 mass="0" group="1" rgba="0.9 0.9 0.85 1"/>
{_arm_xml(links, joints, "r", None, config)}
{_arm_xml(links, joints, "l", LEFT_PARK, config)}
</body>
{objects}
</worldbody>
<contact>{contact}</contact>
<actuator>{actuators}</actuator>
<sensor>{sensors}</sensor>
</mujoco>
"""


@lru_cache(maxsize=8)
def build_model(config: SceneConfig | None = None):
    """The compiled ``mujoco.MjModel`` of the scene, with the actuators' damping set (cached).

    The damping of joint i's servo is ``2 ζ sqrt(kp · M_ii)`` with ``M_ii`` the joint's diagonal
    inertia (armature included) in the start posture: critically damped for ``ζ = 1``.
    """
    import mujoco

    config = SceneConfig() if config is None else config
    model = mujoco.MjModel.from_xml_string(scene_xml(config))
    data = mujoco.MjData(model)
    qadr = [model.jnt_qposadr[model.joint(name).id] for name in RIGHT_JOINTS]
    data.qpos[qadr] = config.start_joints
    mujoco.mj_forward(model, data)
    unit, column = np.zeros(model.nv), np.zeros(model.nv)
    dadr = [model.jnt_dofadr[model.joint(name).id] for name in RIGHT_JOINTS]
    for name, dof in zip(RIGHT_JOINTS, dadr, strict=True):
        unit[:] = 0.0
        unit[dof] = 1.0
        mujoco.mj_mulM(model, data, column, unit)  # M e_dof (the same in every MuJoCo 3.x)
        kv = 2.0 * config.damping_ratio * np.sqrt(config.kp * column[dof])
        act = model.actuator(f"{name}_servo").id
        # a position servo's force is gain·ctrl + bias0 + bias1·q + bias2·q̇: bias2 = −kv
        model.actuator_biasprm[act, 2] = -kv
    return model
