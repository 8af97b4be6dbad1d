"""The identified inertias of a URDF arm, written back as a URDF that :class:`~nlhinf.UrdfArm` reads.

The parameters written are the physically consistent fit of :mod:`.inertia` (every body a
real one: positive mass, rotational inertia positive and within the triangle inequality).

Pinocchio's body of joint j is the joint's child link with every link fixed or locked to it
merged in, expressed in the child link's frame; the URDF written puts that body's inertia on
the child link and removes the ``<inertial>`` of the merged links (so the same joints, with the
same locked joints, read back the identified arm).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np


def body_of(theta10):
    """(mass, centre of mass, inertia at the centre of mass) of 10 parameters in Pinocchio's order."""
    m, mc = theta10[0], theta10[1:4]
    ixx, ixy, iyy, ixz, iyz, izz = theta10[4:]
    inertia_origin = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    c = mc / m if m > 0 else np.zeros(3)
    skew = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
    return m, c, inertia_origin + m * skew @ skew  # I_c = I_o − m S(c)ᵀS(c), S(c)² = −S(c)ᵀS(c)


def identified_urdf(result) -> str:
    """The arm's URDF with each body's inertia replaced by the identified one."""
    arm = result.arm
    theta = result.consistent.theta
    tree = ET.parse(arm.path)
    root = tree.getroot()
    links = {link.get("name"): link for link in root.findall("link")}
    children: dict = {}
    joint_child = {}
    for joint in root.findall("joint"):
        parent_tag, child_tag = joint.find("parent"), joint.find("child")
        if parent_tag is None or child_tag is None:  # Pinocchio read the file, so this is not expected
            raise ValueError(f"{arm.path}: joint {joint.get('name')!r} has no parent or child link")
        parent, child = parent_tag.get("link"), child_tag.get("link")
        children.setdefault(parent, []).append((joint.get("name"), joint.get("type"), child))
        joint_child[joint.get("name")] = child
    arm_joints = set(arm.joint_names)

    def merged(link):  # the links fixed or locked to this one (not through an arm joint)
        out = []
        for name, _, child in children.get(link, []):
            if name not in arm_joints:
                out.append(child)
                out.extend(merged(child))
        return out

    for j, joint in enumerate(arm.joint_names):
        child = joint_child[joint]
        m, c, inertia = body_of(theta[10 * j : 10 * j + 10])
        link = links[child]
        for old in link.findall("inertial"):
            link.remove(old)
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz=" ".join(f"{x:.12g}" for x in c), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=f"{m:.12g}")
        ET.SubElement(
            inertial,
            "inertia",
            ixx=f"{inertia[0, 0]:.12g}",
            ixy=f"{inertia[0, 1]:.12g}",
            ixz=f"{inertia[0, 2]:.12g}",
            iyy=f"{inertia[1, 1]:.12g}",
            iyz=f"{inertia[1, 2]:.12g}",
            izz=f"{inertia[2, 2]:.12g}",
        )
        for name in merged(child):
            for old in links[name].findall("inertial"):
                links[name].remove(old)
    root.insert(
        0, ET.Comment(" inertias identified by nlhinf identify: each arm joint's child link holds its whole body ")
    )
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"
