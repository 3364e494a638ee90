"""``movrec house-eval``: per camera and body the detector, both recognizers and the house's letter gate on
tagged bags, offline (the nodes' functions, no DDS): letters recognized, non-letters rejected, false letters."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from movement_common.bags import SkeletonBagReader, find_tag_file
from movement_common.fusion import OPEN_GATE, GateConfig
from movement_common.tags import read_tags

from ..errors import CommandError


def register(sub) -> None:
    p = sub.add_parser('house-eval', help='offline: letters, rejected non-letters and false letters per bag, '
                                          'per camera, per recognizer and at house level',
                       description='Each BAG is a tagged skeleton bag (one camera, any number of bodies) or a '
                                   'directory of such bags (one per camera, e.g. with cameras.yaml): all of its '
                                   'cameras are fused as one house. Runs the motion detector per body, the default '
                                   'DMP and HMM models per movement and the letter gate (movement_common.fusion) '
                                   'over every camera.')
    p.add_argument('bags', nargs='+', metavar='BAG')
    p.add_argument('--gate', default='default', choices=('default', 'open'),
                   help='default: the house_fusion defaults; open: no rejection (the recognizers as they are)')
    p.add_argument('--min-confidence', type=float, help='override the gate\'s min_confidence')
    p.add_argument('--json', metavar='OUT', help='write every figure as JSON')
    p.set_defaults(func=run)


def camera_bags(path: Path) -> dict[str, Path]:
    """Camera name -> bag: the bag itself (camera ''), or every bag directly inside a directory."""
    if (path / 'metadata.yaml').is_file():
        return {'': path}
    if path.is_dir():
        found = {p.name: p for p in sorted(path.iterdir()) if (p / 'metadata.yaml').is_file()}
        if found:
            return found
    raise CommandError(f'{path}: neither a bag nor a directory of bags')


def load_cameras(path: Path) -> dict:
    cams = {}
    for name, bag in camera_bags(path).items():
        tag_file = find_tag_file(bag)
        if tag_file is None:
            raise CommandError(f'{bag}: no tags.xml or tags.csv (house-eval needs the ground truth)')
        with SkeletonBagReader(bag) as reader:
            frames = list(reader.frames())
        if not frames:
            raise CommandError(f'{bag}: no skeleton frames')
        cams[name] = (frames, read_tags(tag_file))
    return cams


def run(args: argparse.Namespace) -> int:
    from .. import house_eval as he

    gate = OPEN_GATE if args.gate == 'open' else GateConfig()
    if args.min_confidence is not None:
        from dataclasses import replace
        gate = replace(gate, min_confidence=args.min_confidence)
    models = he.load_default_models()
    report = {'gate': gate.__dict__, 'bags': {}}
    for bag in args.bags:
        path = Path(bag)
        cams = load_cameras(path)
        results = {c: he.recognize_camera(fr, c, models) for c, (fr, _) in cams.items()}
        entry = {}
        for name, g in (('open', OPEN_GATE), (args.gate, gate)):
            out = he.evaluate_scene(cams, models, g, results=results)
            entry[name] = out.house
            entry['per_camera'] = out.per_camera
        report['bags'][str(path)] = entry
        print(f'== {path}: {len(cams)} camera(s), bodies ' +
              ', '.join(f'{c or "camera"}: {entry["per_camera"][c]["bodies"]}' for c in cams))
        for c in cams:
            for r in models:
                print('  ' + he.summary_line(f'{c or "camera"} {r}', entry['per_camera'][c][r]))
            print('  ' + he.latency_line(f'{c or "camera"}', entry['per_camera'][c]['latency']))
        print('  ' + he.summary_line('house, no gate', entry['open']))
        print('  ' + he.summary_line(f'house, {args.gate} gate', entry[args.gate]))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1, default=str), encoding='utf-8')
    return 0
