"""``movrec launch``: start the recognition graph, one process per node, where ``ros2 launch`` is missing.

With ``--live`` it starts the graph for live sensors (``ros2_ws/config/live.yaml``: no skeleton_source, no
sim time, the detector on the Azure Kinect driver's ``body_tracking_data``) and runs until Ctrl-C.

Each node runs as its own process with ``--ros-args`` (node name, the YAML
parameter file, and an overrides file for ``--bag``/``--rate``). Their output
is forwarded line by line with a ``[node]`` prefix. The launcher stops every
node with SIGINT (then SIGKILL after ``--stop-timeout``) on Ctrl-C, when the
replay ends (the skeleton source exits 0), or when a node dies; it exits 0
only if the replay ended and every node stopped cleanly, 1 if a node died.

DDS stays on loopback: ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, a fixed
``ROS_DOMAIN_ID`` (57 unless set) and a temporary ``ROS_LOG_DIR`` unless set.
Children are tied to the launcher (``PR_SET_PDEATHSIG``) so a killed launcher
leaves no node behind; ``--node-timeout`` also wraps each in ``timeout -s KILL``.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from ..errors import CommandError
from ..graph import build_graph


def register(sub) -> None:
    p = sub.add_parser('launch', help='start the recognition graph, one process per node',
                       description='Start skeleton_source, motion_detector, dmp_recognizer and hmm_recognizer as '
                                   'separate processes, forward their logs, stop them all on Ctrl-C or when the '
                                   'replay ends; exit status 1 if a node dies.')
    p.add_argument('--bag', action='append', default=[], metavar='BAG',
                   help='bag to replay (repeat for several; default: the YAML file\'s skeleton_source.bags)')
    p.add_argument('--params', metavar='FILE', help='YAML parameter file (default ros2_ws/config/recognition.yaml)')
    p.add_argument('--rate', type=float, help='replay rate (overrides the YAML file)')
    p.add_argument('--live', action='store_true',
                   help='live sensors: no skeleton_source and no sim time; the detector takes the Azure Kinect '
                        'driver\'s body_tracking_data (default parameters ros2_ws/config/live.yaml); runs until '
                        'Ctrl-C or a node dies'),
    p.add_argument('--node-timeout', type=float, metavar='S', help='wrap every node in timeout -s KILL S')
    p.add_argument('--stop-timeout', type=float, default=5.0, metavar='S',
                   help='seconds a node gets to stop after SIGINT before SIGKILL (default 5)')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.rate is not None and not 0.01 <= args.rate <= 100:
        raise CommandError('--rate must be in [0.01, 100]')
    if args.live and (args.bag or args.rate is not None):
        raise CommandError('--live takes no --bag or --rate: the sensors are live')
    with tempfile.TemporaryDirectory(prefix='movrec-launch.') as tmp:
        graph = build_graph(args.bag, args.params, args.rate, Path(tmp), node_timeout=args.node_timeout,
                            live=args.live)
        graph.stop_timeout = args.stop_timeout
        print(f'[launch] ROS_DOMAIN_ID={graph.env["ROS_DOMAIN_ID"]} ROS_LOG_DIR={graph.env["ROS_LOG_DIR"]}',
              flush=True)
        try:
            code = graph.run()
        except KeyboardInterrupt:
            return 130
        print(f'[launch] {"done" if code == 0 else "failed"}', flush=True)
        return code
