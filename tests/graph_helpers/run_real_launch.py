"""``ros2 launch FILE name:=value ...`` without the ros2 CLI: the real launch.LaunchService on a launch file.

The ros2 CLI (ros2launch) is not installable here; what it does for a launch file is this: include the file with
the command-line arguments and run a LaunchService until the launch ends. Needs ros2/launch and
ros2/launch_ros on PYTHONPATH (tests/graph_helpers/prepare_launch_ros.sh).
"""

from __future__ import annotations

import sys

from launch import LaunchDescription, LaunchService
from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import AnyLaunchDescriptionSource


def main(argv: list[str]) -> int:
    if not argv:
        print('usage: run_real_launch.py LAUNCH_FILE [name:=value ...]', file=sys.stderr)
        return 2
    arguments = [tuple(a.split(':=', 1)) for a in argv[1:]]
    if any(len(a) != 2 for a in arguments):
        print('arguments are name:=value', file=sys.stderr)
        return 2
    service = LaunchService(argv=argv[1:], noninteractive=True)
    service.include_launch_description(LaunchDescription([
        IncludeLaunchDescription(AnyLaunchDescriptionSource(argv[0]), launch_arguments=arguments)]))
    return service.run()


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
