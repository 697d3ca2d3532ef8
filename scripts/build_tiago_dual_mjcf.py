"""Write ``vkc_gym/assets/tiago_dual.xml`` from example-robot-data's ``tiago_dual.urdf`` (PAL Robotics' TIAGo++).

The MJCF is the robot's single source of truth (MuJoCo simulates it, Pinocchio loads it); this script records
how its numbers were obtained, so that a reviewer can re-derive them. ``tests/test_tiago_model.py`` checks that
running it reproduces the committed file byte for byte, and checks the file itself against the URDF.

What is copied, what is derived:
- Joint origins (xyz, rpy → quaternion), axes, position limits, velocity limits (the actuators' ``ctrlrange``),
  effort limits (``forcerange``) and joint damping of both arms: copied from the URDF.
- Masses, centres of mass and inertias: copied for every arm link; for a MJCF body that stands for several URDF
  links held still (the base with its wheels, casters and suspension; the torso with the head; each Hey5 hand
  with its fingers) the composite of those links, at zero wheel/caster/head/finger angles and the documented
  torso lift height.
- Geoms: primitives fitted to the URDF's visual meshes (capsules along each arm link's principal axis, boxes on
  the axis-aligned extents) or the URDF's own primitive collision shapes (torso column, casters, wheels).
- Grasp frame ``hand_{side}_grasping_frame`` and the wrist F/T site: the URDF's frames of the same meaning.
- Tool frames (the controller's ``vkc_{side}_tool_frame``) ``hand_{side}_tool_frame``: at the grasp frame, the left
  one the grasp frame itself, the right one turned π about the grasp frame's x axis
  (:data:`RIGHT_TOOL_FROM_GRASP`). The URDF's right arm is the left one mirrored, so its grasp frame's z axis points
  down where the left one's points up: the two grasp frames are 179.998° apart at home, where the virtual
  end-effector's half-way rotation ``R_1 R(k, θ/2)`` is not defined (the axis ``k`` of a half turn flips sign under
  any perturbation, and v's frame with it by 180°: the 12 s straight walk of held-out seed 10002 reached the 300 N
  force limit at 1.7 s on that flip). With both z axes up the tool frames are 116° apart about the vertical and v's
  frame at home is the torso's.

Run: ``PYTHONPATH=$PWD .venv/bin/python scripts/build_tiago_dual_mjcf.py [--check]``.
"""

from __future__ import annotations

import argparse
import importlib.metadata as md
import struct
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "vkc_gym" / "assets" / "tiago_dual.xml"

#: Fixed torso lift [m] above its zero (torso_lift_joint's range is [0, 0.35]).
TORSO_LIFT_HEIGHT = 0.15
SIDES = ("left", "right")
#: The right tool frame in the right grasp frame: a half turn about its x axis, so that its z axis points up like
#: the left one's (module docstring: the half-way rotation of two frames 180° apart is not defined).
RIGHT_TOOL_FROM_GRASP = pin.SE3(np.diag([1.0, -1.0, -1.0]), np.zeros(3))
ARM_LINKS = 7
#: Controller gain of each arm joint's velocity servo [N m s/rad], by joint number: 20 x the effort limit, so
#: that a servo saturates at a 0.05 rad/s tracking error. A simulator choice, not a URDF fact.
KV_PER_EFFORT = 20.0
#: Reflected rotor inertia [kg m^2] added to every arm joint (simulator regularisation, not a URDF fact).
ARM_ARMATURE = 0.01
#: The nominal arm posture (vkc_home_arm_configuration) [rad], left arm 1-7 then right arm 1-7: the
#: table-carrying posture (a task choice, not a robot fact). Grasp frames 0.50 m ahead of, 0.30 m below and
#: +-0.20 m beside torso_lift_link, fingers horizontal around a vertical handle (hand z axis vertical), the
#: hand's yaw left free. Found once by an
#: offline IK (scipy SLSQP from least-squares seeds) that maximised Yoshikawa's measure (sqrt det JJ^T = 0.049 per
#: arm) with a log barrier on the joint limits (closest 0.26 rad) and a penalty on the static torques for a 20 N
#: vertical load at each grasp frame (at most 0.43 of a joint's effort limit). The URDF's arms are mirror images
#: only to 3 mm, so each arm was solved for its own (mirrored) target; rounded to 1e-4 rad.
HOME_ARM_CONFIGURATION = np.array(
    [0.3424, 0.2848, 1.7444, 2.0976, 1.2555, -0.1198, -0.0171, 0.3495, 0.285, 1.7419, 2.091, 1.2564, -0.1195, -0.017]
)


def urdf_path() -> Path:
    dist = md.distribution("example-robot-data")
    for f in dist.files or []:
        if str(f).endswith("tiago_description/robots/tiago_dual.urdf"):
            return Path(dist.locate_file(f))
    raise SystemExit("example-robot-data ships no tiago_description/robots/tiago_dual.urdf")


def _floats(s: str | None, n: int = 3) -> np.ndarray:
    return np.zeros(n) if s is None else np.array([float(x) for x in s.split()])


def _origin(el: ET.Element | None) -> pin.SE3:
    if el is None:
        return pin.SE3.Identity()
    return pin.SE3(pin.rpy.rpyToMatrix(*_floats(el.get("rpy"))), _floats(el.get("xyz")))


class Urdf:
    def __init__(self, path: Path):
        self.root = ET.parse(path).getroot()
        self.mesh_dir = path.parent.parent / "meshes"
        self.links = {link.get("name"): link for link in self.root.findall("link")}
        self.joints = {j.get("name"): j for j in self.root.findall("joint")}
        self.parent_joint = {j.find("child").get("link"): j for j in self.joints.values()}
        self.children: dict[str, list[str]] = {}
        for j in self.joints.values():
            self.children.setdefault(j.find("parent").get("link"), []).append(j.find("child").get("link"))

    def subtree(self, link: str, stop: tuple[str, ...] = ()) -> list[str]:
        out = [link]
        for c in self.children.get(link, []):
            if c not in stop:
                out += self.subtree(c, stop)
        return out

    def world_placement(self, link: str) -> pin.SE3:
        """Placement of ``link`` in base_footprint at zero joint angles and the torso at TORSO_LIFT_HEIGHT."""
        if link not in self.parent_joint:
            return pin.SE3.Identity()
        j = self.parent_joint[link]
        X = self.world_placement(j.find("parent").get("link")) * _origin(j.find("origin"))
        if j.get("name") == "torso_lift_joint":
            X = X * pin.SE3(np.eye(3), TORSO_LIFT_HEIGHT * _floats(j.find("axis").get("xyz")))
        return X

    def relative(self, frame: str, link: str) -> pin.SE3:
        return self.world_placement(frame).actInv(self.world_placement(link))

    def inertia(self, link: str) -> pin.Inertia:
        el = self.links[link].find("inertial")
        if el is None:
            return pin.Inertia.Zero()
        m = float(el.find("mass").get("value"))
        X = _origin(el.find("origin"))
        a = {k: float(v) for k, v in el.find("inertia").attrib.items()}
        I_c = np.array([[a["ixx"], a["ixy"], a["ixz"]], [a["ixy"], a["iyy"], a["iyz"]], [a["ixz"], a["iyz"], a["izz"]]])
        return pin.Inertia(m, X.translation, X.rotation @ I_c @ X.rotation.T)

    def composite(self, frame: str, links: list[str]) -> pin.Inertia:
        total = pin.Inertia.Zero()
        for link in links:
            total += self.relative(frame, link).act(self.inertia(link))
        return total

    def mesh_vertices(self, link: str, frame: str | None = None) -> np.ndarray:
        """The visual mesh vertices of ``link`` (scaled), expressed in ``frame`` (default: the link itself)."""
        vis = self.links[link].find("visual")
        geom = vis.find("geometry/mesh")
        rel = geom.get("filename").split("meshes/")[1]
        v = _read_stl(self.mesh_dir / rel) * _floats(geom.get("scale") or "1 1 1")
        X = _origin(vis.find("origin"))
        if frame is not None:
            X = self.relative(frame, link) * X
        return v @ X.rotation.T + X.translation


def _read_stl(path: Path) -> np.ndarray:
    b = path.read_bytes()
    if b[:5] == b"solid" and b"facet" in b[:300]:
        rows = [ln.split()[1:4] for ln in b.decode(errors="ignore").splitlines() if ln.strip().startswith("vertex")]
        return np.array(rows, dtype=float)
    n = struct.unpack("<I", b[80:84])[0]
    tri = np.frombuffer(b[84 : 84 + 50 * n], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    return tri["v"].reshape(-1, 3).astype(float)


# ---------------------------------------------------------------------------------------------- formatting
def f(x: float) -> str:
    """Shortest repr that round-trips, with signed zeros and sub-1e-15 noise written as 0."""
    x = float(x)
    if abs(x) < 1e-15:
        return "0"
    s = repr(x)
    return s[:-2] if s.endswith(".0") else s


def fv(v) -> str:
    return " ".join(f(x) for x in np.asarray(v, dtype=float).ravel())


def g(x: float) -> str:
    """A computed value (a composite, a product of rotations) to 12 significant digits, so that a rebuild on
    another machine, whose last bits may differ, writes the same text."""
    x = float(x)
    return "0" if abs(x) < 1e-15 else f"{x:.12g}"


def gv(v) -> str:
    return " ".join(g(x) for x in np.asarray(v, dtype=float).ravel())


def quat(R: np.ndarray) -> str | None:
    """MJCF ``quat`` (w x y z) of a rotation, or None for the identity."""
    if np.allclose(R, np.eye(3), atol=1e-15):
        return None
    q = pin.Quaternion(R)
    q.normalize()
    wxyz = np.array([q.w, q.x, q.y, q.z])
    if wxyz[0] < 0:
        wxyz = -wxyz
    return gv(wxyz)


def pose_attrs(X: pin.SE3) -> str:
    s = "" if np.allclose(X.translation, 0, atol=1e-15) else f' pos="{gv(X.translation)}"'
    q = quat(X.rotation)
    return s + (f' quat="{q}"' if q else "")


def inertial(I: pin.Inertia) -> str:
    c = I.lever
    M = I.inertia  # about the COM, body axes
    full = [M[0, 0], M[1, 1], M[2, 2], M[0, 1], M[0, 2], M[1, 2]]
    if not np.any(np.abs(full) > 0):
        return f'<inertial pos="{gv(c)}" mass="{g(I.mass)}" diaginertia="0 0 0"/>'
    return f'<inertial pos="{gv(c)}" mass="{g(I.mass)}" fullinertia="{gv(full)}"/>'


def round_geom(x: np.ndarray, nd: int = 4) -> np.ndarray:
    return np.round(np.asarray(x, dtype=float), nd) + 0.0


def capsule_fit(v: np.ndarray, p0: np.ndarray, p1: np.ndarray, name: str, cls: str) -> str:
    """A capsule on the segment p0-p1 (a link's joint axis origin to the next one's) with the radius that the
    median vertex of the link's mesh lies within (a sphere at p0 when the segment is empty)."""
    d = p1 - p0
    n2 = float(d @ d)
    t = np.clip((v - p0) @ d / n2, 0.0, 1.0) if n2 > 0 else np.zeros(len(v))
    r = float(np.median(np.linalg.norm(v - (p0 + np.outer(t, d)), axis=1)))
    if n2 == 0:
        return f'<geom name="{name}" class="{cls}" type="sphere" size="{fv(round_geom([r]))}" pos="{fv(p0)}"/>'
    return (
        f'<geom name="{name}" class="{cls}" type="capsule" size="{fv(round_geom([r]))}" '
        f'fromto="{fv(round_geom(np.concatenate([p0, p1])))}"/>'
    )


def box_fit(v: np.ndarray, name: str, cls: str, shrink: float = 1.0) -> str:
    lo, hi = v.min(axis=0), v.max(axis=0)
    return (
        f'<geom name="{name}" class="{cls}" type="box" size="{fv(round_geom(shrink * 0.5 * (hi - lo)))}" '
        f'pos="{fv(round_geom(0.5 * (hi + lo)))}"/>'
    )


# ---------------------------------------------------------------------------------------------- the model
HEADER = """<!--
  TIAGo++ (PAL Robotics' TIAGo dual-arm) for whole-body VKC control: a differential-drive base and two 7-DoF arms.

  GENERATED by scripts/build_tiago_dual_mjcf.py from example-robot-data's
  robots/tiago_description/robots/tiago_dual.urdf; tests/test_tiago_model.py checks the two agree. This file is
  the single source of the robot's kinematics and inertia: MuJoCo simulates it and Pinocchio
  (pin.buildModelFromMJCF) computes on it. Units: m, rad, kg, kg m^2, N, N m, s.

  From the URDF: every arm joint's origin, axis, position limits (`range`), velocity limit (its velocity
  actuator's `ctrlrange`), effort limit (`forcerange`) and damping; every arm link's mass, COM and inertia;
  the grasp frames hand_{left,right}_grasping_frame (the Hey5 hands') and the wrist F/T sensors.
  Tool frames (vkc_*_tool_frame) hand_{left,right}_tool_frame: at the grasp frames, the right one turned pi about
  its x axis so that both z axes point up (the mirrored grasp frames are 180 deg apart at home, where the virtual
  end-effector's half-way rotation is undefined); at home v's frame is then the torso's.
  Lumped (composite inertia of links held still): base_link = the PMB2 base with wheels, casters, suspension,
  cover, antennas, IMU, laser and the fixed torso column; torso_lift_link = torso and head (head joints at 0);
  hand_{side}_palm_link = the Hey5 hand with its fingers at 0 and the F/T sensor's tool side
  (wrist_{side}_ft_tool_link, whose frame is the palm's). The URDF gives every finger link 1e-3 kg m^2 "to
  stabilize simulation", so each hand's inertia (about 0.04 kg m^2) is the URDF's, not a real hand's.
  Torso: the lift joint is not a joint; the torso is fixed at TORSO_LIFT_HEIGHT above its zero (custom numeric
  `torso_lift_height`, in m; the joint's range is [0, 0.35]), so torso_lift_link sits at base_footprint +
  (-0.062, 0, 0.0985 + 0.193 + 0.597 + height) and base_link at base_footprint + (0, 0, 0.0985).
  Structure (FLAT): one joint per body, and every body without a joint hangs directly from the nearest body
  with one (base_link and torso_lift_link from base_footprint; the tool flange, F/T link and hand from
  arm_{side}_7_link), because Pinocchio 4.1's MJCF parser misplaces a site in a jointless body whose parent is
  jointless too (it drops the outer body's offset); bodies are the URDF links of the same name and pose.
  Not copied: the joints' Coulomb friction (1 N m in the URDF): the velocity servos' gain dominates it, and
  MuJoCo would add 14 friction constraint rows per step for it.

  Base: a differential drive (custom text `vkc_base_type` = "differential"). MuJoCo cannot roll wheels on the
  floor exactly and Pinocchio needs a joint model, so the base is three velocity-servoed planar joints in the
  world frame: base_x_joint, base_y_joint (slides along world x and y) and base_yaw_joint (hinge about z), as
  for the holonomic PR2. The non-holonomic constraint (no lateral velocity: -sin(yaw) xdot + cos(yaw) ydot = 0)
  is NOT enforced by the model; the controller enforces it by commanding only forward speed v and turn rate w,
  xdot = v cos(yaw), ydot = v sin(yaw), yawdot = w. The wheels bound that command:
    |v +- w b/2| <= r wmax   (r = vkc_base_wheel_radius, b = vkc_base_wheel_separation,
                              wmax = vkc_base_wheel_velocity_limit; custom numerics)
  with, from the URDF, r = 0.0985 m (the wheel spheres' radius, and base_link's height above the floor),
  b = 0.4044 m (wheel joints at y = +-0.2022 m) and wmax = 10.152 rad/s (1.0 m/s at the rim). The base
  actuators' ctrlrange is the box around that diamond, |xdot|, |ydot| <= r wmax and |yawdot| <= 2 r wmax / b:
  a box bound alone admits twice the wheel speed at its corners, so a controller must add the two wheel rows.

  Gravity: arm bodies from arm_{side}_2_link outwards have gravcomp="1" (TIAGo's arm controllers compensate
  gravity; velocity servos alone let the arms sag). arm_{side}_1_link has none: every joint above it (base x,
  y, yaw, arm joint 1) moves horizontally or turns about a vertical axis, so its compensation is exactly zero.
  Collisions: robot geoms have contype=0, conaffinity=0 (as pr2.xml); a scene lists the robot's contacts
  explicitly as <contact><pair>. The <exclude>s below name the link pairs two apart whose primitives overlap
  around their shared joint at every configuration; apart from those, no two robot geoms overlap at the home
  posture (tested with every geom made collidable).
  The nominal carrying posture is the custom numeric `vkc_home_arm_configuration`; the task numbers that go with it
  (grasp, table, admittance and controller weights) are in vkc_gym/robots/tiago_dual.py.
-->
"""


def build(home_arms: np.ndarray = HOME_ARM_CONFIGURATION) -> str:
    u = Urdf(urdf_path())
    wheel_joint = u.joints["wheel_left_joint"]
    wheel_y = float(_floats(wheel_joint.find("origin").get("xyz"))[1])
    wheel_r = float(u.links["wheel_left_link"].find("collision/geometry/sphere").get("radius"))
    wheel_wmax = float(wheel_joint.find("limit").get("velocity"))
    track = 2 * wheel_y
    v_max = wheel_r * wheel_wmax
    yaw_max = 2 * v_max / track

    arm_roots = tuple(f"arm_{s}_1_link" for s in SIDES)
    base_links = [n for n in u.subtree("base_footprint", stop=("torso_lift_link",)) if n != "base_footprint"]
    torso_links = u.subtree("torso_lift_link", stop=arm_roots)
    L: list[str] = []
    w = L.append

    w(HEADER + '<mujoco model="tiago_dual">')
    w('  <compiler angle="radian" autolimits="true"/>')
    w('  <option timestep="0.001" integrator="implicitfast"/>')
    w("")
    w("  <custom>")
    w(f'    <numeric name="torso_lift_height" data="{f(TORSO_LIFT_HEIGHT)}"/>')
    w("    <!-- What the whole-body controller needs to know about this robot (controller/kinematics.py,")
    w("         RobotDescription): its joints in controller order (base x, y, yaw, then each arm from shoulder to")
    w("         wrist), the base's drive, the base, torso and tool frames, and the nominal arm posture [rad], left")
    w("         arm then right arm (HOME_ARM_CONFIGURATION in scripts/build_tiago_dual_mjcf.py says how it was")
    w("         found). The vkc_base_wheel_* entries are the differential drive's wheels: radius [m], separation")
    w("         (track width) [m] and speed limit [rad/s], which bound the base command |v +- w b/2| <= r wmax. -->")
    w('    <text name="vkc_base_joints" data="base_x_joint base_y_joint base_yaw_joint"/>')
    w('    <text name="vkc_base_type" data="differential"/>')
    w('    <text name="vkc_base_frame" data="base_footprint"/>')
    w('    <text name="vkc_torso_frame" data="torso_lift_link"/>')
    for s in SIDES:
        joints = " ".join(f"arm_{s}_{k}_joint" for k in range(1, ARM_LINKS + 1))
        w(f'    <text name="vkc_{s}_arm_joints" data="{joints}"/>')
    for s in SIDES:
        w(f'    <text name="vkc_{s}_tool_frame" data="hand_{s}_tool_frame"/>')
    w(f'    <numeric name="vkc_home_arm_configuration" data="{fv(home_arms)}"/>')
    w(f'    <numeric name="vkc_base_wheel_radius" data="{f(wheel_r)}"/>')
    w(f'    <numeric name="vkc_base_wheel_separation" data="{f(track)}"/>')
    w(f'    <numeric name="vkc_base_wheel_velocity_limit" data="{f(wheel_wmax)}"/>')
    w("  </custom>")
    w("")
    w("  <default>")
    w('    <default class="tiago">')
    w('      <geom contype="0" conaffinity="0" condim="3" density="0" rgba="0.85 0.85 0.87 1"/>')
    w('      <site group="4" size="0.01"/>')
    w('      <default class="base_joint">')
    w('        <joint damping="0" armature="0"/>')
    w("      </default>")
    w('      <default class="arm_joint">')
    w(f'        <joint armature="{f(ARM_ARMATURE)}"/>')
    w("      </default>")
    w('      <default class="dark">')
    w('        <geom rgba="0.15 0.15 0.17 1"/>')
    w("      </default>")
    w('      <default class="light">')
    w('        <geom rgba="0.85 0.85 0.87 1"/>')
    w("      </default>")
    w("    </default>")
    w("  </default>")
    w("")
    w("  <worldbody>")
    tiny = '<inertial pos="0 0 0" mass="0.001" diaginertia="1e-6 1e-6 1e-6"/>'
    w('    <body name="base_x" childclass="tiago">')
    w('      <joint name="base_x_joint" class="base_joint" type="slide" axis="1 0 0"/>')
    w(f"      {tiny}")
    w('      <body name="base_y">')
    w('        <joint name="base_y_joint" class="base_joint" type="slide" axis="0 1 0"/>')
    w(f"        {tiny}")
    w('        <body name="base_footprint">')
    w('          <joint name="base_yaw_joint" class="base_joint" type="hinge" axis="0 0 1"/>')
    w(f"          {tiny}")
    w('          <site name="base_footprint_site"/>')
    X_base = u.relative("base_footprint", "base_link")
    w(f'          <body name="base_link"{pose_attrs(X_base)}>')
    w(f"            {inertial(u.composite('base_link', base_links))}")
    ind = " " * 12
    # base: the round PMB2 body (from its collision mesh), wheels and casters (URDF primitives), torso column
    vb = u.mesh_vertices("base_link")
    lo, hi = vb.min(axis=0), vb.max(axis=0)
    radius = 0.5 * max(hi[0] - lo[0], hi[1] - lo[1])
    w(
        f'{ind}<geom name="base_body" class="light" type="cylinder" '
        f'size="{fv(round_geom([radius, 0.5 * (hi[2] - lo[2])]))}" pos="0 0 {f(round_geom(0.5 * (hi[2] + lo[2])))}"/>'
    )
    for s in SIDES:
        X = u.relative("base_link", f"wheel_{s}_link")
        w(
            f'{ind}<geom name="wheel_{s}" class="dark" type="cylinder" size="{f(wheel_r)} 0.0225" '
            f'pos="{fv(round_geom(X.translation))}" zaxis="0 1 0"/>'
        )
    for c in ("front_left", "front_right", "back_left", "back_right"):
        link = f"caster_{c}_2_link"
        r = float(u.links[link].find("collision/geometry/sphere").get("radius"))
        X = u.relative("base_link", link)
        w(
            f'{ind}<geom name="caster_{c}" class="dark" type="sphere" size="{f(r)}" '
            f'pos="{fv(round_geom(X.translation))}"/>'
        )
    for link, tag in (("torso_fixed_link", "torso_fixed"), ("torso_fixed_column_link", "torso_column")):
        for k, col in enumerate(u.links[link].findall("collision")):
            X = u.relative("base_link", link) * _origin(col.find("origin"))
            size = 0.5 * _floats(col.find("geometry/box").get("size"))
            w(
                f'{ind}<geom name="{tag}_{k}" class="dark" type="box" size="{fv(size)}" '
                f'pos="{fv(round_geom(X.translation))}"/>'
            )
    w("          </body>")
    ind = " " * 10
    X_torso = u.relative("base_footprint", "torso_lift_link")
    w(f'{ind}<body name="torso_lift_link"{pose_attrs(X_torso)}>')
    ind = " " * 12
    w(f"{ind}{inertial(u.composite('torso_lift_link', torso_links))}")
    w(f'{ind}<site name="torso_lift_site"/>')
    # the torso shell: the shoulder housing above z = -0.22 m (the mesh's front neck plate left out) and the lift
    # column below it, each the box of its vertices
    vt = u.mesh_vertices("torso_lift_link")
    upper = vt[(vt[:, 2] >= -0.22) & ((vt[:, 0] <= 0.125) | (np.abs(vt[:, 1]) > 0.07))]
    w(box_fit(upper, "torso_shoulders", "light").join([ind, ""]))
    w(box_fit(vt[(vt[:, 2] < -0.22) & (vt[:, 0] <= 0.125)], "torso_lift_column", "light").join([ind, ""]))
    for h in ("head_1_link", "head_2_link"):
        w(box_fit(u.mesh_vertices(h, "torso_lift_link"), h.replace("_link", "_geom"), "light").join([ind, ""]))

    for s in SIDES:
        w("")
        w(f"{ind}<!-- ============================ {s} arm ============================ -->")
        depth = 0
        for k in range(1, ARM_LINKS + 1):
            link, jname = f"arm_{s}_{k}_link", f"arm_{s}_{k}_joint"
            j = u.joints[jname]
            d = " " * (12 + 2 * depth)
            grav = ' gravcomp="1"' if k > 1 else ""
            w(f'{d}<body name="{link}"{pose_attrs(_origin(j.find("origin")))}{grav}>')
            lim = j.find("limit")
            damping = j.find("dynamics").get("damping")
            w(
                f'{d}  <joint name="{jname}" class="arm_joint" axis="{fv(_floats(j.find("axis").get("xyz")))}" '
                f'range="{f(float(lim.get("lower")))} {f(float(lim.get("upper")))}" damping="{f(float(damping))}"/>'
            )
            w(f"{d}  {inertial(u.inertia(link))}")
            if u.links[link].find("visual/geometry/mesh") is not None:
                nxt = u.joints[f"arm_{s}_{k + 1}_joint" if k < ARM_LINKS else f"arm_{s}_tool_joint"]
                p1 = _floats(nxt.find("origin").get("xyz"))
                cls = "light" if k % 2 else "dark"
                w(f"{d}  " + capsule_fit(u.mesh_vertices(link), np.zeros(3), p1, f"arm_{s}_{k}_geom", cls))
            depth += 1
        # The fixed links after the last arm joint, each hanging directly from arm_{s}_7_link (see FLAT in the
        # header): tool flange, F/T sensor, and the hand with the sensor's tool side.
        d = " " * (12 + 2 * depth)
        last = f"arm_{s}_{ARM_LINKS}_link"
        for link in (f"arm_{s}_tool_link", f"wrist_{s}_ft_link"):
            w(f'{d}<body name="{link}"{pose_attrs(u.relative(last, link))} gravcomp="1">')
            w(f"{d}  {inertial(u.inertia(link))}")
            vis = u.links[link].find("visual")
            cyl = vis.find("geometry/cylinder")
            Xg = _origin(vis.find("origin"))
            w(
                f'{d}  <geom name="{link.replace("_link", "_geom")}" class="dark" type="cylinder" '
                f'size="{f(float(cyl.get("radius")))} {f(0.5 * float(cyl.get("length")))}" '
                f'pos="{fv(round_geom(Xg.translation, 6))}" zaxis="{fv(round_geom(Xg.rotation[:, 2], 12))}"/>'
            )
            w(f"{d}</body>")
        palm = f"hand_{s}_palm_link"
        hand_links = u.subtree(f"wrist_{s}_ft_tool_link")
        w(f'{d}<body name="{palm}"{pose_attrs(u.relative(last, palm))} gravcomp="1">')
        w(f"{d}  {inertial(u.composite(palm, hand_links))}")
        # the F/T sensor's frame (wrist_{s}_ft_link), on the hand side of the sensor
        w(f'{d}  <site name="wrist_{s}_ft_site"{pose_attrs(u.relative(palm, f"wrist_{s}_ft_link"))}/>')
        w(f"{d}  " + box_fit(u.mesh_vertices(palm), f"hand_{s}_geom", "dark"))
        grasp = u.relative(palm, f"hand_{s}_grasping_frame")
        w(f'{d}  <site name="hand_{s}_grasping_frame"{pose_attrs(grasp)}/>')
        tool = grasp * (RIGHT_TOOL_FROM_GRASP if s == "right" else pin.SE3.Identity())
        w(f'{d}  <site name="hand_{s}_tool_frame"{pose_attrs(tool)}/>')
        w(f"{d}</body>")
        for level in range(depth - 1, -1, -1):
            w(" " * (12 + 2 * level) + "</body>")
    w("          </body>")
    w("        </body>")
    w("      </body>")
    w("    </body>")
    w("  </worldbody>")
    w("")
    w("  <!-- Primitives of links two apart that overlap at every configuration (around the shared joint). -->")
    w("  <contact>")
    for s in SIDES:
        for a, b in (("1", "3"), ("5", "tool"), ("5", "ft")):
            body1 = f"arm_{s}_{a}_link"
            body2 = {"3": f"arm_{s}_3_link", "tool": f"arm_{s}_tool_link", "ft": f"wrist_{s}_ft_link"}[b]
            w(f'    <exclude body1="{body1}" body2="{body2}"/>')
    w("  </contact>")
    w("")
    w(
        f"  <!-- Velocity servos on all 17 joints. ctrlrange = velocity limit (m/s, rad/s): base from the wheels "
        f"(above);\n       arms the URDF's limits. forcerange = the URDF's effort limit. kv = {f(KV_PER_EFFORT)} x "
        f"effort (saturation at 0.05 rad/s error). -->"
    )
    w("  <actuator>")
    w(f'    <velocity name="base_x_vel" joint="base_x_joint" kv="20000" ctrlrange="{g(-v_max)} {g(v_max)}"/>')
    w(f'    <velocity name="base_y_vel" joint="base_y_joint" kv="20000" ctrlrange="{g(-v_max)} {g(v_max)}"/>')
    w(f'    <velocity name="base_yaw_vel" joint="base_yaw_joint" kv="5000" ctrlrange="{g(-yaw_max)} {g(yaw_max)}"/>')
    for s in SIDES:
        for k in range(1, ARM_LINKS + 1):
            jname = f"arm_{s}_{k}_joint"
            lim = u.joints[jname].find("limit")
            vel, eff = float(lim.get("velocity")), float(lim.get("effort"))
            w(
                f'    <velocity name="arm_{s}_{k}_vel" joint="{jname}" kv="{f(KV_PER_EFFORT * eff)}" '
                f'ctrlrange="{f(-vel)} {f(vel)}" forcerange="{f(-eff)} {f(eff)}"/>'
            )
    w("  </actuator>")
    w("")
    w("  <!-- Wrist force/torque sensors: the wrench the sensor exerts on the hand subtree, measured at and expressed")
    w("       in the URDF's sensor frame wrist_{side}_ft_link. -->")
    w("  <sensor>")
    for s in SIDES:
        w(f'    <force name="wrist_{s}_force" site="wrist_{s}_ft_site"/>')
        w(f'    <torque name="wrist_{s}_torque" site="wrist_{s}_ft_site"/>')
    w("  </sensor>")
    w("</mujoco>")
    return "\n".join(L) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="exit 1 if the committed file differs from a rebuild")
    args = p.parse_args(argv)
    text = build(HOME_ARM_CONFIGURATION)
    if args.check:
        same = OUT.is_file() and OUT.read_text() == text
        print("up to date" if same else f"{OUT} differs from a rebuild")
        return 0 if same else 1
    OUT.write_text(text)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
