"""The recognition graph under ``ros2 launch`` (Jazzy): the same nodes and YAML as ``movrec launch``.

After ``colcon build`` and ``source install/setup.bash``::

    ros2 launch movrec_bringup recognition.launch.py bag:=$PWD/bags/lasa_demo rate:=10
    ros2 launch movrec_bringup recognition.launch.py mode:=live namespace:=kitchen   # a driver is running

Arguments (``ros2 launch movrec_bringup recognition.launch.py --show-args``): ``mode`` (replay: the
skeleton_source replays ``bag`` at ``rate`` and publishes ``/clock``; live: no source, a camera driver
publishes ``body_tracking_data`` or ``skeleton`` in the namespace, see config/live.yaml), ``use_sim_time``
(default: true in replay, false in live), ``namespace``, ``params_file`` (default: the installed
``config/recognition.yaml`` in replay, ``config/live.yaml`` in live).

Parameter values follow launch_ros's rules, which tests/test_graph_launch_file.py applies to this file
(launch_ros cannot be installed in this project's venv): a list of substitutions is concatenated into
ONE string, so the string array ``bags`` is a list holding one list of substitutions; a bare substitution
is read as YAML, so ``rate:=10`` would be an integer where a double is declared: ``ParameterValue(...,
value_type=float)`` makes it a double; the bag path is quoted so YAML keeps it a string whatever it looks like.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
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


def generate_launch_description():
    namespace = LaunchConfiguration('namespace')
    params_file = LaunchConfiguration('params_file')
    use_sim_time = LaunchConfiguration('use_sim_time')
    is_replay = PythonExpression(["'", LaunchConfiguration('mode'), "' == 'replay'"])  # 'True' or 'False'

    source = Node(
        package='skeleton_source', executable='skeleton_source_node', name='skeleton_source',
        namespace=namespace, output='screen', condition=IfCondition(is_replay),
        # use_sim_time stays false for the source (from the YAML): it publishes the clock.
        parameters=[params_file, {
            'bags': [["'", LaunchConfiguration('bag'), "'"]],
            'rate': ParameterValue(LaunchConfiguration('rate'), value_type=float),
        }])
    processing = [
        Node(package=package, executable=executable, name=name, namespace=namespace, output='screen',
             parameters=[params_file, {'use_sim_time': ParameterValue(use_sim_time, value_type=bool)}])
        for package, executable, name in PROCESSING_NODES
    ]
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
        *processing,
        source,
        # The end of the replay ends the run, as with movrec launch (a source that fails does too).
        RegisterEventHandler(OnProcessExit(target_action=source, on_exit=[EmitEvent(event=Shutdown())])),
    ])
