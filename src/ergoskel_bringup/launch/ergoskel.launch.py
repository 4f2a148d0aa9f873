"""The whole ergoskel graph: eight nodes, one parameter file; optionally play and record.

    ros2 launch ergoskel_bringup ergoskel.launch.py
    ros2 launch ergoskel_bringup ergoskel.launch.py bag:=bags/stoop_10kg record:=out/live
    ros2 launch ergoskel_bringup ergoskel.launch.py params_file:=my.yaml layout:=split

``layout`` says which nodes share a process (docs/ros2.md, "Layouts"):

* ``composed`` (the default): the seven in one (``ergoskel_bringup graph``), handing
  their streams to each other in-process: the fewest DDS hops, but a crash of one
  stage stops them all;
* ``split``: the safety supervisor, the PID and the motor in one process
  (``ergoskel_bringup loop``), the estimation stages in another
  (``ergoskel_bringup estimation``): a crash or stall of estimation trips the
  supervisor's watchdog and leaves the loop running;
* ``processes``: one process per node, as ``ros2 run`` starts each.

With ``secure:=true keystore:=KEYSTORE`` (made by ``ergoskel security init``), every
process runs under SROS2 (``ROS_SECURITY_ENABLE=true``, strategy Enforce) in its own
enclave: ``/ergoskel/<process>`` for the graph's, ``/ergoskel/player`` for the bag
player and ``/ergoskel/observer`` for the recorder (docs/security.md).

With ``bag:=``, the nodes run on the bag's clock (``use_sim_time``) and the
bag is played with ``--clock`` (a tick every 2 ms of bag time) after
``play_delay`` seconds, so every node
has subscribed before the first sample, and the launch ends ``drain_s``
seconds after the bag has played. With ``record:=``, the graph's outputs are
recorded to that folder (MCAP).
"""

import os

from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, EmitEvent, ExecuteProcess, OpaqueFunction,
                            RegisterEventHandler, TimerAction)
from launch.conditions import IfCondition
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from ergoskel_common import contract as C
from ergoskel_common.security import PLAYED, enclave

OUTPUTS = ('/insole/right/forces', '/insole/right/cop', '/insole/right/load', '/estimation/hd',
           '/estimation/required_torque', '/control/spring_torque', '/control/torque_command',
           '/control/current_command', '/safety/motor_command', '/motor/joint_state',
           '/motor/electrical', '/estimation/bcf', '/estimation/bcf_assisted', '/estimation/load',
           '/diagnostics', '/robot_description', '/tf', '/tf_static', '/view/markers')


def _process(name, nodes):
    """(package, executable, node name or None for a composed process, enclave) of a contract
    process."""
    if nodes == (name,):
        return C.NODES[name].package, name, name, enclave(name)
    return 'ergoskel_bringup', name, None, enclave(name)


# executables of each layout (ergoskel_common.contract.LAYOUTS)
LAYOUTS = {layout: tuple(_process(*p) for p in processes.items())
           for layout, processes in C.LAYOUTS.items()}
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
        DeclareLaunchArgument('layout', default_value='composed', choices=list(LAYOUTS),
                              description='which nodes share a process: composed (all in '
                              'one), split (the loop apart from estimation), processes (one '
                              'each)'),
        DeclareLaunchArgument(
            'use_sim_time', description='run on the bag clock (default: when a bag is played)',
            default_value=PythonExpression(["'true' if '", LaunchConfiguration('bag'),
                                            "' else 'false'"])),
        DeclareLaunchArgument('secure', default_value='false', choices=['true', 'false'],
                              description='SROS2: authenticate, encrypt and enforce the '
                              "graph's access policy (needs keystore)"),
        DeclareLaunchArgument('keystore', default_value='',
                              description='SROS2 keystore from ergoskel security init'),
    ]
    parameters = [params_file, {'use_sim_time': use_sim_time}]

    # Every process gets its enclave; the environment says whether security is on. Set
    # either way, so that a shell's ROS_SECURITY_* never half-secures a launch.
    def security(enclave_path=None):
        env = {'ROS_SECURITY_ENABLE': LaunchConfiguration('secure'),
               'ROS_SECURITY_STRATEGY': 'Enforce',
               'ROS_SECURITY_KEYSTORE': LaunchConfiguration('keystore')}
        if enclave_path:  # ros2 bag's node takes no --enclave: rcl's override does it
            env['ROS_SECURITY_ENCLAVE_OVERRIDE'] = enclave_path
        return env

    # A composed process has no name: it would rename all its nodes; each finds its block
    # in the parameter file by its own.
    def nodes(context):
        if LaunchConfiguration('secure').perform(context) == 'true':
            keystore = LaunchConfiguration('keystore').perform(context)
            if not keystore or not os.path.isdir(os.path.join(keystore, 'enclaves')):
                raise RuntimeError(f'secure:=true needs keystore:= a keystore folder (got '
                                   f'{keystore!r}); make one with: ergoskel security init DIR')
        return [Node(package=pkg, executable=exe, name=name, output='screen',
                     parameters=parameters, ros_arguments=['--enclave', path],
                     additional_env=security())
                for pkg, exe, name, path in
                LAYOUTS[LaunchConfiguration('layout').perform(context)]]

    record = ExecuteProcess(
        cmd=['ros2', 'bag', 'record', '-s', 'mcap', '-o', LaunchConfiguration('record'),
             '--qos-profile-overrides-path', PathJoinSubstitution([config, 'record_qos.yaml']),
             '--topics', *OUTPUTS],
        output='screen', condition=_given('record'),
        additional_env=security(enclave('observer')))
    # The bag clock ticks every CLOCK_STEP_S of bag time, whatever the rate: ros2 bag play's
    # default 40 Hz ticks 25 ms at 1x, longer than the supervisor's 20 ms watchdog, which
    # would find the inputs stale at every tick.
    clock_hz = PythonExpression(['str(max(1.0, float(', LaunchConfiguration('rate'), ') / ',
                                 str(CLOCK_STEP_S), '))'])
    play = ExecuteProcess(
        cmd=['ros2', 'bag', 'play', LaunchConfiguration('bag'), '--clock', clock_hz,
             '--rate', LaunchConfiguration('rate'), '--delay', LaunchConfiguration('play_delay'),
             '--disable-keyboard-controls', '--topics', *PLAYED,
             '--qos-profile-overrides-path', PathJoinSubstitution([config, 'play_qos.yaml'])],
        output='screen', condition=_given('bag'), additional_env=security(enclave('player')))
    # A played bag is a finite job: once it has played, let the graph drain, then stop
    # (unless the launch is already stopping, which is why the player exited).
    def after_play(event, context):
        if context.is_shutdown:
            return []
        return [TimerAction(period=LaunchConfiguration('drain_s'),
                            actions=[EmitEvent(event=Shutdown(reason='bag played'))])]

    done = RegisterEventHandler(OnProcessExit(target_action=play, on_exit=after_play))
    return LaunchDescription([*args, OpaqueFunction(function=nodes), record, play, done])
