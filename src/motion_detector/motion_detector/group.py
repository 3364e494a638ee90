"""``motion_detector_group CAMERA [CAMERA ...]``: the motion detectors of several cameras in one process.

Each camera gets its own :class:`~motion_detector.node.MotionDetectorNode`, named ``motion_detector_<CAMERA>``
with parameter ``camera`` = CAMERA, reading ``<CAMERA>/skeleton`` (and ``<CAMERA>/<markers_topic>``); all
publish the shared ``motion/samples`` and ``motion/segments``. Each is still a node of its own: its name, its
parameters (the common ``motion_detector`` section of the parameter file, then its own
``/**/motion_detector_<CAMERA>`` section, which wins), ``~/frames_received``, ``~/write_tags``, diagnostics.

Why one process: a detector per process costs every 30 Hz camera a DDS participant and a wake-up per frame,
and with 13 cameras on 2 cores those were most of the house's CPU (docs/scale.md).
"""

from __future__ import annotations

import re
import sys

from movement_ros.runner import START_FAILURE, run_nodes

from .node import MotionDetectorNode

#: A camera's name becomes a node name and a topic namespace: one ROS name token.
_CAMERA_NAME = re.compile(r'[A-Za-z][A-Za-z0-9_]*')
GROUP_USAGE = ('usage: motion_detector_group CAMERA [CAMERA ...] [--ros-args ...]\n'
               'One motion detector per camera in one process: node motion_detector_<CAMERA> (parameter camera = '
               'CAMERA) reads <CAMERA>/skeleton and <CAMERA>/<markers_topic>; all publish motion/samples and '
               'motion/segments. Parameters: the /**/motion_detector section, then /**/motion_detector_<CAMERA>.')


def group_cameras(args: list[str]) -> list[str]:
    """The camera names of ``motion_detector_group``'s command line (ROS arguments removed), checked."""
    cameras = [a for a in args if a]
    if not cameras or any(a.startswith('-') for a in cameras):
        raise ValueError(GROUP_USAGE)
    bad = [c for c in cameras if not _CAMERA_NAME.fullmatch(c)]
    if bad:
        raise ValueError(f'camera names must be ROS name tokens (a letter, then letters, digits, _): {bad}')
    if len(set(cameras)) != len(cameras):
        raise ValueError(f'a camera is named twice: {cameras}')
    return cameras


def main(argv: list[str] | None = None) -> int:
    """Start one detector node per camera named on the command line, all on one executor."""
    from rclpy.utilities import remove_ros_args

    args = sys.argv if argv is None else argv
    try:
        cameras = group_cameras(remove_ros_args(args)[1:])
    except ValueError as exc:
        print(f'[FATAL] [motion_detector_group]: cannot start: {exc}', file=sys.stderr)
        return START_FAILURE

    def make_nodes() -> list[MotionDetectorNode]:
        base = common_parameters()
        return [MotionDetectorNode(f'motion_detector_{c}', camera=c, defaults=base) for c in cameras]

    return run_nodes(make_nodes, 'motion_detector_group', args)


def common_parameters() -> dict:
    """The values a node named ``motion_detector`` would get from this process's arguments (its YAML section,
    ``/**`` sections, ``-p``): what every camera's node starts from. rcl matches parameter-file sections by whole
    node names only (no ``motion_detector_*``), so a short-lived node of that name reads them."""
    from rclpy.node import Node

    from movement_ros.params import declare_all

    from .node import PARAMS

    probe = Node('motion_detector', start_parameter_services=False, enable_rosout=False)
    try:
        values = declare_all(probe, PARAMS)
        values['use_sim_time'] = bool(probe.get_parameter('use_sim_time').value)
    finally:
        probe.destroy_node()
    values.pop('camera', None)
    return values


if __name__ == '__main__':
    sys.exit(main())
