import numpy as np
import pytest

from ergoskel_runtime import topics as T
from ergoskel_runtime.codec import FixedLayout, LayoutMismatch

ALL = T.INPUT_TOPICS + T.OUTPUT_TOPICS


@pytest.mark.parametrize('topic', ALL, ids=[t.name for t in ALL])
def test_encode_matches_rosbags_and_decodes_back(topic):
    paths = T.STAMP_FIELDS + tuple(topic.fields.values())
    layout = FixedLayout(T.TYPESTORE, topic.prototype(), paths)
    rng = np.random.default_rng(0)
    cols = {p: rng.normal(size=5) for p in topic.fields.values()}
    cols['header.stamp.sec'] = np.arange(5) + 1_767_225_600
    cols['header.stamp.nanosec'] = np.arange(5) * 1_000_000
    raws = [bytes(r) for r in layout.encode(cols)]
    for k, raw in enumerate(raws):
        msg = T.TYPESTORE.deserialize_cdr(raw, topic.msgtype)
        assert msg.header.frame_id == topic.frame
        assert msg.header.stamp.nanosec == k * 1_000_000
        assert T.TYPESTORE.serialize_cdr(msg, topic.msgtype).tobytes() == raw
    back = layout.decode(raws)
    for p, v in cols.items():
        np.testing.assert_array_equal(back[p], v)


def test_cloud_fields_land_where_pointcloud2_says():
    layout = FixedLayout(T.TYPESTORE, T.INSOLE_VOLTAGE.prototype(),
                         tuple(T.INSOLE_VOLTAGE.fields.values()))
    cols = {T.INSOLE_VOLTAGE.fields[f'voltage{i}']: np.array([0.5 + i]) for i in range(4)}
    msg = T.TYPESTORE.deserialize_cdr(bytes(layout.encode(cols)[0]), T.POINT_CLOUD2)
    names = [f.name for f in msg.fields]
    pts = np.frombuffer(msg.data.tobytes(), '<f8').reshape(msg.width, len(names))
    np.testing.assert_array_equal(pts[:, names.index('voltage')], [0.5, 1.5, 2.5, 3.5])


def test_other_layout_is_detected():
    layout = FixedLayout(T.TYPESTORE, T.HD.prototype(), T.STAMP_FIELDS)
    other = T.HD.prototype()
    other.header.frame_id = 'l5s2'  # same length, other bytes
    raw = T.TYPESTORE.serialize_cdr(other, T.POINT_STAMPED).tobytes()
    with pytest.raises(LayoutMismatch):
        layout.decode([raw])
    other.header.frame_id = 'pelvis'
    with pytest.raises(LayoutMismatch):
        layout.decode([T.TYPESTORE.serialize_cdr(other, T.POINT_STAMPED).tobytes()])


def test_middleware_word_padding_is_accepted():
    layout = FixedLayout(T.TYPESTORE, T.INSOLE_FORCES.prototype(), T.STAMP_FIELDS)
    raw = T.TYPESTORE.serialize_cdr(T.INSOLE_FORCES.prototype(), T.POINT_CLOUD2).tobytes()
    assert len(raw) % 4 != 0  # rosbags leaves it unpadded; rmw pads to a word
    padded = raw + b'\x00' * (4 - len(raw) % 4)
    assert layout.decode([padded, padded])['header.stamp.sec'].tolist() == [0, 0]
    with pytest.raises(LayoutMismatch):
        layout.decode([raw + b'\x01'])


def test_paths_into_sequences_of_messages_and_float32_fields():
    """A TFMessage's transforms and a MarkerArray's colours (float32) are fields too."""
    msg = T.TF.prototype()
    paths = [p for pair in T.TF.stamps for p in pair] + list(T.TF.fields.values())
    layout = FixedLayout(T.TYPESTORE, msg, paths)
    n = 3
    cols = {p: np.arange(n, dtype=float) + k for k, p in enumerate(T.TF.fields.values())}
    rows = layout.encode(cols)
    back = T.TYPESTORE.deserialize_cdr(rows[2].tobytes(), T.TF_MESSAGE)
    third = back.transforms[3].transform  # the fourth frame, its 7 numbers after 3 x 7
    assert third.translation.x == 2 + 21 and third.rotation.w == 2 + 27
    assert back.transforms[3].child_frame_id == T.TF.frames[3][1]

    marker_paths = [T.VIEW_MARKERS.fields['supervisor.r'], T.VIEW_MARKERS.fields['hd.p2z']]
    m = FixedLayout(T.TYPESTORE, T.VIEW_MARKERS.prototype(), marker_paths)
    assert [fmt for _, fmt in m.fields.values()] == ['f4', 'f8']
    rows = m.encode({marker_paths[0]: np.array([0.25]), marker_paths[1]: np.array([-0.5])})
    back = T.TYPESTORE.deserialize_cdr(rows[0].tobytes(), T.MARKER_ARRAY)
    assert back.markers[-1].color.r == 0.25 and back.markers[1].points[2].z == -0.5
    assert m.decode(rows)[marker_paths[0]].tolist() == [0.25]
