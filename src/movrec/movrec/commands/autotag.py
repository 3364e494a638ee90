"""``movrec autotag PATH...``: the motion detector over every bag under folders, tag files, index, report."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import CommandError


def register(sub) -> None:
    p = sub.add_parser(
        'autotag', help='detect (and suggest labels for) the movements of every bag under folders (Autotag)',
        description='Find every rosbag2 bag under PATH (recursively; mcap and sqlite3; Skeleton and Azure Kinect '
                    'MarkerArray topics), run the motion detector node\'s own code on every camera and body, write '
                    'each bag\'s tags.xml/tags.csv and autotag.json beside its data, and one index '
                    '(autotag_index.csv/.json) and report (autotag_report.md/.png) for the tree. Bags whose '
                    'autotag.json is newer than the bag and made with the same settings are skipped. Tags a person '
                    'made or named are never changed: detection only adds movements and suggestions.')
    p.add_argument('paths', nargs='+', metavar='PATH', help='bag directories or folders holding bags')
    p.add_argument('--model', action='append', default=[], metavar='M',
                   help='recognizer model file (.npz) whose labels are suggested; repeat for both recognizers '
                        '(the first one\'s label is the suggestion, every one\'s is in the index)')
    p.add_argument('--out', help='where the index and report go (default: the first PATH if it is a folder)')
    p.add_argument('--export', metavar='DIR', help='also write the right-hand trajectory of every labelled tag '
                                                   'into DIR, as `movrec train --data DIR` reads it')
    p.add_argument('--all-joints', action='store_true', help='with --export: every joint (common axes), not just '
                                                            'the right hand in the person frame')
    p.add_argument('--both-hands', action='store_true', help='with --export: both hands in the person frame (right '
                                                            'x, y, z, then left): two-handed actions are told apart')
    p.add_argument('--profile', default='actions', choices=('actions', 'letters'),
                   help='detection profile: actions (default: any movement of the hands, arms, head or legs '
                        'relative to the torso, either side) or letters (the recognition graph\'s: the right hand '
                        'writing in the air)')
    p.add_argument('--params', metavar='FILE',
                   help='YAML file of detector parameters on top of the profile\'s (names as the motion_detector '
                        'node\'s: window_s, threshold, merge_gap_s, ...; a node parameter file\'s '
                        'motion_detector.ros__parameters section is read too)')
    p.add_argument('--jobs', type=int, default=0, help='processes (default: all cores)')
    p.add_argument('--force', action='store_true', help='detect again even where the stored result is up to date')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from motion_detector.detection import profile_settings

    from ..tagging.autotagger import Settings
    from ..tagging.autotagger import run as run_autotag

    if args.jobs < 0:
        raise CommandError('--jobs must be 0 (all cores) or more')
    if (args.all_joints or args.both_hands) and not args.export:
        raise CommandError('--all-joints and --both-hands need --export DIR')
    if args.all_joints and args.both_hands:
        raise CommandError('--all-joints or --both-hands, not both')
    for m in args.model:
        if not Path(m).is_file():
            raise CommandError(f'{m}: model file not found')
    first = Path(args.paths[0])
    out = Path(args.out) if args.out else (first if first.is_dir() else Path.cwd())
    detector = read_detector_params(args.params) if args.params else {}
    try:
        profile_settings(args.profile, detector)
    except ValueError as exc:
        raise CommandError(f'{args.params}: {exc}') from None
    settings = Settings(models=list(args.model), profile=args.profile, detector=detector)
    summary = run_autotag(args.paths, settings, out, jobs=args.jobs, force=args.force,
                          export_dir=args.export or '', all_joints=args.all_joints,
                          both_hands=args.both_hands,
                          stream=None if args.quiet else sys.stderr)
    print(f'autotag: {summary["done"]} bags tagged, {summary["skipped"]} up to date, {len(summary["failed"])} failed; '
          f'{summary["movements"]} movements in {summary["hours"]:.2f} h of recording; '
          f'{summary["hours_processed"]:.2f} h processed in {summary["wall_s"]:.1f} s '
          f'({summary["real_time_factor"]:,.0f}x real time, {summary["jobs"]} processes)')
    changes = summary.get('detector_changes', {})
    print(f'profile {args.profile}' + (': ' + ', '.join(f'{k}={v}' for k, v in sorted(changes.items()))
                                       if changes else ''))
    print(f'index: {out / "autotag_index.csv"} (and .json); report: {out / "autotag_report.md"}')
    if 'export' in summary:
        e = summary['export']
        print(f'export: {e["n_files"]} trajectories in {e["dir"]}' + (f' ({e["error"]})' if e.get('error') else ''))
    if args.quiet:  # else the progress bar has said it, one line each
        for f in summary['failed']:
            print(f'failed: {f["error"]}', file=sys.stderr)
    return 1 if summary['failed'] else 0


def read_detector_params(path: str) -> dict:
    """Detector parameters from a YAML file: a plain mapping, or a node parameter file (its
    ``motion_detector: ros__parameters:`` section). Errors name the file."""
    import yaml

    from movement_common.inputs import FileTooLarge, NotARegularFile, read_text_bounded

    try:
        data = yaml.safe_load(read_text_bounded(path, 1 << 20))
    except (OSError, ValueError, yaml.YAMLError, FileTooLarge, NotARegularFile) as exc:
        raise CommandError(f'{path}: cannot read detector parameters: {exc}') from None
    if isinstance(data, dict) and isinstance(data.get('motion_detector'), dict):
        data = data['motion_detector'].get('ros__parameters', {})
    if not isinstance(data, dict):
        raise CommandError(f'{path}: expected a mapping of detector parameters (name: value)')
    data.pop('profile', None)
    from motion_detector.detection import DetectorConfig

    return {k: v for k, v in data.items() if k in DetectorConfig.names() or k not in NODE_ONLY}


#: motion_detector node parameters that are not detector settings (ignored in a node parameter file).
NODE_ONLY = {'layout', 'joint', 'body_id', 'input', 'markers_topic', 'input_qos', 'camera', 'idle_sample_period_s',
             'body_timeout_s', 'max_bodies', 'output_frame', 'frame_tau_s', 'clock_jump_s', 'tag_file',
             'use_sim_time'}
