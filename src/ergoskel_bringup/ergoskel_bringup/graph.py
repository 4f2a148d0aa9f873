"""graph, loop, estimation: stages of the ergoskel graph sharing a process.

    ros2 run ergoskel_bringup graph --ros-args --params-file ergoskel.yaml       # all eight
    ros2 run ergoskel_bringup loop --ros-args --params-file ergoskel.yaml        # supervisor, PID, motor
    ros2 run ergoskel_bringup estimation --ros-args --params-file ergoskel.yaml  # insole to torque, view
    ros2 run ergoskel_bringup graph_canopen ...  # loop_canopen: the CiA 402 drive node for the motor

Each stage is still its own node, with the names, parameters, topics and QoS
that ``ros2 run`` gives it alone; only the process is shared, and the streams
one stage publishes to another in it are handed over in-process instead of
through DDS (``ros_executor.LocalDelivery``). ``graph`` is the launch file's
``layout:=composed``: the fewest DDS hops, but a crash of one stage stops
them all. ``loop`` and ``estimation`` are ``layout:=split``: the safety
supervisor, the PID and the motor (on a device, the drive interface) in a
process of their own, so that a crash or stall of the estimation stages
leaves the supervisor running, and its watchdog then ramps the motor to zero.
``graph_canopen`` and ``loop_canopen`` are the same with ``drive:=canopen``.

The supervisor, the PID and the motor or drive are managed nodes: they start
unconfigured, commanding no current, until the launch file (or
``ros2 lifecycle set``) brings them to active (docs/ros2.md, "Lifecycle").
"""

from ergoskel_common import contract as C
from ergoskel_common.ros_spin import spin
from ergoskel_control.pid_node import PidNode
from ergoskel_control.safety_node import SafetyNode
from ergoskel_drive.drive_node import DriveNode
from ergoskel_estimation.hd_node import HdNode
from ergoskel_estimation.required_torque_node import RequiredTorqueNode
from ergoskel_motor_sim.motor_node import MotorNode
from ergoskel_sensing.cop_node import CopNode
from ergoskel_sensing.insole_node import InsoleNode
from ergoskel_view.view_node import ViewNode

CLASSES = {'insole': InsoleNode, 'cop': CopNode, 'hd': HdNode,
           'required_torque': RequiredTorqueNode, 'view': ViewNode, 'pid': PidNode,
           'safety': SafetyNode, 'motor': MotorNode, 'drive': DriveNode}


def process(layout: str, name: str, drive: str = 'sim') -> tuple:
    """The node classes of one process of the contract's layouts (contract.layout)."""
    return tuple(CLASSES[n] for n in C.layout(layout, drive)[name])


def main(args=None):
    spin(*process('composed', 'graph'), args=args)


def main_loop(args=None):
    spin(*process('split', 'loop'), args=args)


def main_estimation(args=None):
    spin(*process('split', 'estimation'), args=args)


def main_canopen(args=None):
    spin(*process('composed', 'graph_canopen', 'canopen'), args=args)


def main_loop_canopen(args=None):
    spin(*process('split', 'loop_canopen', 'canopen'), args=args)
