"""insole: FlexiForce voltages to calibrated sensor forces and the foot's total force.

    /insole/right/voltage (PointCloud2) -> /insole/right/forces (PointCloud2)
                                        -> /insole/right/load   (WrenchStamped)
"""

from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2

from ergoskel_common import contract as C
from ergoskel_common.ros_io import StampedPublisher, cloud_values, fill_cloud, stamp_ns, \
    subscribe
from ergoskel_common.ros_params import StageParameters
from ergoskel_common.ros_spin import spin

from .insole import InsoleParams, sensor_forces, total_force


class InsoleNode(Node):

    NODE_NAME = 'insole'  # contract.NODES

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.params = StageParameters(self, InsoleParams)
        self.forces_out = StampedPublisher(self, PointCloud2, C.INSOLE_FORCES, C.INSOLE_FRAME)
        self.load_out = StampedPublisher(self, WrenchStamped, C.INSOLE_LOAD, C.INSOLE_FRAME)
        subscribe(self, PointCloud2, C.INSOLE_VOLTAGE, self.on_voltage)

    def on_voltage(self, msgs):
        p = self.params.config
        for m in msgs:  # one sample at a time, in plain floats
            x, y, z, volts = cloud_values(m, C.VOLTAGE_POINT_FIELDS)
            force, saturated = sensor_forces(volts, p)
            t = stamp_ns(m)
            fill_cloud(self.forces_out.msg, C.FORCE_POINT_FIELDS,
                       list(zip(x, y, z, force, map(float, saturated))))
            self.forces_out.publish(t)
            self.load_out.msg.wrench.force.z = total_force(force, p)
            self.load_out.publish(t)


def main(args=None):
    spin(InsoleNode, args=args)
