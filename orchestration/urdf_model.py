"""A small URDF kinematic tree for the capture bound's physical limits (orchestration.capture_bound): forward
kinematics, the whole-body CoM, a subtree's inertia about an axis, joint limits, and the shipped crouched
posture solved as the controller does (controller/node/src/posture.rs). Numbers come from the URDF only.

Frames: the base (``root_link``) is the identity; every pose is ``root_T_link`` (4 x 4, metres). Joints not
given in a configuration are at 0 (the controller's reduced model fixes the neck and wrists at 0)."""

from __future__ import annotations

import dataclasses
import functools
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

import numpy as np


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _axis_angle(axis: np.ndarray, q: float) -> np.ndarray:
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(q) * k + (1 - math.cos(q)) * k @ k


def _origin(el: ET.Element | None) -> np.ndarray:
    t = np.eye(4)
    if el is not None:
        t[:3, 3] = [float(v) for v in el.get("xyz", "0 0 0").split()]
        t[:3, :3] = _rpy(*[float(v) for v in el.get("rpy", "0 0 0").split()])
    return t


@dataclasses.dataclass(frozen=True)
class Joint:
    name: str
    kind: str               # revolute, continuous, prismatic, fixed
    parent: str
    child: str
    parent_T_joint: np.ndarray  # 4 x 4
    axis: np.ndarray        # unit axis in the joint frame
    lower: float            # [rad]
    upper: float            # [rad]
    effort: float           # [N m] as written in the URDF (may be a placeholder)
    velocity: float         # [rad/s] as written in the URDF (may be a placeholder)


@dataclasses.dataclass(frozen=True)
class Inertial:
    mass: float             # [kg]
    link_T_com: np.ndarray  # 4 x 4
    inertia: np.ndarray     # 3 x 3 about the link's CoM, in the inertial frame [kg m^2]


class Urdf:
    """The tree of `path`: :attr:`joints` by name, :attr:`inertials` by link, :attr:`root`."""

    def __init__(self, path: Path | str):
        self.path = Path(path)
        root = ET.parse(self.path).getroot()
        self.inertials: dict[str, Inertial] = {}
        links = []
        for link in root.findall("link"):
            name = link.get("name", "")
            links.append(name)
            inert = link.find("inertial")
            if inert is None or inert.find("mass") is None:
                continue
            i = inert.find("inertia")
            a = {k: float(i.get(k, 0.0)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")} if i is not None else {}
            mat = np.array([[a.get("ixx", 0), a.get("ixy", 0), a.get("ixz", 0)],
                            [a.get("ixy", 0), a.get("iyy", 0), a.get("iyz", 0)],
                            [a.get("ixz", 0), a.get("iyz", 0), a.get("izz", 0)]])
            self.inertials[name] = Inertial(float(inert.find("mass").get("value")), _origin(inert.find("origin")), mat)
        self.joints: dict[str, Joint] = {}
        self.children: dict[str, list[Joint]] = {}
        child_links = set()
        for j in root.findall("joint"):
            lim = j.find("limit")
            ax = j.find("axis")
            axis = np.array([float(v) for v in (ax.get("xyz") if ax is not None else "1 0 0").split()])
            n = float(np.linalg.norm(axis))
            jt = Joint(j.get("name", ""), j.get("type", "fixed"), j.find("parent").get("link"),
                       j.find("child").get("link"), _origin(j.find("origin")), axis / n if n > 0 else np.array([1.0, 0.0, 0.0]),
                       float(lim.get("lower", "nan")) if lim is not None else math.nan,
                       float(lim.get("upper", "nan")) if lim is not None else math.nan,
                       float(lim.get("effort", "nan")) if lim is not None else math.nan,
                       float(lim.get("velocity", "nan")) if lim is not None else math.nan)
            self.joints[jt.name] = jt
            self.children.setdefault(jt.parent, []).append(jt)
            child_links.add(jt.child)
        roots = [n for n in links if n not in child_links]
        if len(roots) != 1:
            raise ValueError(f"{self.path}: expected one root link, found {roots}")
        self.root = roots[0]

    @property
    def total_mass(self) -> float:
        return sum(i.mass for i in self.inertials.values())

    def poses(self, q: Mapping[str, float] | None = None) -> dict[str, np.ndarray]:
        """root_T_link of every link for joint positions `q` [rad] (others 0)."""
        q = q or {}
        out = {self.root: np.eye(4)}
        stack = [self.root]
        while stack:
            parent = stack.pop()
            for j in self.children.get(parent, []):
                t = out[parent] @ j.parent_T_joint
                v = q.get(j.name, 0.0)
                if j.kind in ("revolute", "continuous") and v:
                    m = np.eye(4)
                    m[:3, :3] = _axis_angle(j.axis, v)
                    t = t @ m
                elif j.kind == "prismatic" and v:
                    m = np.eye(4)
                    m[:3, 3] = j.axis * v
                    t = t @ m
                out[j.child] = t
                stack.append(j.child)
        return out

    def subtree(self, link: str) -> list[str]:
        """`link` and every link below it."""
        out, stack = [], [link]
        while stack:
            n = stack.pop()
            out.append(n)
            stack.extend(j.child for j in self.children.get(n, []))
        return out

    def com(self, poses: Mapping[str, np.ndarray], links: list[str] | None = None) -> tuple[float, np.ndarray]:
        """(mass [kg], root-frame CoM [m]) of `links` (default: all)."""
        names = self.inertials if links is None else [n for n in links if n in self.inertials]
        m = sum(self.inertials[n].mass for n in names)
        c = sum(self.inertials[n].mass * (poses[n] @ self.inertials[n].link_T_com)[:3, 3] for n in names)
        return m, np.asarray(c) / m

    def inertia_about_axis(self, poses: Mapping[str, np.ndarray], links: list[str], point: np.ndarray,
                           axis: np.ndarray) -> float:
        """[kg m^2] the moment of inertia of `links` about the line through `point` along unit `axis` (root
        frame): each link's rotational inertia plus m d^2 (parallel axis)."""
        a = np.asarray(axis, float) / np.linalg.norm(axis)
        total = 0.0
        for n in links:
            if n not in self.inertials:
                continue
            i = self.inertials[n]
            t = poses[n] @ i.link_T_com
            r = t[:3, :3]
            total += float(a @ (r @ i.inertia @ r.T) @ a)
            d = t[:3, 3] - point
            total += i.mass * float(d @ d - (d @ a) ** 2)
        return total

    def joint_frame(self, poses: Mapping[str, np.ndarray], name: str) -> tuple[np.ndarray, np.ndarray]:
        """(root-frame position [m], unit axis) of joint `name` (its child link's frame at the joint)."""
        j = self.joints[name]
        t = poses[j.child]
        return t[:3, 3].copy(), t[:3, :3] @ j.axis


@functools.lru_cache(maxsize=4)
def load(path: str) -> Urdf:
    return Urdf(path)


def crouched_posture(u: Urdf, com_height: float, com_x_in_sole: float, sole_to_contact: float,
                     arms: Mapping[str, float]) -> dict[str, float]:
    """The controller's crouched posture (controller/node/src/posture.rs): both legs' [hip_pitch, knee,
    ankle_pitch] such that the left sole is level with the pelvis, the CoM `com_x_in_sole` ahead of the sole
    frame and `com_height` above the contact plane (`sole_to_contact` below the sole frame); the rest 0 but
    `arms` (both sides, e.g. {"shoulder_roll": 0.25}). Gauss-Newton with central differences, as there."""
    r0 = _axis_angle(np.array([0.0, 0.0, 1.0]), math.pi)
    base = {f"{s}_{k}": v for s in "lr" for k, v in arms.items()}

    def config(x: np.ndarray) -> dict[str, float]:
        q = dict(base)
        for s in "lr":
            q[f"{s}_hip_pitch"], q[f"{s}_knee"], q[f"{s}_ankle_pitch"] = (float(v) for v in x)
        return q

    def residual(x: np.ndarray) -> np.ndarray:
        p = u.poses(config(x))
        t = p["l_sole"]
        _, c = u.com(p)
        c_sole = t[:3, :3].T @ (c - t[:3, 3])
        e = r0.T @ t[:3, :3]
        ang = math.acos(max(-1.0, min(1.0, (np.trace(e) - 1) / 2)))
        vec = np.array([e[2, 1] - e[1, 2], e[0, 2] - e[2, 0], e[1, 0] - e[0, 1]])
        ey = 0.0 if ang < 1e-12 else ang / (2 * math.sin(ang)) * vec[1]
        return np.array([ey, c_sole[0] - com_x_in_sole, c_sole[2] + sole_to_contact - com_height])

    x = np.array([0.4, -0.8, -0.4])
    for _ in range(30):
        r = residual(x)
        if np.linalg.norm(r) < 1e-9:
            return config(x)
        h = 1e-6
        jac = np.column_stack([(residual(x + h * e) - residual(x - h * e)) / (2 * h) for e in np.eye(3)])
        x = x + np.clip(np.linalg.solve(jac, -r), -0.2, 0.2)
    raise ValueError(f"crouched posture for com_height {com_height} m did not converge")
