"""cop: the centre of pressure along the sole from the sensor forces (Eq. 8).

    /insole/right/forces (PointCloud2) -> /insole/right/cop (PointStamped, point.x)
"""

from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2

from ergoskel_common import contract as C
from ergoskel_common.ros_io import STREAM_QOS, cloud_columns, point, stamp_ns
from ergoskel_common.ros_params import StageParameters
from ergoskel_common.ros_spin import spin

from .cop import CopParams, cop_x


class CopNode(Node):

    def __init__(self):
        super().__init__('cop')
        self.params = StageParameters(self, CopParams)
        self.cop_pub = self.create_publisher(PointStamped, C.INSOLE_COP, STREAM_QOS)
        self.create_subscription(PointCloud2, C.INSOLE_FORCES, self.on_forces, STREAM_QOS)

    def on_forces(self, msg):
        force = cloud_columns(msg, ('force',))[:, 0]
        self.cop_pub.publish(point(stamp_ns(msg), C.INSOLE_FRAME,
                                   x=cop_x(force, self.params.config)))


def main(args=None):
    spin(CopNode, args)
