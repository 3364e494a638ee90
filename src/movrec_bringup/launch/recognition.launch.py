"""The recognition graph under ``ros2 launch`` (Jazzy): the same nodes and YAML as ``movrec launch``.

After ``colcon build`` and ``source install/setup.bash``::

    ros2 launch movrec_bringup recognition.launch.py bag:=$PWD/bags/lasa_demo rate:=10
    ros2 launch movrec_bringup recognition.launch.py mode:=live namespace:=kitchen   # a driver is running

Arguments (``ros2 launch movrec_bringup recognition.launch.py --show-args``): ``mode`` (replay: the
skeleton_source replays ``bag`` at ``rate`` and publishes ``/clock``; live: no source, a camera driver
publishes ``body_tracking_data`` or ``skeleton`` in the namespace, see config/live.yaml), ``use_sim_time``
(default: true in replay, false in live), ``namespace``, ``params_file`` (default: the installed
``config/recognition.yaml`` in replay, ``config/live.yaml`` in live), ``respawn`` (default true) and one
``enable_<node>`` per node (default true: ``enable_hmm_recognizer:=false`` runs without the HMM; a host that runs
part of a house's graph disables the rest).

Supervision, as ``movrec launch`` does it: the processing nodes are respawned ``RESPAWN_DELAY_S`` after they die
(a crash, a kill, the OOM killer); the replay never is (it would start the bag and its clock again), and its end
ends the launch. A node that exits with :data:`START_FAILURE` (78, ``EX_CONFIG``: ``movement_ros.runner`` exits
so when the node cannot start, e.g. no model file or a parameter out of range) would only fail again: the exit
handler logs which node and ends the launch, instead of leaving the rest running with no error state.

Parameter values follow launch_ros's rules, which tests/test_graph_launch_file.py applies to this file
(launch_ros cannot be installed in this project's venv): a list of substitutions is concatenated into
ONE string, so the string array ``bags`` is a list holding one list of substitutions; a bare substitution
is read as YAML, so ``rate:=10`` would be an integer where a double is declared: ``ParameterValue(...,
value_type=float)`` makes it a double; the bag path is quoted so YAML keeps it a string whatever it looks like.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, LogInfo, RegisterEventHandler
from launch.conditions import IfCondition
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

#: The nodes that process the skeleton stream: (package, executable, node name); every one runs on sim time
#: in replay (the source is the clock).
PROCESSING_NODES = (
    ('motion_detector', 'motion_detector_node', 'motion_detector'),
    ('dmp_recognizer', 'dmp_recognizer_node', 'dmp_recognizer'),
    ('hmm_recognizer', 'hmm_recognizer_node', 'hmm_recognizer'),
    ('movement_ros', 'house_fusion', 'house_fusion'),
)
#: Processing nodes that run only when asked (``enable_<name>:=true``): the ROS4HRI bridge.
OPTIONAL_NODES = (
    ('movement_ros', 'hri_bridge', 'hri_bridge'),
)
#: Exit status of a node that cannot start (movement_ros.runner.START_FAILURE, EX_CONFIG of sysexits.h).
START_FAILURE = 78
#: Seconds before a dead processing node is started again (movrec launch's first delay).
RESPAWN_DELAY_S = 1.0


def stop_on_start_failure(event, context):
    """OnProcessExit: a node that cannot start ends the launch (its FATAL line says why); any other death is left
    to respawn."""
    if event.returncode != START_FAILURE:
        return None
    why = f'{event.process_name} cannot start (exit status {START_FAILURE}: a configuration error, see its ' \
          'FATAL line); a respawn would fail again: stopping the launch'
    return [LogInfo(msg=why), EmitEvent(event=Shutdown(reason=why))]


def enabled(name: str) -> IfCondition:
    return IfCondition(LaunchConfiguration(f'enable_{name}'))


def generate_launch_description():
    namespace = LaunchConfiguration('namespace')
    params_file = LaunchConfiguration('params_file')
    use_sim_time = LaunchConfiguration('use_sim_time')
    is_replay = PythonExpression(["'", LaunchConfiguration('mode'), "' == 'replay'"])  # 'True' or 'False'

    source = Node(
        package='skeleton_source', executable='skeleton_source_node', name='skeleton_source',
        namespace=namespace, output='screen',
        condition=IfCondition(PythonExpression(["'", LaunchConfiguration('mode'), "' == 'replay' and '",
                                                LaunchConfiguration('enable_skeleton_source'), "' == 'true'"])),
        # use_sim_time stays false for the source (from the YAML): it publishes the clock.
        parameters=[params_file, {
            'bags': [["'", LaunchConfiguration('bag'), "'"]],
            'rate': ParameterValue(LaunchConfiguration('rate'), value_type=float),
        }])
    processing = [
        Node(package=package, executable=executable, name=name, namespace=namespace, output='screen',
             condition=enabled(name), respawn=LaunchConfiguration('respawn'), respawn_delay=RESPAWN_DELAY_S,
             parameters=[params_file, {'use_sim_time': ParameterValue(use_sim_time, value_type=bool)}])
        for package, executable, name in (*PROCESSING_NODES, *OPTIONAL_NODES)
    ]
    supervision = [RegisterEventHandler(OnProcessExit(target_action=node, on_exit=stop_on_start_failure),
                                        condition=enabled(name))
                   for node, (_, _, name) in zip(processing, (*PROCESSING_NODES, *OPTIONAL_NODES), strict=True)]
    return LaunchDescription([
        DeclareLaunchArgument('mode', default_value='replay', choices=['replay', 'live'],
                              description='replay: skeleton_source plays bag; live: a driver publishes skeleton'),
        DeclareLaunchArgument('bag', default_value='', description='bag directory to replay (mode:=replay)'),
        DeclareLaunchArgument('rate', default_value='1.0', description='replay speed factor, 0.01-100'),
        DeclareLaunchArgument('namespace', default_value='', description='namespace of every node and topic'),
        DeclareLaunchArgument(
            'use_sim_time', default_value=is_replay,
            description='use /clock (default: true in replay, false in live)'),
        DeclareLaunchArgument(
            'params_file',
            default_value=PathJoinSubstitution([FindPackageShare('movrec_bringup'), 'config', PythonExpression(
                ["'live.yaml' if '", LaunchConfiguration('mode'), "' == 'live' else 'recognition.yaml'"])]),
            description='YAML parameter file (node-name sections; default config/recognition.yaml in replay, '
                        'config/live.yaml in live: sensor-data QoS, the Azure Kinect driver\'s body_tracking_data)'),
        DeclareLaunchArgument('respawn', default_value='true', choices=['true', 'false'],
                              description=f'start a processing node again {RESPAWN_DELAY_S:g} s after it died '
                                          '(never the replay; a node that cannot start ends the launch)'),
        *[DeclareLaunchArgument(f'enable_{name}', default_value='true', choices=['true', 'false'],
                                description=f'run {name}')
          for name in (*(n for _, _, n in PROCESSING_NODES), 'skeleton_source')],
        *[DeclareLaunchArgument(f'enable_{name}', default_value='false', choices=['true', 'false'],
                                description=f'run {name} (ROS4HRI /humans/bodies from the detectors\' body frames)')
          for _, _, name in OPTIONAL_NODES],
        *processing,
        *supervision,
        source,
        # The end of the replay ends the run, as with movrec launch (a source that fails does too).
        RegisterEventHandler(OnProcessExit(target_action=source, on_exit=[EmitEvent(event=Shutdown())]),
                             condition=source.condition),
    ])
