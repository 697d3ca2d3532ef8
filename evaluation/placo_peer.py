"""placo (Rhoban's C++ whole-body kinematics solver) as a peer of ``python -m controller.bench --peers``, in a process
of its own: ``evaluation.peers`` starts it with placo's interpreter and hands it the moving target block by block.

placo 0.10.2 pins ``pin==3.8.0`` (and its Boost, urdfdom and eigenpy), while the project's compiled core is built on
the ``pin`` the project installs (4.x): one environment cannot hold both, so placo lives in a virtual environment of
its own (``python3 -m venv .venv-placo && .venv-placo/bin/pip install placo==0.10.2``) and this file runs there. It
imports only the standard library, numpy and placo (never :mod:`controller`, whose Pinocchio is another version),
and is started by path (``<placo python> evaluation/placo_peer.py``), so the project's packages are not imported.

The robot is the same MJCF the other solvers load (``vkc_gym/assets/pr2.xml``, the one source of the robot), read by
placo's own MJCF loader (``placo.Flags.mjcf``), not a URDF: :func:`floating_base_mjcf` only wraps the robot in a
free-flyer body, because placo's kinematics solver takes the first 6 velocity coordinates for a floating base (its
joint and velocity limits apply to the coordinates after them, ``mask_fbase`` fixes them); the free-flyer is masked,
so placo drives exactly our 17 joints. Position and velocity limits are set from the values the parent read from the
MJCF with :class:`controller.kinematics.RobotKinematics` (placo's loader does not read the velocity actuators'
``ctrlrange``).

Tasks, as the other peers': a frame task per hand (target: the moving midpoint target composed with the hand's fixed
offset, computed by the parent), a relative frame task (right hand in the left hand's frame), a posture task
(placo's joints task towards the start configuration), a regularisation task, joint and velocity limits, the same
dt. Timed per tick: ``solver.solve(True)`` (solve and integrate) plus ``robot.update_kinematics()``; setting the
hands' targets is outside the timing, as for every solver of the bench.

Protocol (one JSON object per line): the parent writes the set-up
``{"mjcf", "joints", "q0", "q_lower", "q_upper", "v_max", "dt", "left", "right", "T_e1e2", "costs"}``, the worker
answers ``{"ready": true}``; then per block the parent writes ``{"targets": [[T_we1, T_we2], ...]}`` and the worker
answers ``{"times": [s, ...], "q": [[...], ...]}`` (the configuration after each tick, in the parent's joint order);
an empty line ends it. placo prints to the standard output as it loads a model, so the answers go to a duplicate of
the original standard output and file descriptor 1 is pointed at the standard error. A failure is printed to the
standard error and ends the process with exit code 1.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

#: the name of the free-flyer body and joint :func:`floating_base_mjcf` adds (placo's floating base, masked)
FLOATING_BASE = "placo_floating_base"


def floating_base_mjcf(text: str) -> str:
    """The MJCF ``text`` with every top-level body of its ``<worldbody>`` moved into one new body that has a
    ``<freejoint>`` named :data:`FLOATING_BASE`; everything else unchanged. At the free-flyer's identity pose the
    robot's frames are where the original puts them."""
    root = ET.fromstring(text)
    world = root.find("worldbody")
    if world is None:
        raise ValueError("the MJCF has no <worldbody>")
    bodies = [b for b in world if b.tag == "body"]
    if not bodies:
        raise ValueError("the MJCF's <worldbody> has no <body>")
    if any(j.tag == "freejoint" or j.get("type") == "free" for b in bodies for j in b.iter()):
        raise ValueError("the MJCF already has a free joint")
    base = ET.Element("body", {"name": FLOATING_BASE})
    ET.SubElement(base, "freejoint", {"name": FLOATING_BASE})
    for b in bodies:
        world.remove(b)
        base.append(b)
    world.append(base)
    return ET.tostring(root, encoding="unicode")


class PlacoPeer:
    """placo's kinematics solver on the robot of ``spec`` (the set-up message), at the start configuration."""

    def __init__(self, spec: dict):
        import numpy as np
        import placo

        self.np = np
        text = floating_base_mjcf(Path(spec["mjcf"]).read_text())
        with tempfile.TemporaryDirectory() as tmp:  # placo loads a file; the MJCF names no asset files
            path = Path(tmp) / "robot.xml"
            path.write_text(text)
            self.robot = robot = placo.RobotWrapper(str(path), placo.Flags.mjcf | placo.Flags.ignore_collisions)
        self.joints = list(spec["joints"])
        self.offsets = np.array([robot.get_joint_offset(n) for n in self.joints])
        for n, lo, hi, v in zip(self.joints, spec["q_lower"], spec["q_upper"], spec["v_max"], strict=True):
            robot.set_joint_limits(n, lo, hi)
            robot.set_velocity_limit(n, v)
        for n, value in zip(self.joints, spec["q0"], strict=True):
            robot.set_joint(n, value)
        robot.update_kinematics()
        costs = spec["costs"]
        self.solver = solver = placo.KinematicsSolver(robot)
        solver.mask_fbase(True)
        solver.enable_joint_limits(True)
        solver.enable_velocity_limits(True)
        solver.dt = spec["dt"]
        eye = np.eye(4)
        self.hand1 = solver.add_frame_task(spec["left"], eye)
        self.hand1.configure("left hand", "soft", costs["hand_position"], costs["hand_orientation"])
        self.hand2 = solver.add_frame_task(spec["right"], eye)
        self.hand2.configure("right hand", "soft", costs["hand_position"], costs["hand_orientation"])
        relative = solver.add_relative_frame_task(spec["left"], spec["right"], np.array(spec["T_e1e2"]))
        relative.configure("relative", "soft", costs["relative_position"], costs["relative_orientation"])
        posture = solver.add_joints_task()
        posture.set_joints(dict(zip(self.joints, spec["q0"], strict=True)))
        posture.configure("posture", "soft", costs["posture"])
        solver.add_regularization_task(costs["regularization"])

    def block(self, targets: list) -> tuple[list[float], list[list[float]]]:
        """Run one tick per ``[T_we1, T_we2]`` of ``targets``: the time of each and the configuration after it."""
        np, robot, solver = self.np, self.robot, self.solver
        times, qs = [], []
        for T1, T2 in targets:
            self.hand1.T_world_frame = np.array(T1)
            self.hand2.T_world_frame = np.array(T2)
            t0 = time.perf_counter()
            solver.solve(True)
            robot.update_kinematics()
            times.append(time.perf_counter() - t0)
            qs.append(robot.state.q[self.offsets].tolist())
        return times, qs


def main() -> int:
    out = os.fdopen(os.dup(1), "w")  # the answers; placo's own prints go to the standard error
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    try:
        peer = PlacoPeer(json.loads(sys.stdin.readline()))
        out.write(json.dumps({"ready": True}) + "\n")
        out.flush()
        for line in sys.stdin:
            if not line.strip():
                break
            times, qs = peer.block(json.loads(line)["targets"])
            out.write(json.dumps({"times": times, "q": qs}) + "\n")
            out.flush()
    except Exception as exc:  # any failure of placo or of the set-up: say what, exit 1
        print(f"evaluation/placo_peer.py: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
