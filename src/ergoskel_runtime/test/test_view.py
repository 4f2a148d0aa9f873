"""What the replay's bag gives a viewer: the URDF, /tf_static, and /tf at the view samples,
whose frames put L5/S1 and the hands where the dynamic model puts them, to 1 mm."""

import numpy as np
import pytest
from rosbags.rosbag2 import Reader
from scipy.spatial.transform import Rotation
from urdf_parser_py.urdf import URDF

from ergoskel_estimation.dynamics import posture_m
from ergoskel_runtime import topics as T
from ergoskel_runtime.bagio import read_topics
from ergoskel_runtime.graph import GraphParams
from ergoskel_runtime.replay import replay
from ergoskel_trials.synth import LiftSpec, write_trial
from ergoskel_view.skeleton import Skeleton

MM = 1e-3


def _frames(bag):
    """(the URDF text, static {child: (parent, 4x4)}, [(stamp, {child: (parent, 4x4)})])."""
    static, moving, urdf = {}, [], None
    with Reader(bag) as reader:
        for conn, _, raw in reader.messages():
            if conn.topic == T.ROBOT_DESCRIPTION_TOPIC:
                urdf = T.TYPESTORE.deserialize_cdr(raw, conn.msgtype).data
            elif conn.topic in (T.TF.name, T.TF_STATIC_TOPIC):
                msg = T.TYPESTORE.deserialize_cdr(raw, conn.msgtype)
                frames = {}
                for tf in msg.transforms:
                    m = np.eye(4)
                    r, t = tf.transform.rotation, tf.transform.translation
                    m[:3, :3] = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
                    m[:3, 3] = t.x, t.y, t.z
                    frames[tf.child_frame_id] = (tf.header.frame_id, m)
                stamp = msg.transforms[0].header.stamp
                if conn.topic == T.TF_STATIC_TOPIC:
                    static.update(frames)
                else:
                    moving.append((stamp.sec * 10**9 + stamp.nanosec, frames))
    return urdf, static, moving


def _in_world(frame, tree):
    m = np.eye(4)
    while frame != 'world':
        parent, step = tree[frame]
        m, frame = step @ m, parent
    return m


CASES = {
    'stoop, default wearer': (None, {}),
    'squat, small wearer, trunk on L5/S1': (
        LiftSpec(posture='squat', load_kg=15.0, lift_duration_s=1.6),
        {'body_mass_kg': 55.0, 'height_m': 1.58, 'trunk_base': 'l5s1',
         'pelvis_rotation_ratio': 0.4}),
}


@pytest.fixture(params=list(CASES), scope='module')
def viewed(request, tmp_path_factory, stoop_bag):
    spec, wearer = CASES[request.param]
    tmp = tmp_path_factory.mktemp('view')
    bag = stoop_bag
    if spec is not None:
        bag = tmp / 'trial'
        write_trial(bag, spec)
    params = GraphParams().updated('required_torque', wearer) if wearer else GraphParams()
    replay(bag, tmp / 'out', params)
    return bag, tmp / 'out' / 'bag', params


def test_tf_puts_l5s1_and_the_hands_where_the_model_does(viewed):
    bag, out, params = viewed
    urdf, static, moving = _frames(out)
    p = params.required_torque
    sk = Skeleton.of(p)
    joints = read_topics(bag, [T.JOINT_STATES])[T.JOINT_STATES.name]
    hd = read_topics(out, [T.HD])[T.HD.name]
    stamps = np.array([t for t, _ in moving])
    at_joint = np.searchsorted(joints['stamp_ns'], stamps)
    at_hd = np.searchsorted(hd['stamp_ns'], stamps)
    assert np.array_equal(joints['stamp_ns'][at_joint], stamps)
    assert np.array_equal(hd['stamp_ns'][at_hd], stamps)
    theta = joints['torso_flexion_rad'][at_joint]
    thigh = joints['hip_flexion_rad'][at_joint] - theta
    pose = posture_m(theta, thigh, hd['hd_m'][at_hd], p)
    assert np.ptp(theta) > 0.5 and np.ptp(hd['hd_m'][at_hd]) > 0.1  # the lift moves them
    for k, (_, frames) in enumerate(moving):
        tree = {**static, **frames}
        knee = sk.knee_height_m
        got = _in_world('l5s1', tree)[:3, 3]
        want = [pose['l5s1'][0][k], 0.0, knee + pose['l5s1'][1][k]]
        assert np.abs(got - want).max() < MM, k
        for side, y in (('right', -0.5), ('left', 0.5)):
            got = _in_world(f'{side}_hand', tree)[:3, 3]
            want = [pose['hand'][0][k], y * sk.shoulder_width_m, knee + pose['hand'][1][k]]
            assert np.abs(got - want).max() < MM, (k, side)
        # The contract's l5s1 frame stays level with the lab's axes: X right, Y forward.
        axes = _in_world('l5s1', tree)[:3, :3]
        assert np.abs(axes - [[0, 1, 0], [-1, 0, 0], [0, 0, 1]]).max() < 1e-9
        # The knee stands still, the shank upright, as the model has them.
        for side, y in (('right', -0.5), ('left', 0.5)):
            shank = _in_world(f'{side}_shank', tree)
            assert np.abs(shank[:3, 3] - [0, y * sk.hip_width_m, knee]).max() < 1e-9
            assert np.abs(shank[:3, :3] - np.eye(3)).max() < 1e-9
    robot = URDF.from_xml_string(urdf)
    assert {c for c, _ in static.items()} | {c for c in moving[0][1]} >= {
        j.child for j in robot.joints if j.type != 'floating'} - {'world'}


def test_tf_translations_are_the_urdf_joint_origins(viewed):
    """Each moving frame of a URDF joint sits where the URDF's joint puts it (a revolute
    joint's origin; a prismatic one's plus its travel along the axis)."""
    _, out, _ = viewed
    urdf, _, moving = _frames(out)
    robot = URDF.from_xml_string(urdf)
    for joint in robot.joints:
        if joint.type not in ('revolute', 'prismatic'):
            continue
        for _, frames in moving[::10]:
            parent, m = frames[joint.child]
            assert parent == joint.parent
            offset = m[:3, 3] - joint.origin.xyz
            if joint.type == 'revolute':
                assert np.abs(offset).max() < 1e-12, joint.name
                axis = Rotation.from_matrix(m[:3, :3]).as_rotvec()
                assert abs(np.cross(axis, joint.axis)).max() < 1e-9, joint.name
            else:
                travel = offset @ np.asarray(joint.axis)
                assert np.abs(offset - travel * np.asarray(joint.axis)).max() < 1e-12
                assert joint.limit.lower - 1e-12 <= travel <= joint.limit.upper


def test_the_markers_follow_the_estimates(viewed):
    _, out, params = viewed
    drawn = read_topics(out, [T.VIEW_MARKERS])[T.VIEW_MARKERS.name]
    est = read_topics(out, [T.LOAD, T.REQUIRED_TORQUE, T.INSOLE_COP])
    at = np.searchsorted(est[T.LOAD.name]['stamp_ns'], drawn['stamp_ns'])
    mass = est[T.LOAD.name]['load_kg'][at]
    side = np.cbrt(mass / params.view.load_density_kg_m3)
    held = mass >= 0.05
    assert held.any() and (~held).any()
    np.testing.assert_allclose(drawn['load.sx'][held], side[held], rtol=1e-12)
    assert np.all(drawn['load.a'][~held] == 0.0) and np.all(drawn['load.a'][held] == 1.0)
    tau = est[T.REQUIRED_TORQUE.name]['body_torque_nm'][at]
    np.testing.assert_allclose(drawn['required_torque.p1x'],
                               tau * params.view.torque_arrow_m_per_nm, rtol=1e-12)
    cop = est[T.INSOLE_COP.name]['cop_m'][at]
    seen = np.isfinite(cop)
    np.testing.assert_array_equal(drawn['cop.x'][seen], cop[seen])
    assert np.all(drawn['cop.a'][~seen] == 0.0)


def test_the_foxglove_layout_reads_what_the_bag_holds(viewed):
    """docs/foxglove/ergoskel.json is the generated layout, and every topic and message path
    it names is in a replay's bag (so the layout opens the bag as it is)."""
    import json
    from pathlib import Path

    from ergoskel_common import contract as C
    from ergoskel_runtime.codec import get_field
    from ergoskel_view import foxglove

    committed = Path(__file__).resolve().parents[3] / 'docs' / 'foxglove' / 'ergoskel.json'
    assert json.loads(committed.read_text()) == foxglove.layout(), \
        'regenerate with: python -m ergoskel_view.foxglove > docs/foxglove/ergoskel.json'
    _, out, _ = viewed
    first = {}
    with Reader(out) as reader:
        for conn, _, raw in reader.messages():
            first.setdefault(conn.topic, T.TYPESTORE.deserialize_cdr(raw, conn.msgtype))
    layer = foxglove.layout()['configById'][foxglove.THREE_D]
    assert layer['layers']['wearer']['topic'] in first
    assert set(layer['topics']) <= set(first) and C.TF in first and C.TF_STATIC in first
    for path in foxglove.plot_paths():
        topic, field = path[:path.index('.', 1)], path[path.index('.', 1) + 1:]
        assert topic in first, path
        assert isinstance(get_field(first[topic], field), float), path


def test_the_bag_passes_the_crc_checking_reader(viewed):
    """mcap's own reader, checking every CRC, reads every message of the bag, the view's
    among them, and each decodes as its schema says."""
    from collections import Counter

    from mcap.reader import make_reader

    _, out, _ = viewed
    (file,) = out.glob('*.mcap')
    with open(file, 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        seen = Counter()
        for schema, channel, message in reader.iter_messages():
            seen[channel.topic] += 1
            if channel.topic in (T.TF.name, T.VIEW_MARKERS.name, T.TF_STATIC_TOPIC,
                                 T.ROBOT_DESCRIPTION_TOPIC):
                T.TYPESTORE.deserialize_cdr(message.data, schema.name)
        count = reader.get_summary().statistics.message_count
    assert sum(seen.values()) == count
    assert seen[T.TF_STATIC_TOPIC] == seen[T.ROBOT_DESCRIPTION_TOPIC] == 1
    assert seen[T.TF.name] == seen[T.VIEW_MARKERS.name] > 100


def test_lift_strip_instants_are_the_lifts(stoop_bag, tmp_path):
    """The strip's key instants on the bundled stoop, against the lift's own truth: lift-off
    (as the device sees it: the load estimate leaving 'no load') after the hands first
    carry the box and within 0.2 s of it (0.14 s on this lift: the estimate confirms a
    grasp from the sole force), the peak moment within 0.15 s of the true L5/S1 moment's
    peak (the validation's target), the deepest bend the view sample of largest flexion."""
    from ergoskel_runtime.replay import replay_signals
    from ergoskel_runtime.report import key_instants

    _, sig, _ = replay_signals(stoop_bag, tmp_path / 'out')
    truth = read_topics(stoop_bag, [T.TRUTH_L5S1])[T.TRUTH_L5S1.name]
    mask = sig['view']['mask']
    t = sig['stamp_ns'][mask]
    at = dict(key_instants(sig))
    assert list(at) == ['start', 'deepest bend', 'lift-off', 'peak moment', 'upright']
    assert at['start'] == 0
    assert at['deepest bend'] == int(np.argmax(sig['torso_flexion_rad'][mask]))
    carried = truth['stamp_ns'][np.argmax(truth['hand_load_n'] > 1.0)]
    assert 0.0 <= (int(t[at['lift-off']]) - int(carried)) * 1e-9 < 0.2
    true_peak = truth['stamp_ns'][np.argmax(truth['l5s1_moment_nm'])]
    assert abs(int(t[at['peak moment']]) - int(true_peak)) * 1e-9 < 0.15
    assert at['peak moment'] < at['upright']
    assert sig['torso_flexion_rad'][mask][at['upright']] < np.radians(5.0)
    assert (tmp_path / 'out' / 'lift_strip.png').stat().st_size > 10_000
