"""The URDF, read by ROS's own parser (urdfdom_py): one connected tree, the model's numbers."""

import math

import pytest
from urdf_parser_py.urdf import URDF

from ergoskel_estimation.required_torque import TorqueParams
from ergoskel_common.params import build
from ergoskel_view.skeleton import Skeleton, static_by_child
from ergoskel_view.urdf import robot_description

WEARERS = {
    'default (Winter HAT on the hip)': TorqueParams(),
    'small, trunk on L5/S1': build(TorqueParams, {
        'body_mass_kg': 52.0, 'height_m': 1.55, 'trunk_base': 'l5s1',
        'trunk_mass_fraction': 0.50, 'hip_shoulder_fraction': 0.24}),
}


@pytest.fixture(params=list(WEARERS), scope='module')
def wearer(request):
    p = WEARERS[request.param]
    return p, URDF.from_xml_string(robot_description(Skeleton.of(p)))


def _origin(robot, joint):
    return robot.joint_map[joint].origin.xyz


def test_one_tree_from_world(wearer):
    _, robot = wearer
    assert robot.get_root() == 'world'
    children = {j.child for j in robot.joints}
    assert len(children) == len(robot.joints) == len(robot.links) - 1  # a tree
    reached, todo = set(), ['world']
    while todo:
        link = todo.pop()
        reached.add(link)
        todo += [child for _, child in robot.child_map.get(link, [])]
    assert reached == set(robot.link_map)  # every link hangs from world


def test_masses_are_the_wearers(wearer):
    p, robot = wearer
    mass = {name: link.inertial.mass for name, link in robot.link_map.items() if link.inertial}
    assert mass['trunk'] == pytest.approx(p.trunk_mass_fraction * p.body_mass_kg, rel=1e-8)
    for side in ('right', 'left'):
        assert mass[f'{side}_arm'] == pytest.approx(p.arm_mass_fraction * p.body_mass_kg,
                                                    rel=1e-8)
    assert sum(mass.values()) == pytest.approx(p.body_mass_kg, rel=1e-8)
    gyration = math.sqrt(robot.link_map['trunk'].inertial.inertia.ixx / mass['trunk'])
    assert gyration == pytest.approx(p.trunk_gyration_fraction * p.hip_shoulder_fraction
                                     * p.height_m, rel=1e-8)


def test_lengths_are_the_models(wearer):
    p, robot = wearer
    h = p.height_m
    assert _origin(robot, 'right_knee') == pytest.approx([0, 0, -p.thigh_length_fraction * h])
    shoulder = _origin(robot, 'right_shoulder')
    assert shoulder[2] == pytest.approx(p.hip_shoulder_fraction * h)
    assert _origin(robot, 'right_reach') == pytest.approx([0, 0, -p.arm_length_fraction * h])
    base = _origin(robot, 'lumbar')
    if p.trunk_base == 'l5s1':
        assert base == pytest.approx([p.l5s1_ahead_of_hip_fraction * h, 0,
                                      p.l5s1_above_hip_fraction * h])
    else:
        assert base == pytest.approx([0, 0, 0])
    kinds = {j.name: j.type for j in robot.joints}
    assert kinds['world_to_pelvis'] == 'floating' and kinds['right_reach'] == 'prismatic'
    assert {kinds[f'{s}_{j}'] for s in ('right', 'left')
            for j in ('hip', 'knee', 'shoulder')} == {'revolute'}


def test_fixed_joints_are_the_static_frames(wearer):
    """/tf_static carries each fixed joint of the URDF, where the URDF puts it."""
    p, robot = wearer
    static = static_by_child(Skeleton.of(p))
    for joint in robot.joints:
        if joint.type == 'fixed':
            xyz, _ = static[joint.child]
            assert joint.origin.xyz == pytest.approx(list(xyz), abs=1e-9), joint.name
