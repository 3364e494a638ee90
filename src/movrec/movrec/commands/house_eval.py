"""``movrec house-eval``: per camera and body the detector, both recognizers and the house's letter gate on
tagged bags, offline (the nodes' functions, no DDS): letters recognized, non-letters rejected, false letters."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from movement_common.bags import SkeletonBagReader, find_tag_file
from movement_common.fusion import OPEN_GATE, GateConfig
from movement_common.house import HouseError, HouseModel, load_house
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
    p.add_argument('--house', metavar='FILE',
                   help='house model YAML (rooms, camera poses, shared views; movement_common/house.py): only cameras '
                        'sharing a view, with bodies within its merge distance, are merged. Default: a directory\'s '
                        'own house.yaml (as make-bag --scene writes); "none" or no file: every camera is its own room')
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


def house_for(path: Path, house_file: str | None, cams: dict) -> tuple[HouseModel, str]:
    """The house model for a bag or directory (``--house``, else the directory's ``house.yaml``, else none) and
    a line saying which; a camera the file does not name is a warning (its own room)."""
    if house_file is None and path.is_dir() and (path / 'house.yaml').is_file():
        house_file = str(path / 'house.yaml')
    if house_file is None or house_file == 'none':
        return HouseModel.empty(), 'no house file (every camera its own room)'
    try:
        house = load_house(house_file)
    except HouseError as exc:
        raise CommandError(str(exc)) from None
    for cam in house.unknown(cams):
        print(f'movrec: warning: camera {cam or "(lone)"!r} is not in {house_file}: its own room, merged with nobody',
              file=sys.stderr)
    return house, f'house {house_file}'


def run(args: argparse.Namespace) -> int:
    from ..lab import house_analysis as he

    gate = OPEN_GATE if args.gate == 'open' else GateConfig()
    if args.min_confidence is not None:
        from dataclasses import replace
        gate = replace(gate, min_confidence=args.min_confidence)
    models = he.load_default_models()
    report = {'gate': gate.__dict__, 'bags': {}}
    for bag in args.bags:
        path = Path(bag)
        cams = load_cameras(path)
        house, where = house_for(path, args.house, cams)
        results = {c: he.recognize_camera(fr, c, models) for c, (fr, _) in cams.items()}
        entry = {'house': where}
        for name, g in (('open', OPEN_GATE), (args.gate, gate)):
            out = he.evaluate_scene(cams, models, g, results=results, house=house)
            entry[name] = out.house
            entry['per_camera'] = out.per_camera
        report['bags'][str(path)] = entry
        print(f'== {path}: {len(cams)} camera(s), {where}, bodies ' +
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
