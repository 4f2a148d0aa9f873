"""cop: the centre of pressure along the sole from the sensor forces (Eq. 8).

    /insole/right/forces (PointCloud2) -> /insole/right/cop (PointStamped, point.x)
"""

from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2

from ergoskel_common import contract as C
from ergoskel_common.ros_io import StampedPublisher, cloud_values, stamp_ns, subscribe
from ergoskel_common.ros_params import StageParameters
from ergoskel_common.ros_spin import spin

from .cop import CopParams, cop_x


class CopNode(Node):

    NODE_NAME = 'cop'  # contract.NODES

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.params = StageParameters(self, CopParams)
        self.cop_out = StampedPublisher(self, PointStamped, C.INSOLE_COP, C.INSOLE_FRAME)
        subscribe(self, PointCloud2, C.INSOLE_FORCES, self.on_forces)

    def on_forces(self, msgs):
        p = self.params.config
        for m in msgs:
            (force,) = cloud_values(m, ('force',))
            self.cop_out.msg.point.x = cop_x(force, p)
            self.cop_out.publish(stamp_ns(m))


def main(args=None):
    spin(CopNode, args=args)
