"""graph: every stage of the ergoskel graph in one process, on one StreamExecutor.

    ros2 run ergoskel_bringup graph --ros-args --params-file ergoskel.yaml
    ros2 launch ergoskel_bringup ergoskel.launch.py composed:=true

Each stage is still its own node, with the names, parameters, topics and QoS
that ``ros2 run`` gives it alone; only the process is shared. That spares the
samples the hops between processes, which cost a receiving process about
100 us of CPU a message on a 2-core machine (bench/live_graph_bench.py); the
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
