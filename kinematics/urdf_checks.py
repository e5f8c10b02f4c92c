"""Checks of a URDF before and after Pinocchio reads it: well-formed XML, physical masses and inertias,
and the structure of a biped (two chains of six revolute joints from the root link)."""

from __future__ import annotations

import math
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from steadystep.core.c_stderr import capture_c_stderr
from steadystep.core.errors import MalformedURDF, RobotFileNotFound


def parse_xml(path: Path) -> ET.Element:
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise MalformedURDF(f"{path}: not well-formed XML: {exc}") from exc
    except OSError as exc:
        raise RobotFileNotFound(f"cannot read URDF file {path}: {exc.strerror or exc}") from exc
    if root.tag != "robot":
        raise MalformedURDF(f"{path}: root element is <{root.tag}>, a URDF's is <robot>")
    return root


def _float_attr(el: ET.Element, key: str, where: str, path: Path, default: float | None = None) -> float:
    raw = el.get(key)
    if raw is None:
        if default is None:
            raise MalformedURDF(f"{path}: {where}: missing attribute {key!r}")
        return default
    try:
        value = float(raw)
    except ValueError:
        raise MalformedURDF(f"{path}: {where}: {key}={raw!r} is not a number") from None
    if not math.isfinite(value):
        raise MalformedURDF(f"{path}: {where}: {key}={raw!r} is not finite")
    return value


def check_link_inertias(root: ET.Element, path: Path, strict: bool = True) -> dict[str, float]:
    """Mass (kg) of every ``<link>``, after checking each link's inertial parameters.

    Every link must have a positive mass and a rotational inertia (about its CoM) that is positive
    definite with principal moments obeying the triangle inequality ``I1 + I2 >= I3``, which any real
    mass distribution satisfies. With ``strict=False`` a link may also be a pure frame (no
    ``<inertial>``, or zero mass and zero inertia) or a point mass (positive mass, zero inertia).
    Raises MalformedURDF naming the link and the values.
    """
    masses: dict[str, float] = {}
    for link in root.findall("link"):
        name = link.get("name", "?")
        where = f"link {name!r}"
        inertial = link.find("inertial")
        if inertial is None:
            if strict:
                raise MalformedURDF(
                    f"{path}: {where} has no <inertial> (PyBullet would give it 1 kg); give it a small "
                    "positive mass and inertia"
                )
            masses[name] = 0.0
            continue
        mass_el = inertial.find("mass")
        inertia_el = inertial.find("inertia")
        if mass_el is None or inertia_el is None:
            raise MalformedURDF(f"{path}: {where}: <inertial> needs both <mass> and <inertia>")
        mass = _float_attr(mass_el, "value", where, path)
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        i = {k: _float_attr(inertia_el, k, where, path, 0.0 if k[1] != k[2] else None) for k in keys}
        inertia = np.array(
            [
                [i["ixx"], i["ixy"], i["ixz"]],
                [i["ixy"], i["iyy"], i["iyz"]],
                [i["ixz"], i["iyz"], i["izz"]],
            ]
        )
        values = ", ".join(f"{k}={i[k]:g}" for k in keys)
        eig = np.linalg.eigvalsh(inertia)
        scale = max(float(np.abs(eig).max()), 1e-300)
        if mass < 0 or (strict and mass == 0):
            raise MalformedURDF(f"{path}: {where}: mass {mass:g} kg must be positive")
        if mass == 0 and not np.all(inertia == 0):
            raise MalformedURDF(f"{path}: {where}: zero mass but non-zero inertia ({values})")
        if strict and eig[0] <= 1e-12 * scale:
            raise MalformedURDF(
                f"{path}: {where}: inertia ({values}) is not positive definite "
                f"(principal moments {', '.join(f'{e:.6g}' for e in eig)} kg m^2)"
            )
        if eig[0] < -1e-9 * scale:
            raise MalformedURDF(
                f"{path}: {where}: inertia ({values}) has a negative principal moment "
                f"({', '.join(f'{e:.6g}' for e in eig)} kg m^2)"
            )
        if eig[0] + eig[1] < eig[2] - 1e-6 * scale:
            raise MalformedURDF(
                f"{path}: {where}: inertia ({values}) violates the triangle inequality: principal "
                f"moments {eig[0]:.6g} + {eig[1]:.6g} < {eig[2]:.6g} kg m^2"
            )
        masses[name] = mass
    return masses


def one_line(text: str) -> str:
    return " ".join(text.split())


def build_model(path: Path) -> pin.Model:
    printed: list[str] = []
    try:
        with capture_c_stderr(printed):
            model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    except Exception as exc:  # pinocchio raises ValueError/RuntimeError/boost errors alike
        errors = [line for line in "".join(printed).splitlines() if line.strip().startswith("Error:")]
        detail = one_line(errors[0].strip()[len("Error:") :]) if errors else one_line(str(exc))
        raise MalformedURDF(f"{path}: not a valid URDF model: {detail or type(exc).__name__}") from exc
    if "".join(printed).strip():
        sys.stderr.write("".join(printed))
    return model


_REVOLUTE = re.compile(r"JointModel(R[XYZ]|RUB[XYZ]|RevoluteUnaligned|RevoluteUnboundedUnaligned)$")


def is_revolute(joint: pin.JointModel) -> bool:
    """Whether a Pinocchio joint is a single revolute (bounded or continuous) degree of freedom."""
    return bool(_REVOLUTE.match(joint.shortname()))


def leg_chains(model: pin.Model) -> list[list[int]]:
    """Joint-id chains that look like legs: starting at a child of the root (free-flyer) joint, each
    joint having exactly one child joint, ending at a leaf, made of exactly six revolute joints."""
    children: list[list[int]] = [[] for _ in range(model.njoints)]
    for j in range(2, model.njoints):
        children[model.parents[j]].append(j)
    chains = []
    for start in children[1]:
        chain = [start]
        while len(children[chain[-1]]) == 1:
            chain.append(children[chain[-1]][0])
        if not children[chain[-1]] and len(chain) == 6 and all(is_revolute(model.joints[j]) for j in chain):
            chains.append(chain)
    return chains
