"""Every node publishes, subscribes to, serves and calls what the contract says and nothing
else: the contract is what the SROS2 policy is generated from (ergoskel_common.security), so
a node that did more would be refused by its own keystore, and one that did less would hold
a permission it does not need."""

import pytest

rclpy = pytest.importorskip(
    'rclpy', reason='rclpy (ROS 2 Jazzy) is not installed here: these tests need the real rclpy')

from rclpy.lifecycle import LifecycleNode  # noqa: E402

from ergoskel_bringup.graph import CLASSES  # noqa: E402
from ergoskel_common import contract as C  # noqa: E402


def _absolute(name: str, node: str) -> str:
    """rclpy gives a node's own services without the leading slash ('pid/get_parameters')."""
    name = name.replace('~', '/' + node, 1) if name.startswith('~') else name
    return name if name.startswith('/') else '/' + name


@pytest.fixture(scope='module')
def nodes():
    # use_sim_time: the /clock subscription the policy grants is really made
    rclpy.init(args=['--ros-args', '-p', 'use_sim_time:=true'])
    made = {}
    try:
        for name in C.NODES:
            made[name] = CLASSES[name]()
        yield made
    finally:
        for node in made.values():
            node.destroy_node()
        rclpy.shutdown()


@pytest.mark.parametrize('name', list(C.NODES))
def test_node_does_what_the_contract_says(nodes, name):
    node, want = nodes[name], C.NODES[name]
    assert node.get_name() == name
    # /rosout is rcl's own publisher, not in rclpy's list; the policy grants it too
    assert sorted(p.topic_name for p in node.publishers) == \
        sorted({*want.publishes, C.PARAMETER_EVENTS})
    assert sorted(s.topic_name for s in node.subscriptions) == sorted({*want.subscribes, C.CLOCK})
    lifecycle = C.LIFECYCLE_SERVICES if want.managed else ()
    assert sorted(_absolute(s.srv_name, name) for s in node.services) == \
        sorted(_absolute(s, name) for s in (*want.serves, *C.NODE_SERVICES, *lifecycle))
    # rcl_lifecycle's own publisher is not in rclpy's list: the policy grants it (security.py)
    assert isinstance(node, LifecycleNode) == want.managed
    assert sorted(_absolute(c.srv_name, name) for c in node.clients) == sorted(want.calls)
