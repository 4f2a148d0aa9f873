"""The whole ergoskel graph: seven stage nodes, one parameter file; optionally play and record.

    ros2 launch ergoskel_bringup ergoskel.launch.py
    ros2 launch ergoskel_bringup ergoskel.launch.py bag:=bags/stoop_10kg record:=out/live
    ros2 launch ergoskel_bringup ergoskel.launch.py params_file:=my.yaml composed:=false

By default the seven nodes share one process (``ergoskel_bringup graph``) and
hand their topics to each other in-process: the layout that holds 1 kHz on a
2-core machine (docs/performance.md, "The live graph"). With
``composed:=false`` each node runs in its own process, as ``ros2 run`` starts
it: a crash then stops one stage only, but DDS between processes costs more
CPU than such a machine has at 1 kHz.

With ``bag:=``, the nodes run on the bag's clock (``use_sim_time``) and the
bag is played with ``--clock`` (a tick every 2 ms of bag time) after
``play_delay`` seconds, so every node
has subscribed before the first sample, and the launch ends ``drain_s``
seconds after the bag has played. With ``record:=``, the graph's outputs are
recorded to that folder (MCAP).
"""

from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, EmitEvent, ExecuteProcess,
                            RegisterEventHandler, TimerAction)
from launch.conditions import IfCondition, UnlessCondition
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

NODES = (('ergoskel_sensing', 'insole'), ('ergoskel_sensing', 'cop'),
         ('ergoskel_estimation', 'hd'), ('ergoskel_estimation', 'required_torque'),
         ('ergoskel_control', 'pid'), ('ergoskel_control', 'safety'),
         ('ergoskel_motor_sim', 'motor'))
OUTPUTS = ('/insole/right/forces', '/insole/right/cop', '/insole/right/load', '/estimation/hd',
           '/estimation/required_torque', '/control/spring_torque', '/control/torque_command',
           '/control/current_command', '/safety/motor_command', '/motor/joint_state',
           '/motor/electrical', '/estimation/bcf', '/estimation/bcf_assisted', '/estimation/load',
           '/diagnostics')
INPUTS = ('/insole/right/voltage', '/exo/joint_states')  # what the graph takes from a bag
CLOCK_STEP_S = 0.002  # of bag time between two /clock ticks of a played bag


def _given(name):
    return IfCondition(PythonExpression(["'", LaunchConfiguration(name), "' != ''"]))


def generate_launch_description():
    config = PathJoinSubstitution([FindPackageShare('ergoskel_bringup'), 'config'])
    params_file = LaunchConfiguration('params_file')
    use_sim_time = LaunchConfiguration('use_sim_time')
    args = [
        DeclareLaunchArgument('params_file',
                              default_value=PathJoinSubstitution([config, 'ergoskel.yaml']),
                              description='ROS 2 parameter file for every node'),
        DeclareLaunchArgument('bag', default_value='', description='lift bag to play'),
        DeclareLaunchArgument('record', default_value='',
                              description='folder to record the outputs to (must not exist)'),
        DeclareLaunchArgument('rate', default_value='1.0', description='bag play rate'),
        DeclareLaunchArgument('play_delay', default_value='3.0',
                              description='seconds between start and the first played sample'),
        DeclareLaunchArgument('drain_s', default_value='3.0',
                              description='seconds to keep running after the bag has played'),
        DeclareLaunchArgument('composed', default_value='true',
                              description='run the seven nodes in one process (false: one '
                              'process each, isolated but too slow for 1 kHz on 2 cores)'),
        DeclareLaunchArgument(
            'use_sim_time', description='run on the bag clock (default: when a bag is played)',
            default_value=PythonExpression(["'true' if '", LaunchConfiguration('bag'),
                                            "' else 'false'"])),
    ]
    parameters = [params_file, {'use_sim_time': use_sim_time}]
    composed = LaunchConfiguration('composed')
    nodes = [Node(package=pkg, executable=exe, name=exe, output='screen', parameters=parameters,
                  condition=UnlessCondition(composed))
             for pkg, exe in NODES]
    # No name: it would rename all seven nodes; each finds its block in the file by its own.
    nodes.append(Node(package='ergoskel_bringup', executable='graph', output='screen',
                      parameters=parameters, condition=IfCondition(composed)))
    record = ExecuteProcess(
        cmd=['ros2', 'bag', 'record', '-s', 'mcap', '-o', LaunchConfiguration('record'),
             '--qos-profile-overrides-path', PathJoinSubstitution([config, 'record_qos.yaml']),
             '--topics', *OUTPUTS],
        output='screen', condition=_given('record'))
    # The bag clock ticks every CLOCK_STEP_S of bag time, whatever the rate: ros2 bag play's
    # default 40 Hz ticks 25 ms at 1x, longer than the supervisor's 20 ms watchdog, which
    # would find the inputs stale at every tick.
    clock_hz = PythonExpression(['str(max(1.0, float(', LaunchConfiguration('rate'), ') / ',
                                 str(CLOCK_STEP_S), '))'])
    play = ExecuteProcess(
        cmd=['ros2', 'bag', 'play', LaunchConfiguration('bag'), '--clock', clock_hz,
             '--rate', LaunchConfiguration('rate'), '--delay', LaunchConfiguration('play_delay'),
             '--disable-keyboard-controls', '--topics', *INPUTS,
             '--qos-profile-overrides-path', PathJoinSubstitution([config, 'play_qos.yaml'])],
        output='screen', condition=_given('bag'))
    # A played bag is a finite job: once it has played, let the graph drain, then stop
    # (unless the launch is already stopping, which is why the player exited).
    def after_play(event, context):
        if context.is_shutdown:
            return []
        return [TimerAction(period=LaunchConfiguration('drain_s'),
                            actions=[EmitEvent(event=Shutdown(reason='bag played'))])]

    done = RegisterEventHandler(OnProcessExit(target_action=play, on_exit=after_play))
    return LaunchDescription([*args, *nodes, record, play, done])
