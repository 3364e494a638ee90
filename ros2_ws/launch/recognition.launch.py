"""ROS 2 Jazzy launch file of the recognition graph: the same four nodes and YAML as ``movrec launch``.

Kept declarative and thin on purpose: ``launch`` cannot be installed in this project's venv, so this
file is only checked by tests/test_graph_launch_file.py (syntax, and that every node and parameter
file it names exists). Use after ``colcon build`` and ``source install/setup.bash``::

    ros2 launch ros2_ws/launch/recognition.launch.py bag:=$PWD/bags/lasa_demo rate:=10
"""

from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

CONFIG = str(Path(__file__).resolve().parent.parent / 'config' / 'recognition.yaml')


def generate_launch_description():
    params = LaunchConfiguration('params')
    source = Node(package='skeleton_source', executable='skeleton_source_node', name='skeleton_source',
                  output='screen', parameters=[params, {'bags': [LaunchConfiguration('bag')],
                                                        'rate': LaunchConfiguration('rate')}])
    nodes = [
        Node(package='motion_detector', executable='motion_detector_node', name='motion_detector',
             output='screen', parameters=[params]),
        Node(package='dmp_recognizer', executable='dmp_recognizer_node', name='dmp_recognizer',
             output='screen', parameters=[params]),
        Node(package='hmm_recognizer', executable='hmm_recognizer_node', name='hmm_recognizer',
             output='screen', parameters=[params]),
        source,
    ]
    return LaunchDescription([
        DeclareLaunchArgument('bag', description='bag directory to replay'),
        DeclareLaunchArgument('rate', default_value='1.0', description='replay rate'),
        DeclareLaunchArgument('params', default_value=CONFIG, description='YAML parameter file'),
        *nodes,
        # The replay ends the run, as with movrec launch.
        RegisterEventHandler(OnProcessExit(target_action=source, on_exit=[EmitEvent(event=Shutdown())])),
    ])
