"""The SROS2 policy against the contract, and a keystore's permissions against a process's
needs, without ROS."""

import xml.etree.ElementTree as ET

import pytest

from ergoskel_common import contract as C
from ergoskel_common import security as S


def grants(policy: str) -> dict:
    """enclave -> node -> (action, name) set, read back from the policy XML."""
    out = {}
    for e in ET.fromstring(policy).iter('enclave'):
        nodes = out.setdefault(e.get('path'), {})
        for profile in e.iter('profile'):
            got = nodes.setdefault(profile.get('node'), set())
            for block in profile:
                for action, value in block.attrib.items():
                    assert value == 'ALLOW'
                    got |= {(action, x.text) for x in block}
    return out


@pytest.fixture(scope='module')
def policy():
    return grants(S.policy_xml())


def graph_enclaves():
    return {S.enclave(p): names for layout in C.LAYOUTS for drive in C.DRIVES
            for p, names in C.layout(layout, drive).items()}


def test_every_process_of_every_layout_is_an_enclave_of_its_nodes(policy):
    assert set(policy) == set(graph_enclaves()) | {S.enclave(x) for x in
                                                   ('player', 'observer', 'operator')}
    for path, names in graph_enclaves().items():
        assert list(policy[path]) == list(names)
    assert set(policy['/ergoskel/graph']) == set(C.NODES) - {'drive'}  # composed: one enclave
    assert set(policy['/ergoskel/loop']) == {'pid', 'safety', 'motor'}
    # drive:=canopen: the drive node in the motor's place, in processes of their own names
    assert set(policy['/ergoskel/graph_canopen']) == set(C.NODES) - {'motor'}
    assert set(policy['/ergoskel/loop_canopen']) == {'pid', 'safety', 'drive'}
    assert list(policy['/ergoskel/drive']) == ['drive']


@pytest.mark.parametrize('node', list(C.NODES))
def test_each_node_is_granted_its_contract_and_nothing_else(policy, node):
    n = C.NODES[node]
    want = {('publish', t) for t in (*n.publishes, C.ROSOUT, C.PARAMETER_EVENTS)} \
        | {('subscribe', t) for t in (*n.subscribes, C.CLOCK)} \
        | {('reply', s) for s in (*n.serves, *C.NODE_SERVICES)} \
        | {('request', s) for s in n.calls}
    if n.managed:
        want |= {('publish', C.LIFECYCLE_EVENTS)} | {('reply', s) for s in C.LIFECYCLE_SERVICES}
    for path, names in graph_enclaves().items():
        if node in names:
            assert policy[path][node] == want, path
    # no pattern: each grant names one topic or service
    assert not any('*' in name for _, name in want)


def test_the_loop_is_managed_and_only_the_operator_changes_its_states(policy):
    assert C.MANAGED == ('pid', 'safety', 'motor', 'drive')
    for node in C.MANAGED:
        change = f'/{node}/change_state'
        assert holders(policy, 'request', change) == {'/ergoskel/operator'}
        # the launch file's own node, which brings the nodes up, is one of the operator's
        assert ('request', change) in policy['/ergoskel/operator'][S.LAUNCH_NODE]
        assert ('subscribe', f'/{node}/transition_event') in \
            policy['/ergoskel/operator'][S.LAUNCH_NODE]


def holders(policy, action, name):
    return {path for path, nodes in policy.items() for got in nodes.values()
            if (action, name) in got}


def test_only_the_supervisor_publishes_the_motor_command(policy):
    supervisor = {path for path, names in graph_enclaves().items() if 'safety' in names}
    assert supervisor == {'/ergoskel/graph', '/ergoskel/loop', '/ergoskel/safety',
                          '/ergoskel/graph_canopen', '/ergoskel/loop_canopen'}
    assert holders(policy, 'publish', C.SAFETY_COMMAND) == supervisor


def test_only_the_motor_obeys_it_and_the_pid_and_observer_read_it(policy):
    readers = {path for path, names in graph_enclaves().items()
               if {'motor', 'drive', 'pid'} & set(names)}
    assert '/ergoskel/drive' in readers
    assert holders(policy, 'subscribe', C.SAFETY_COMMAND) == readers | {'/ergoskel/observer'}
    assert '/ergoskel/estimation' not in readers and '/ergoskel/view' not in readers


def test_only_the_operator_stops_and_rearms(policy):
    assert holders(policy, 'publish', C.ESTOP) == {'/ergoskel/operator'}
    assert holders(policy, 'request', C.REARM_SERVICE) == {'/ergoskel/operator'}
    supervisor = {path for path, names in graph_enclaves().items() if 'safety' in names}
    assert holders(policy, 'reply', C.REARM_SERVICE) == supervisor


def test_the_player_publishes_inputs_and_the_observer_nothing_the_graph_reads(policy):
    # Every rclpy node publishes /parameter_events, so no enclave can be kept off it; the
    # view takes from it only that the wearer changed, and asks required_torque for the values.
    read = {t for n in C.NODES.values() for t in n.subscribes} - {C.PARAMETER_EVENTS}
    played = {name for _, got in policy['/ergoskel/player'].items() for a, name in got
              if a == 'publish'}
    assert played & read == {C.INSOLE_VOLTAGE, C.JOINT_STATES}
    for _, got in policy['/ergoskel/observer'].items():
        assert not {name for a, name in got if a == 'publish'} & read
        assert not {name for a, name in got if a == 'request'}


def test_a_layout_may_be_asked_for_alone():
    assert set(grants(S.policy_xml(['split']))) == {
        '/ergoskel/estimation', '/ergoskel/loop', '/ergoskel/loop_canopen', '/ergoskel/player',
        '/ergoskel/observer', '/ergoskel/operator'}
    with pytest.raises(ValueError, match='no layout'):
        S.policy_xml(['seven'])


# --- a keystore's permissions ---------------------------------------------------------------

def permissions(subject, allowed, denied=(), default='DENY'):
    """A DDS Security permissions document, as sros2 writes one: rules of DDS topic names."""
    def rule(tag, names):
        pub = ''.join(f'<topic>{t}</topic>' for a, t in names if a == 'publish')
        sub = ''.join(f'<topic>{t}</topic>' for a, t in names if a == 'subscribe')
        return (f'<{tag}><domains><id>0</id></domains><publish><topics>{pub}</topics>'
                f'</publish><subscribe><topics>{sub}</topics></subscribe></{tag}>')
    return (f'<dds><permissions><grant name="{subject}"><subject_name>CN={subject}'
            f'</subject_name>{rule("deny_rule", denied) if denied else ""}'
            f'{rule("allow_rule", allowed)}<default>{default}</default></grant>'
            f'</permissions></dds>')


def loop_profiles():
    return [S.graph_profile(n) for n in C.LOOP_NODES]


def loop_needs():
    return [(a, t) for p in loop_profiles() for a, t, _ in S.needs(p)]


def test_a_grant_of_everything_needed_refuses_nothing():
    assert S.refused(permissions('/ergoskel/loop', loop_needs()), '/ergoskel/loop',
                     loop_profiles()) == []


def test_a_missing_topic_is_named_in_ros_words():
    allowed = [n for n in loop_needs() if n != ('publish', 'rt/safety/motor_command')]
    assert S.refused(permissions('/ergoskel/loop', allowed), '/ergoskel/loop',
                     loop_profiles()) == ['publish /safety/motor_command']
    allowed = [n for n in loop_needs() if n[1] != 'rq/safety/rearmRequest']
    assert S.refused(permissions('/ergoskel/loop', allowed), '/ergoskel/loop',
                     loop_profiles()) == ['serve /safety/rearm']


def test_patterns_deny_rules_and_other_subjects():
    everything = [('publish', '*'), ('subscribe', '*')]
    assert S.refused(permissions('/ergoskel/loop', everything), '/ergoskel/loop',
                     loop_profiles()) == []
    # the first matching rule decides: a deny before the allow wins
    denied = [('subscribe', 'rt/safety/*')]
    assert S.refused(permissions('/ergoskel/loop', everything, denied), '/ergoskel/loop',
                     loop_profiles()) == ['subscribe to /safety/motor_command',
                                          'subscribe to /safety/estop']
    assert S.refused(permissions('/ergoskel/graph', everything), '/ergoskel/loop',
                     loop_profiles()) == ['any permission (no grant for CN=/ergoskel/loop)']


def test_check_keystore_reads_the_enclave_rcl_would(tmp_path, monkeypatch):
    class Safety:
        NODE_NAME = 'safety'
    folder = tmp_path / 'enclaves' / 'ergoskel' / 'loop'
    folder.mkdir(parents=True)
    allowed = [(a, t) for a, t, _ in S.needs(S.graph_profile('safety'))
               if t != 'rt/diagnostics']
    (folder / 'permissions.xml').write_text(permissions('/ergoskel/loop', allowed))
    monkeypatch.delenv('ROS_SECURITY_ENCLAVE_OVERRIDE', raising=False)
    monkeypatch.delenv('ROS_DOMAIN_ID', raising=False)  # 0, the permissions' domain
    monkeypatch.setenv('ROS_SECURITY_KEYSTORE', str(tmp_path))
    monkeypatch.delenv('ROS_SECURITY_ENABLE', raising=False)
    args = ['safety', '--ros-args', '--enclave', '/ergoskel/loop']
    assert S.check_keystore([Safety], args) is None                # security off
    monkeypatch.setenv('ROS_SECURITY_ENABLE', 'true')
    line = S.check_keystore([Safety], args)
    assert line.startswith('enclave /ergoskel/loop (ROS_SECURITY_KEYSTORE=')
    # both of /diagnostics refused: its publishing and (for a drive's faults) its reading
    assert 'may not publish /diagnostics (and 1 more):' in line and '\n' not in line
    assert 'has no permissions' in S.check_keystore([Safety], ['x', '--ros-args', '-e', '/nope'])
    monkeypatch.setenv('ROS_SECURITY_ENCLAVE_OVERRIDE', '/other')  # rcl: the override wins
    assert 'enclave /other ' in S.check_keystore([Safety], args)


def test_permissions_for_another_domain_are_named_as_such():
    # sros2 writes the ROS_DOMAIN_ID in effect at `init` into every grant
    text = permissions('/ergoskel/loop', loop_needs())
    assert S.refused(text, '/ergoskel/loop', loop_profiles(), domain=0) == []
    missing = S.refused(text, '/ergoskel/loop', loop_profiles(), domain=61)
    assert missing == ['join ROS_DOMAIN_ID 61 (its permissions are for 0; make the keystore '
                       'with this ROS_DOMAIN_ID set)']
    ranged = text.replace('<id>0</id>', '<id_range><min>60</min></id_range>')
    assert S.refused(ranged, '/ergoskel/loop', loop_profiles(), domain=61) == []
