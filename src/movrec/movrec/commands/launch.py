"""``movrec launch``: start the recognition graph, one process per node, where ``ros2 launch`` is missing.

With ``--live`` it starts the graph for live sensors (``movrec_bringup/config/live.yaml``: no skeleton_source, no
sim time, the detector on the Azure Kinect driver's ``body_tracking_data``) and runs until Ctrl-C.

Each node runs as its own process with ``--ros-args`` (node name, the YAML
parameter file, and an overrides file for ``--bag``/``--rate``). Their output
is forwarded line by line with a ``[node]`` prefix. The launcher stops every
node with SIGINT (then SIGKILL after ``--stop-timeout``) on Ctrl-C or when the
replay ends (the skeleton source exits 0). A node that dies after it was ready
is respawned with a back-off (on by default; ``--no-respawn`` stops the graph
instead, as the tests want); one that dies while starting stops the graph.
Exit status 0 if the replay ended and every node stopped cleanly, 1 if a node
died and was not respawned.

``--only`` runs a part of the graph, so one graph can be split over hosts (one
launcher per host, same ``ROS_DOMAIN_ID``, ``--discovery-range SUBNET`` or a
discovery server: docs/deploy.md). DDS stays on loopback unless the caller sets
``ROS_AUTOMATIC_DISCOVERY_RANGE`` or ``--discovery-range``; ``ROS_DOMAIN_ID`` is
57 unless set; ``ROS_LOG_DIR`` is temporary unless set. Children are tied to the
launcher (``PR_SET_PDEATHSIG``) so a killed launcher leaves no node behind;
``--node-timeout`` kills a node still running that long after its start.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from ..errors import CommandError
from ..launch.graph import DISCOVERY_RANGES, add_respawn_arguments, build_graph, respawn_policy


def register(sub) -> None:
    p = sub.add_parser('launch', help='start the recognition graph, one process per node',
                       description='Start skeleton_source, motion_detector, dmp_recognizer and hmm_recognizer as '
                                   'separate processes, forward their logs, respawn a node that dies, stop them '
                                   'all on Ctrl-C or when the replay ends.')
    p.add_argument('--bag', action='append', default=[], metavar='BAG',
                   help='bag to replay (repeat for several; default: the YAML file\'s skeleton_source.bags)')
    p.add_argument('--params', metavar='FILE', help='YAML parameter file (default: movrec_bringup config)')
    p.add_argument('--rate', type=float, help='replay rate (overrides the YAML file)')
    p.add_argument('--live', action='store_true',
                   help='live sensors: no skeleton_source and no sim time; the detector takes the Azure Kinect '
                        'driver\'s body_tracking_data (default parameters movrec_bringup/config/live.yaml); runs until '
                        'Ctrl-C or a node dies'),
    p.add_argument('--only', metavar='NODE[,NODE...]',
                   help='run only these nodes (the part of a graph split over hosts that runs here)')
    p.add_argument('--namespace', default='', metavar='NS',
                   help='run every node in this namespace (e.g. kitchen: /kitchen/recognized_letter), as '
                        'ros2 launch ... namespace:=NS')
    p.add_argument('--discovery-range', choices=DISCOVERY_RANGES,
                   help='ROS_AUTOMATIC_DISCOVERY_RANGE for the nodes (default: the environment\'s, else LOCALHOST)')
    p.add_argument('--node-timeout', type=float, metavar='S', help='kill a node still running S s after it started')
    p.add_argument('--stop-timeout', type=float, default=5.0, metavar='S',
                   help='seconds a node gets to stop after SIGINT before SIGKILL (default 5)')
    add_respawn_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.rate is not None and not 0.01 <= args.rate <= 100:
        raise CommandError('--rate must be in [0.01, 100]')
    if args.live and (args.bag or args.rate is not None):
        raise CommandError('--live takes no --bag or --rate: the sensors are live')
    only = [n.strip() for n in args.only.split(',') if n.strip()] if args.only else None
    with tempfile.TemporaryDirectory(prefix='movrec-launch.') as tmp:
        graph = build_graph(args.bag, args.params, args.rate, Path(tmp), node_timeout=args.node_timeout,
                            respawn=respawn_policy(args), only=only, discovery_range=args.discovery_range,
                            live=args.live, namespace=args.namespace)
        graph.stop_timeout = args.stop_timeout
        print(f'[launch] ROS_DOMAIN_ID={graph.env["ROS_DOMAIN_ID"]} '
              f'ROS_AUTOMATIC_DISCOVERY_RANGE={graph.env["ROS_AUTOMATIC_DISCOVERY_RANGE"]} '
              f'ROS_LOG_DIR={graph.env["ROS_LOG_DIR"]} namespace={graph.namespace or "/"} '
              f'nodes: {", ".join(s.name for s in graph.specs)}', flush=True)
        try:
            code = graph.run()
        except KeyboardInterrupt:
            return 130
        print(f'[launch] {"done" if code == 0 else "failed"}', flush=True)
        return code
