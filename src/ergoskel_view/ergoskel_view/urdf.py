"""The URDF of the wearer and the device, written from the wearer's parameters.

Links and joints are :mod:`.skeleton`'s: the lengths and masses the dynamic
model uses (trunk, arms, thighs, L5/S1 on the pelvis), Winter's fractions for
the rest. Each segment is drawn as a cylinder along its length; its inertia is a
rod's, but for the trunk, whose radius of gyration is the model's. The device's
parts (hip unit, trunk and thigh cuffs) are fixed links without mass: their
mass is the device's, which the model leaves out.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from ergoskel_common import contract as C

from .skeleton import Skeleton, static_by_child

ROBOT_NAME = 'ergoskel_wearer'
SKIN = (0.85, 0.72, 0.62, 1.0)
DEVICE = (0.15, 0.35, 0.75, 1.0)
RADII_M = {'trunk': 0.12, 'arm': 0.035, 'thigh': 0.06, 'shank': 0.045}


def _num(x: float) -> str:
    return f'{x:.9g}'


def _vec(*xs: float) -> str:
    return ' '.join(_num(x) for x in xs)


def _origin(parent, xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> None:
    ET.SubElement(parent, 'origin', xyz=_vec(*xyz), rpy=_vec(*rpy))


def _material(parent, name: str, rgba) -> None:
    ET.SubElement(ET.SubElement(parent, 'material', name=name), 'color', rgba=_vec(*rgba))


def _cylinder(link, length: float, radius: float, centre_z: float, material: str) -> None:
    visual = ET.SubElement(link, 'visual')
    _origin(visual, (0.0, 0.0, centre_z))
    ET.SubElement(ET.SubElement(visual, 'geometry'), 'cylinder', radius=_num(radius),
                  length=_num(length))
    ET.SubElement(visual, 'material', name=material)


def _inertial(link, mass: float, com_z: float, i_xx: float, i_zz: float) -> None:
    inertial = ET.SubElement(link, 'inertial')
    _origin(inertial, (0.0, 0.0, com_z))
    ET.SubElement(inertial, 'mass', value=_num(mass))
    ET.SubElement(inertial, 'inertia', ixx=_num(i_xx), ixy='0', ixz='0', iyy=_num(i_xx),
                  iyz='0', izz=_num(i_zz))


def _segment(robot, name: str, mass: float, length: float, radius: float, down: bool,
             material: str = 'skin', com_fraction: float = 0.5, gyration_m: float | None = None
             ) -> ET.Element:
    """A link drawn as a cylinder from its frame along -z (``down``) or +z."""
    link = ET.SubElement(robot, 'link', name=name)
    sign = -1.0 if down else 1.0
    _cylinder(link, length, radius, sign * 0.5 * length, material)
    i_xx = mass * (gyration_m ** 2 if gyration_m is not None else length ** 2 / 12.0)
    _inertial(link, mass, sign * com_fraction * length, max(i_xx, 1e-9),
              max(0.5 * mass * radius ** 2, 1e-9))
    return link


def _joint(robot, name: str, kind: str, parent: str, child: str, xyz=(0.0, 0.0, 0.0),
           axis=None, limits=None, rpy=(0.0, 0.0, 0.0)) -> None:
    joint = ET.SubElement(robot, 'joint', name=name, type=kind)
    _origin(joint, xyz, rpy)
    ET.SubElement(joint, 'parent', link=parent)
    ET.SubElement(joint, 'child', link=child)
    if axis is not None:
        ET.SubElement(joint, 'axis', xyz=_vec(*axis))
    if limits is not None:
        ET.SubElement(joint, 'limit', lower=_num(limits[0]), upper=_num(limits[1]),
                      effort='1000', velocity='20')


def robot_description(sk: Skeleton) -> str:
    """The URDF (XML text) of the wearer ``sk`` with the device on."""
    p, m = sk.p, sk.masses_kg
    robot = ET.Element('robot', name=ROBOT_NAME)
    _material(robot, 'skin', SKIN)
    _material(robot, 'device', DEVICE)
    ET.SubElement(robot, 'link', name=C.WORLD_FRAME)
    pelvis = ET.SubElement(robot, 'link', name='pelvis')
    visual = ET.SubElement(pelvis, 'visual')
    _origin(visual, (0.5 * sk.l5s1_m[0], 0.0, 0.5 * sk.l5s1_m[1]))
    ET.SubElement(ET.SubElement(visual, 'geometry'), 'box',
                  size=_vec(0.16, sk.hip_width_m + 0.08, max(sk.l5s1_m[1], 0.05)))
    ET.SubElement(visual, 'material', name='skin')
    if m['pelvis'] > 0.0:
        _inertial(pelvis, m['pelvis'], 0.5 * sk.l5s1_m[1], 1e-3 * m['pelvis'],
                  1e-3 * m['pelvis'])
    _joint(robot, 'world_to_pelvis', 'floating', C.WORLD_FRAME, 'pelvis')

    trunk = _segment(robot, 'trunk', m['trunk'], sk.trunk_m, RADII_M['trunk'], down=False,
                     com_fraction=p.trunk_com_fraction,
                     gyration_m=p.trunk_gyration_fraction * sk.trunk_m)
    head = ET.SubElement(trunk, 'visual')
    _origin(head, (0.0, 0.0, sk.trunk_m + 0.5 * sk.head_m))
    ET.SubElement(ET.SubElement(head, 'geometry'), 'sphere', radius=_num(0.4 * sk.head_m))
    ET.SubElement(head, 'material', name='skin')
    _joint(robot, 'lumbar', 'revolute', 'pelvis', 'trunk', (sk.trunk_base_m[0], 0.0,
                                                            sk.trunk_base_m[1]),
           axis=(0, 1, 0), limits=(-0.5, 2.0))
    for side, sign in (('right', -1.0), ('left', 1.0)):
        _segment(robot, f'{side}_thigh', m[f'{side}_thigh'], sk.thigh_m, RADII_M['thigh'],
                 down=True)
        _joint(robot, f'{side}_hip', 'revolute', 'pelvis', f'{side}_thigh',
               (0.0, sign * 0.5 * sk.hip_width_m, 0.0), axis=(0, -1, 0), limits=(-0.6, 2.6))
        _segment(robot, f'{side}_shank', m[f'{side}_shank'], sk.shank_m, RADII_M['shank'],
                 down=True)
        _joint(robot, f'{side}_knee', 'revolute', f'{side}_thigh', f'{side}_shank',
               (0.0, 0.0, -sk.thigh_m), axis=(0, 1, 0), limits=(-0.2, 2.6))
        foot = ET.SubElement(robot, 'link', name=f'{side}_foot')
        visual = ET.SubElement(foot, 'visual')
        _origin(visual, ((0.5 - 0.25) * sk.foot_m, 0.0, -0.5 * sk.ankle_m))
        ET.SubElement(ET.SubElement(visual, 'geometry'), 'box',
                      size=_vec(sk.foot_m, 0.09, sk.ankle_m))
        ET.SubElement(visual, 'material', name='skin')
        _inertial(foot, m[f'{side}_foot'], -0.5 * sk.ankle_m, 1e-3, 1e-3)
        _joint(robot, f'{side}_ankle', 'fixed', f'{side}_shank', f'{side}_foot',
               (0.0, 0.0, -sk.shank_m))
        _segment(robot, f'{side}_arm', m[f'{side}_arm'], sk.arm_m, RADII_M['arm'], down=True,
                 com_fraction=p.arm_com_fraction)
        _joint(robot, f'{side}_shoulder', 'revolute', 'trunk', f'{side}_arm',
               (0.0, sign * 0.5 * sk.shoulder_width_m, sk.trunk_m), axis=(0, -1, 0),
               limits=(-1.0, 3.2))
        ET.SubElement(robot, 'link', name=f'{side}_hand')
        _joint(robot, f'{side}_reach', 'prismatic', f'{side}_arm', f'{side}_hand',
               (0.0, 0.0, -sk.arm_m), axis=(0, 0, -1), limits=(0.0, sk.arm_m))
    # The device: massless here (the model leaves its mass out), drawn in its colour.
    ET.SubElement(robot, 'link', name=C.INSOLE_FRAME)
    _joint(robot, 'right_insole_mount', 'fixed', 'right_foot', C.INSOLE_FRAME,
           sk_static(sk, C.INSOLE_FRAME)[0])
    unit = ET.SubElement(robot, 'link', name=C.HIP_FRAME)
    visual = ET.SubElement(unit, 'visual')
    _origin(visual, (0.0, 0.0, 0.0), (0.0, 0.5 * math.pi, 0.0))  # its axis along X, lateral
    ET.SubElement(ET.SubElement(visual, 'geometry'), 'cylinder', radius='0.05',
                  length=_num(0.06))
    ET.SubElement(visual, 'material', name='device')
    xyz, rpy = sk_static(sk, C.HIP_FRAME)
    _joint(robot, 'right_hip_unit', 'fixed', 'pelvis', C.HIP_FRAME, xyz, rpy=rpy)
    for name, parent, size in (('trunk_cuff', 'trunk', (0.04, 0.30, 0.25)),
                               ('right_thigh_cuff', 'right_thigh', (0.03, 0.12, 0.15))):
        cuff = ET.SubElement(robot, 'link', name=name)
        visual = ET.SubElement(cuff, 'visual')
        _origin(visual)
        ET.SubElement(ET.SubElement(visual, 'geometry'), 'box', size=_vec(*size))
        ET.SubElement(visual, 'material', name='device')
        xyz, rpy = sk_static(sk, name)
        _joint(robot, f'{name}_mount', 'fixed', parent, name, xyz, rpy=rpy)
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding='unicode') + '\n'


def sk_static(sk: Skeleton, child: str) -> tuple[tuple, tuple]:
    """(xyz, rpy) of the fixed frame ``child`` in its parent, from the static transforms
    (each turned about z only)."""
    xyz, (x, y, z, w) = static_by_child(sk)[child]
    return xyz, (0.0, 0.0, math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))
