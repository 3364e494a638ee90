"""``movrec tag-editor``: edit a bag's movement tags in a local web page, over the detector's findings."""

from __future__ import annotations

import argparse
import sys

from ..errors import CommandError


def register(sub) -> None:
    p = sub.add_parser(
        'tag-editor', help='edit the movement tags of a bag in a local web page (Autotag)',
        description='Serve a tag editor for BAG on http://127.0.0.1:PORT/: the timeline with the movements the '
                    'motion detector finds and the tags of the tag file; delete, combine, split, create, re-time, '
                    'name and undo; save the XML and CSV tag files; export the labelled right-hand trajectories '
                    'for `movrec train --data DIR`.')
    p.add_argument('bag', help='rosbag2 directory')
    p.add_argument('--tags', help='tag file to edit (.xml or .csv; a save writes both); default BAG/tags.xml. '
                                  'A file that does not exist yet starts from the detected movements')
    p.add_argument('--export-dir', help='where Export writes <label>/<name>.csv (default: <tags>_trajectories '
                                        'beside the tag file)')
    p.add_argument('--body', help='the body whose hand is shown and detected on: TOPIC#ID, or ID when one camera '
                                  'has it (default: the first body seen); the page lists them all')
    p.add_argument('--house', metavar='FILE',
                   help='house model YAML (movement_common/house.py): the body menu names the camera and room of each '
                        'body, found by the frame of its skeletons')
    p.add_argument('--profile', choices=('actions', 'letters'),
                   help='detection profile (default: the one movrec autotag used on this bag, else letters)')
    p.add_argument('--port', type=int, default=8765, help='port on 127.0.0.1 (0 = any free port; default 8765)')
    p.add_argument('--verbose', action='store_true', help='log every request')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..tagging.editor.server import EditorServer
    from ..tagging.editor.session import EditorSession

    if not 0 <= args.port <= 65535:
        raise CommandError('--port must be in 0-65535')
    house = None
    if args.house:
        from movement_common.house import HouseError, load_house

        try:
            house = load_house(args.house)
        except HouseError as exc:
            raise CommandError(str(exc)) from None
    session = EditorSession(args.bag, args.tags, args.export_dir, body=args.body, house=house,
                            profile=args.profile)
    try:
        server = EditorServer(session, args.port, verbose=args.verbose)
    except OSError as exc:
        raise CommandError(f'cannot serve on 127.0.0.1:{args.port}: {exc}') from None
    if session.error:
        print(f'movrec: error: {session.error}', file=sys.stderr)
        print(f'tag editor: {server.url} shows the error page (Ctrl-C to stop)', flush=True)
    else:
        rec = session.rec
        print(f'tag editor: {server.url}  ({rec.n_frames} frames, {(rec.end_ns - rec.start_ns) * 1e-9:.1f} s, '
              f'{len(session.model.tags)} tags from {session.tags_path if session.tags_existed else "detection"}; '
              f'opened in {session.open_s:.2f} s; Ctrl-C to stop)', flush=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
        session.close()
    return 0
