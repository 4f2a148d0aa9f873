"""graph: every stage of the ergoskel graph in one process, on one StreamExecutor.

    ros2 run ergoskel_bringup graph --ros-args --params-file ergoskel.yaml
    ros2 launch ergoskel_bringup ergoskel.launch.py     # what it launches by default

Each stage is still its own node, with the names, parameters, topics and QoS
that ``ros2 run`` gives it alone; only the process is shared, and the topics
one stage publishes to another are handed over in-process instead of through
DDS subscriptions (``StreamExecutor.compose``). That spares each sample 14 DDS deliveries
between the stages, which cost a receiving process 100-180 us of CPU each
between processes and 10-25 us within one (bench/live_graph_bench.py); the
price is that a crash of one stage stops them all.
"""

from ergoskel_common.ros_spin import spin
from ergoskel_control.pid_node import PidNode
from ergoskel_control.safety_node import SafetyNode
from ergoskel_estimation.hd_node import HdNode
from ergoskel_estimation.required_torque_node import RequiredTorqueNode
from ergoskel_motor_sim.motor_node import MotorNode
from ergoskel_sensing.cop_node import CopNode
from ergoskel_sensing.insole_node import InsoleNode

STAGES = (InsoleNode, CopNode, HdNode, RequiredTorqueNode, PidNode, SafetyNode, MotorNode)


def main(args=None):
    spin(*STAGES, args=args)
