"""Recordings: ``movrec make-bag``, ``movrec import-csv``, ``movrec bag info`` and ``movrec bag validate``.

``make-bag`` synthesises a skeleton bag from 2-D demonstrations (see
:mod:`movement_synthesis.synth`) with its ground-truth tags; ``make-bag --bundled``
regenerates the bags shipped in ``bags/`` (identically: fixed seeds).

``import-csv`` turns a Kinect skeleton CSV export into a bag (the format: :mod:`movement_common.bags.kinect_csv`).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from movement_common.bags import (
    DEFAULT_TOPIC,
    SKELETON_TYPE,
    STORAGES,
    BagError,
    BagInfo,
    SkeletonBagReader,
    SkeletonBagWriter,
    bag_info,
    check_topic_name,
    find_tag_file,
)
from movement_common.bags.kinect_csv import TIME_UNITS, read_kinect_csv
from movement_common.datasets import load_data, select_data
from movement_common.layouts import KINECT_V1, KINECT_V2, LAYOUTS, Layout
from movement_common.tags import Tag, check_tags_within, is_letter_label, read_tags, tags_to_csv, tags_to_xml
from movement_common.trajectory import Sample
from movement_synthesis.house_synth import TRUTH_FILE
from movement_synthesis.scene import HOUSE_FRAME

from ..cli import CommandError
from ..real_formats import UNITS

REPO_BAGS = Path(__file__).resolve().parents[4] / 'bags'
SYNTH_NOTE = ('SYNTHESISED, not a real Kinect recording: LASA Handwriting Dataset human demonstrations '
              '(tablet handwriting) written in the air by a simulated person on a simulated Kinect skeleton.')


@dataclass(frozen=True)
class BundledBag:
    """One bag of ``bags/``: what goes in it and its seed."""

    name: str
    split: str
    seed: int
    select: int = 0
    description: str = ''


BUNDLED = (
    BundledBag('lasa_demo', 'test', 4, description='LASA test demonstrations 4-7 of all 30 shapes (120 letters), '
                                                   'the letters the default models never saw'),
    BundledBag('lasa_train', 'train', 1, description='LASA training demonstrations 1-3 of all 30 shapes '
                                                     '(90 letters)'),
    BundledBag('lasa_short', 'test', 10, select=10,
               description='10 letters of 10 different shapes from the LASA test demonstrations, for end-to-end '
                           'tests of the graph'),
)



BAD_FILES_GO_ON = ' A bad file is one line and the import goes on; the exit status is then 1.'


def _import_parser(sub, name: str, *, help: str, description: str, inputs: str, out: str, func,
                   metavar: str = 'PATH'):
    """An ``import-*`` sub-command for annotated real recordings, with the arguments every one of them takes:
    the input files or folders, ``--out``, where the annotations go, the bags' storage and topic, ``--force``.
    Returns the parser for the format's own options."""
    p = sub.add_parser(name, help=help, description=description + BAD_FILES_GO_ON)
    p.add_argument('paths', nargs='+', metavar=metavar, help=inputs)
    p.add_argument('--out', required=True, help=out)
    p.add_argument('--annotations', default='tags', choices=('tags', 'truth', 'none'),
                   help='where the annotated actions go: tags (tags.xml/tags.csv: a person\'s tags, kept by '
                        'autotag), truth (truth.xml, apart: to measure autotag against) or none')
    p.add_argument('--storage', default='mcap', choices=STORAGES)
    p.add_argument('--topic', default=DEFAULT_TOPIC)
    p.add_argument('--force', action='store_true', help='replace existing bags')
    p.set_defaults(func=func)
    return p


def register(sub) -> None:
    p = sub.add_parser('make-bag', help='synthesise a Kinect skeleton bag (with ground-truth tags) from letters',
                       description='A simulated person writes each demonstration in the air in front of a '
                                   'simulated Kinect; writes the bag and its tags (tags.xml, tags.csv) inside it.')
    p.add_argument('--data', help='"lasa" or a directory of <label>/<name>.csv files')
    p.add_argument('--split', default=None, choices=('train', 'test', 'all'),
                   help='default: the test part of a split the data carry (LASA demos 4-7, test/, split.json), '
                        'else a directory whole; train/test on a plain directory: a seeded per-class split')
    p.add_argument('--select', type=int, default=0, metavar='N',
                   help='only N letters, one per shape as far as possible (seeded); 0 = all')
    p.add_argument('--out', help='bag directory to write, e.g. bags/NAME')
    p.add_argument('--storage', default='mcap', choices=STORAGES)
    p.add_argument('--layout', default='kinect_v1', choices=sorted(LAYOUTS))
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--topic', default=DEFAULT_TOPIC)
    p.add_argument('--force', action='store_true', help='replace an existing bag')
    p.add_argument('--scene', choices=sorted(SCENES),
                   help='a house scene instead of one person: everyday (letters + as many everyday non-letter '
                        'movements, evaluation ranges), everyday_tune (the same with the tuning ranges), people '
                        '(several people, two writing at once, people walking in and out), two_cameras (one '
                        'writer seen by two cameras: one bag per camera, cameras.yaml and house.yaml in --out), '
                        'shared_view (two writers at once seen by three cameras at seeded angles), rooms '
                        '(13 rooms, one camera and one writer each, all body 1, writing at overlapping times), novel '
                        '(letters and as many shapes outside the vocabulary, movement_synthesis.novel_shapes or '
                        '--novel, tagged _other:novel_<family>: the open-set scene)')
    p.add_argument('--novel', metavar='LOGS',
                   help='with --scene novel: the shapes outside the vocabulary come from other people\'s gesture '
                        'logs (a directory or .zip of $1-style XML, movrec/gesture_logs.py), a seeded choice, '
                        'instead of generated ones')
    p.add_argument('--bundled', action='store_true',
                   help=f'regenerate the bundled bags ({", ".join(b.name for b in BUNDLED)}) identically')
    p.add_argument('--bags-dir', default=str(REPO_BAGS), help='where --bundled writes (default: the repo\'s bags/)')
    p.set_defaults(func=run_make_bag)

    p = sub.add_parser('import-csv', help='import a Kinect v1/v2 skeleton CSV export into a bag',
                       description='Columns: timestamp, then x,y,z,state per joint in SDK order (20 joints = '
                                   'Kinect v1, 25 = Kinect v2); metres; state 0/1/2 = not tracked/inferred/tracked.')
    p.add_argument('csv', help='the CSV export')
    p.add_argument('--out', required=True, help='bag directory to write')
    p.add_argument('--layout', default='auto', choices=('auto', KINECT_V1.name, KINECT_V2.name),
                   help='auto: from the number of columns')
    p.add_argument('--time-unit', default='auto', choices=['auto', *sorted(TIME_UNITS)],
                   help='unit of the timestamp column; auto (default): guessed from the frame spacing and the '
                        'magnitude, or refused with the reason')
    p.add_argument('--body-id', type=int, default=1)
    p.add_argument('--frame-id', default='', help='camera frame (default: the layout\'s)')
    p.add_argument('--tags', help='a tag file (.xml or .csv, sensor-time seconds) to store with the bag')
    p.add_argument('--storage', default='mcap', choices=STORAGES)
    p.add_argument('--topic', default=DEFAULT_TOPIC)
    p.add_argument('--force', action='store_true', help='replace an existing bag')
    p.set_defaults(func=run_import_csv)

    p = _import_parser(sub, 'import-utkinect', func=run_import_utkinect,
                       help='import UTKinect-Action3D skeleton sequences (with their actions) into bags',
                       description='Each joints_sXX_eYY.txt (Kinect v1, frame numbers of the 30 Hz depth stream) '
                                   'becomes the bag OUT/sXX_eYY with its annotated actions as tags (from '
                                   'actionLabel.txt beside the files, or --labels).',
                       inputs='joints_sXX_eYY.txt files or folders holding them',
                       out='folder for the bags (one per sequence)')
    p.add_argument('--labels', help='actionLabel.txt (default: the one beside each file, if any)')

    _import_parser(sub, 'import-msr-action3d', func=run_import_msr_action3d,
                   help='import MSR Action3D skeleton clips (one action each) into bags',
                   description='Each aXX_sYY_eZZ_skeleton3D.txt (real-world coordinates, 20 joints, 15 Hz) becomes '
                               'the bag OUT/aXX_sYY_eZZ as Kinect v1 frames, the whole clip one tag named after its '
                               'action.',
                   inputs='aXX_sYY_eZZ_skeleton3D.txt files or folders holding them',
                   out='folder for the bags (one per clip)')

    p = _import_parser(sub, 'import-pku-mmd', func=run_import_pku_mmd,
                       help='import PKU-MMD skeleton recordings (Kinect v2, with their actions) into bags',
                       description='Each PKU_Skeleton_Renew/NNNN-V.txt (Kinect v2, two bodies, 30 Hz) becomes the '
                                   'bag OUT/NNNN-V with its annotated actions as tags, from the label file of the same '
                                   'name in --labels (default: a Train_Label_PKU_final folder beside the skeleton '
                                   'folder, or in a Label folder beside its parent, as the set unpacks).',
                       inputs='NNNN-V.txt skeleton files or folders holding them',
                       out='folder for the bags (one per recording)')
    p.add_argument('--labels', metavar='DIR', help='the folder of label files (Train_Label_PKU_final)')

    p = _import_parser(sub, 'import-mocap-csv', func=run_import_mocap, metavar='CSV',
                       help='import motion-capture joint-position CSVs (CMU, SFU, Berkeley MHAD conversions) into '
                            'bags',
                       description='Columns time (s), then <joint>.x,.y,.z (y up); a joint map config.json says '
                                   'which columns are which joints. Each CSV (.csv or .csv.gz) becomes the bag '
                                   'OUT/<name> with one tag over the whole recording (the action it holds).',
                       inputs='joint-position CSV files (.csv or .csv.gz)', out='folder for the bags (one per file)')
    p.add_argument('--config', required=True, help='joint map (JSON: Joints: {Name: {x-column, y-column, z-column}})')
    p.add_argument('--unit', default='cm', choices=sorted(UNITS), help='unit of the coordinates (default cm)')
    p.add_argument('--rate', type=float, default=30.0,
                   help='keep frames at most this often, Hz (default 30, a Kinect\'s; 0 = every frame)')
    p.add_argument('--label', default='', help='the action\'s label (default: the file name)')

    p = sub.add_parser('bag', help='inspect recordings: bag info, bag validate',
                       description='Inspect and check skeleton bags (mcap or sqlite3).')
    bag_sub = p.add_subparsers(dest='bag_command', metavar='ACTION')
    bag_sub.required = True
    q = bag_sub.add_parser('info', help='what ros2 bag info prints, plus rates and the tag summary')
    q.add_argument('bag')
    q.add_argument('--tags', help='tag file (default: tags.xml or tags.csv inside the bag)')
    q.set_defaults(func=run_info)
    q = bag_sub.add_parser('validate', help='check that a bag is usable by the graph')
    q.add_argument('bag')
    q.add_argument('--tags', help='tag file (default: tags.xml or tags.csv inside the bag)')
    q.add_argument('--topic', action='append', help='skeleton topic(s) to check (default: all found)')
    q.set_defaults(func=run_validate)


# --- make-bag ---------------------------------------------------------------------------------------------

def select_samples(samples: Sequence[Sample], n: int, seed: int) -> list[Sample]:
    """``n`` samples, one per label in a seeded label order, cycling through the labels when ``n`` exceeds
    them (a label's letters are not repeated until all of its letters were used)."""
    if not samples:
        return []
    rng = np.random.default_rng(seed)
    by_label: dict[str, list[int]] = {}
    for k, s in enumerate(samples):
        by_label.setdefault(s.label, []).append(k)
    labels = [sorted(by_label)[int(k)] for k in rng.permutation(len(by_label))]
    left = {label: list(group) for label, group in by_label.items()}
    out: list[Sample] = []
    while len(out) < n:
        for label in labels:
            if len(out) >= n:
                break
            if not left[label]:
                left[label] = list(by_label[label])
            out.append(samples[left[label].pop(int(rng.integers(len(left[label]))))])
    return out


def make_bag(samples: Sequence[Sample], out: Path, *, layout: Layout, seed: int, storage: str = 'mcap',
             topic: str = DEFAULT_TOPIC, force: bool = False, source: str = '', description: str = '') -> tuple:
    """Synthesise and write one bag with tags.xml, tags.csv and README.md inside; return (recording, info)."""
    from movement_synthesis.synth import synthesize

    writer = SkeletonBagWriter(out, storage=storage, topic=topic, overwrite=force)  # checks --out first
    rec = synthesize(samples, layout=layout, seed=seed)
    custom = {
        'movrec.synthesised': 'true',
        'movrec.note': SYNTH_NOTE,
        'movrec.source': source,
        'movrec.layout': layout.name,
        'movrec.seed': str(seed),
        'movrec.letters': str(len(rec.tags)),
        'movrec.tags': 'tags.xml and tags.csv in this directory: one tag per letter, sensor-time seconds',
        'movrec.generator': 'movrec make-bag (movement_synthesis.synth)',
    }
    writer.custom_data = custom
    with writer:
        for frame in rec.frames:
            writer.write(frame)
        writer.add_file('tags.xml', tags_to_xml(rec.tags))
        writer.add_file('tags.csv', tags_to_csv(rec.tags))
        writer.add_file('README.md', _bag_readme(out.name, rec, source, description, storage, topic))
    return rec, bag_info(out, scan=False)


def _bag_readme(name: str, rec, source: str, description: str, storage: str, topic: str) -> str:
    labels = sorted({t.label for t in rec.tags})
    return (f'# {name}\n\n**{SYNTH_NOTE}**\n\n'
            f'{description + chr(10) + chr(10) if description else ""}'
            f'- source: {source}\n- letters: {len(rec.tags)} ({len(labels)} shapes)\n'
            f'- skeleton: `{topic}`, `{SKELETON_TYPE}`, layout `{rec.layout.name}`, 30 Hz, storage {storage}\n'
            f'- seed: {rec.seed}; regenerate with `movrec make-bag` (see bags/README.md)\n'
            f'- ground truth: `tags.xml` (Autotag-style) and `tags.csv`, one tag per letter covering exactly its '
            f'writing period, times in sensor-time seconds (the messages\' header.stamp)\n')


@dataclass(frozen=True)
class BundledScene:
    """One house-scene bag of ``bags/``: the scene, its letters (a seeded selection of LASA tests) and seed."""

    name: str
    scene: str
    seed: int
    select: int
    description: str


BUNDLED_SCENES = (
    BundledScene('house_everyday', 'everyday', 21, 40,
                 '40 LASA test letters and 40 everyday movements that are not letters (evaluation ranges), '
                 'one person, one camera'),
    BundledScene('house_people', 'people', 22, 16,
                 'four people: an idle bystander (body 1), the writer (body 2), a second writer who walks in and '
                 'writes at the same time (body 3), a passer-by doing everyday things (body 4); 16 LASA test letters'),
    BundledScene('house_two_cameras', 'two_cameras', 23, 10,
                 'one writer seen by two cameras (cam_front, cam_side), 10 LASA test letters; one bag per camera'),
)


def build_scene(name: str, samples: Sequence[Sample], seed: int, novel: Sequence[Sample] | None = None):
    """The :mod:`movement_synthesis.scene` scene ``name`` for these letters (``novel``: the shapes outside the
    vocabulary of the ``novel`` scene; default generated)."""
    from movement_synthesis import scene
    from movement_synthesis.novel_shapes import novel_movements

    n = len(samples)
    return {'everyday': lambda: scene.everyday_scene(samples, n, 'test', seed),
            'everyday_tune': lambda: scene.everyday_scene(samples, n, 'tune', seed),
            'people': lambda: scene.people_scene(samples, seed),
            'two_cameras': lambda: scene.two_camera_scene(samples, 0, seed),
            'shared_view': lambda: scene.shared_view_scene(samples, 0, seed),
            'rooms': lambda: scene.rooms_scene(samples, 13, seed),
            'novel': lambda: scene.everyday_scene([*samples, *novel_movements(n, seed, novel)], 0, 'test', seed),
            }[name]()


SCENES = ('everyday', 'everyday_tune', 'people', 'two_cameras', 'shared_view', 'rooms', 'novel')


def write_scene(sc, out: Path, *, name: str, source: str, description: str, storage: str = 'mcap',
                topic: str = DEFAULT_TOPIC, force: bool = False) -> list[Path]:
    """One bag per camera (``out`` itself for a lone unnamed camera, else ``out/<camera>``) and, for several
    cameras, ``out/cameras.yaml`` with every camera's extrinsics in the house frame."""
    written = []
    several = len(sc.cameras) > 1
    if several:
        if out.exists() and not force and any(out.iterdir()):
            raise CommandError(f'{out}: exists already (use --force to replace it)')
        out.mkdir(parents=True, exist_ok=True)
    for cam in sc.cameras:
        rec = sc.recordings[cam.name]
        path = out / cam.name if several else out
        bodies = sc.bodies[cam.name]
        custom = {
            'movrec.synthesised': 'true', 'movrec.note': SYNTH_NOTE, 'movrec.source': source,
            'movrec.layout': rec.layout.name, 'movrec.seed': str(sc.seed), 'movrec.scene': name,
            'movrec.camera': cam.name, 'movrec.camera_pose': json.dumps(cam.extrinsics(), sort_keys=True),
            'movrec.bodies': json.dumps({str(b): a for b, (a, _, _) in sorted(bodies.items())}, sort_keys=True),
            'movrec.letters': str(sum(is_letter_label(t.label) for t in rec.tags)),
            'movrec.tags': 'tags.xml and tags.csv in this directory: one tag per letter and per everyday movement '
                           '(label _other:<kind>), sensor-time seconds; source names actor and body',
            'movrec.generator': 'movrec make-bag --scene (movement_synthesis.scene)',
        }
        with SkeletonBagWriter(path, storage=storage, topic=topic, custom_data=custom, overwrite=force) as writer:
            for frame in rec.frames:
                writer.write(frame)
            writer.add_file('tags.xml', tags_to_xml(rec.tags))
            writer.add_file('tags.csv', tags_to_csv(rec.tags))
            writer.add_file('README.md', _scene_readme(path.name, sc, cam, description, storage, topic))
        written.append(path)
    if several:
        lines = [f'# Camera poses of {out.name} (synthesised scene), frame {HOUSE_FRAME!r}: REP-103, z up, metres.',
                 '# rotation_xyzw: orientation of frame_id (the layout\'s camera axes) in the house frame.',
                 'cameras:']
        for cam in sc.cameras:
            e = cam.extrinsics()
            lines += [f'  {cam.name}:', f'    bag: {cam.name}'] + [f'    {k}: {json.dumps(v)}' for k, v in e.items()]
        (out / 'cameras.yaml').write_text('\n'.join(lines) + '\n', encoding='utf-8')
        if sc.house is not None:
            from movement_common.house import write_house

            write_house(out / 'house.yaml', sc.house, f'House model of {out.name} (synthesised scene; '
                        'movement_common/house.py): rooms, camera poses, shared views.')
        (out / 'README.md').write_text(f'# {out.name}\n\n**{SYNTH_NOTE}**\n\n{description}\n\n'
                                       f'One rosbag2 directory per camera ({", ".join(c.name for c in sc.cameras)}), '
                                       'one sensor clock; `cameras.yaml`: the extrinsics. Regenerate with '
                                       '`bash bags/regenerate.sh` (see bags/README.md).\n', encoding='utf-8')
    return written


def _scene_readme(name: str, sc, cam, description: str, storage: str, topic: str) -> str:
    rec = sc.recordings[cam.name]
    n_letters = sum(is_letter_label(t.label) for t in rec.tags)
    bodies = ', '.join(f'{b} = {a}' for b, (a, _, _) in sorted(sc.bodies[cam.name].items()))
    return (f'# {name}\n\n**{SYNTH_NOTE}**\n\n{description}\n\n'
            f'- camera: `{cam.name or "front"}`, frame `{cam.frame_id}`, pose in `house`: {cam.extrinsics()}\n'
            f'- bodies (tracker id = actor): {bodies}\n'
            f'- tags: {n_letters} letters, {len(rec.tags) - n_letters} everyday movements (label `_other:<kind>`)\n'
            f'- skeleton: `{topic}`, `{SKELETON_TYPE}`, layout `{rec.layout.name}`, 30 Hz, storage {storage}\n'
            f'- seed: {sc.seed}; regenerate with `movrec make-bag --scene` (see bags/README.md)\n')


def make_scene_bag(scene_name: str, samples: Sequence[Sample], out: Path, seed: int, *, storage: str = 'mcap',
                   topic: str = DEFAULT_TOPIC, force: bool = False, source: str = '', description: str = '',
                   novel: Sequence[Sample] | None = None) -> None:
    sc = build_scene(scene_name, samples, seed, novel)
    paths = write_scene(sc, out, name=scene_name, source=source, description=description, storage=storage,
                        topic=topic, force=force)
    for cam, path in zip(sc.cameras, paths, strict=True):
        info = bag_info(path, scan=False)
        rec = sc.recordings[cam.name]
        print(f'wrote {path}: {len(rec.tags)} tags, {len(sc.bodies[cam.name])} bodies, {len(rec.frames)} skeletons, '
              f'{info.duration_ns * 1e-9:.1f} s, {_size(info.size_bytes)}')


def run_make_bag(args: argparse.Namespace) -> int:
    if args.bundled:
        if args.data or args.out:
            raise CommandError('--bundled writes the bundled bags; do not combine it with --data or --out')
        return regenerate_bundled(Path(args.bags_dir), storage=args.storage)
    if not args.data or not args.out:
        raise CommandError('make-bag needs --data and --out (or --bundled)')
    if args.select < 0:
        raise CommandError('--select must be 0 or more')
    check_topic_name(args.topic)
    SkeletonBagWriter(args.out, storage=args.storage, topic=args.topic, overwrite=args.force)  # --out, up front
    choice = select_data(args.data, args.split, role='test', seed=args.seed)
    print(choice.summary(args.data), flush=True)
    samples, args.split = choice.samples, choice.split
    if args.select:
        samples = select_samples(samples, args.select, args.seed)
    _check_2d(samples)
    source = f'{"LASA Handwriting Dataset" if args.data == "lasa" else args.data} ({args.split} split)'
    out = Path(args.out)
    if args.novel and args.scene != 'novel':
        raise CommandError('--novel goes with --scene novel')
    if args.scene:
        novel = None
        if args.novel:
            from ..gesture_logs import load_gesture_logs

            novel = load_gesture_logs(args.novel)   # a bad file: one line naming it (GestureLogError)
            source += f' and other people\'s gestures ({Path(args.novel).name}, movrec/gesture_logs.py)'
        make_scene_bag(args.scene, samples, out, args.seed, storage=args.storage, topic=args.topic, force=args.force,
                       source=source, novel=novel)
        return 0
    rec, info = make_bag(samples, out, layout=LAYOUTS[args.layout], seed=args.seed, storage=args.storage,
                         topic=args.topic, force=args.force, source=source)
    _report_written(out, rec, info)
    return 0


def _check_2d(samples: Sequence[Sample]) -> None:
    for s in samples:
        if s.dims < 2:
            raise CommandError(f'{s.source}: {s.dims}-D trajectory; make-bag needs 2-D letters (x, y)')


def _report_written(out: Path, rec, info: BagInfo) -> None:
    dropped = rec.n_frames_total - len(rec.frames)
    print(f'wrote {out}: {len(rec.tags)} letters, {len(rec.frames)} frames ({dropped} dropped), '
          f'{info.duration_ns * 1e-9:.1f} s, {_size(info.size_bytes)}; tags.xml, tags.csv')


def regenerate_bundled(bags_dir: Path, storage: str = 'mcap') -> int:
    """Write every bag of :data:`BUNDLED` into ``bags_dir`` (replacing old ones)."""
    for spec in BUNDLED:
        samples = load_data('lasa', spec.split)
        if spec.select:
            samples = select_samples(samples, spec.select, spec.seed)
        out = bags_dir / spec.name
        rec, info = make_bag(samples, out, layout=KINECT_V1, seed=spec.seed, storage=storage, force=True,
                             source=f'LASA Handwriting Dataset ({spec.split} split)', description=spec.description)
        _report_written(out, rec, info)
    for spec in BUNDLED_SCENES:
        samples = select_samples(load_data('lasa', 'test'), spec.select, spec.seed)
        make_scene_bag(spec.scene, samples, bags_dir / spec.name, spec.seed, storage=storage, force=True,
                       source='LASA Handwriting Dataset (test split) and movement_synthesis.everyday',
                       description=spec.description)
    return 0


# --- import-csv -------------------------------------------------------------------------------------------

def run_import_csv(args: argparse.Namespace) -> int:
    path = Path(args.csv)
    check_topic_name(args.topic)
    SkeletonBagWriter(args.out, storage=args.storage, topic=args.topic, overwrite=args.force)  # --out, up front
    frames = read_kinect_csv(path, args.layout, args.time_unit, args.body_id, args.frame_id)
    tags: list[Tag] = []
    if args.tags:
        tags = read_tags(args.tags)
        check_tags_within(tags, frames[0].stamp_s, frames[-1].stamp_s, str(args.tags))
    out = Path(args.out)
    custom = {'movrec.synthesised': 'false', 'movrec.source': f'imported from {path.name} (movrec import-csv)',
              'movrec.layout': frames[0].layout.name}
    with SkeletonBagWriter(out, storage=args.storage, topic=args.topic, custom_data=custom,
                           overwrite=args.force) as writer:
        for frame in frames:
            writer.write(frame)
        if tags:
            writer.add_file('tags.xml', tags_to_xml(tags))
            writer.add_file('tags.csv', tags_to_csv(tags))
    info = bag_info(out, scan=False)
    print(f'wrote {out}: {len(frames)} {frames[0].layout.name} frames, {info.duration_ns * 1e-9:.2f} s, '
          f'{_size(info.size_bytes)}{f"; {len(tags)} tags" if tags else ""}')
    return 0


def _write_imported(rec, out: Path, args: argparse.Namespace, source: str) -> str:
    """One imported recording as a bag with its tags; the line to print."""
    custom = {'movrec.synthesised': 'false', 'movrec.source': source, 'movrec.layout': rec.frames[0].layout.name}
    if getattr(rec, 'person', ''):  # who performed it: the tag export groups by person (movrec.tagging.export)
        custom['movrec.person'] = rec.person
    with SkeletonBagWriter(out, storage=args.storage, topic=args.topic, custom_data=custom,
                           overwrite=args.force) as writer:
        for frame in rec.frames:
            writer.write(frame)
        if rec.tags and args.annotations == 'tags':
            writer.add_file('tags.xml', tags_to_xml(rec.tags))
            writer.add_file('tags.csv', tags_to_csv(rec.tags))
        elif rec.tags and args.annotations == 'truth':
            writer.add_file(TRUTH_FILE, tags_to_xml(rec.tags))
    span = rec.frames[-1].stamp_s - rec.frames[0].stamp_s
    notes = f' ({"; ".join(rec.notes)})' if rec.notes else ''
    return f'wrote {out}: {len(rec.frames)} frames, {span:.1f} s, {len(rec.tags)} tags{notes}'


def _import_each(items: Sequence[tuple[Path, object]], convert) -> int:
    """Convert every input; a bad one is one ``failed:`` line and the rest go on. Exit status 1 if any failed."""
    failed = 0
    for path, item in items:
        try:
            print(convert(path, item), flush=True)
        except (BagError, OSError, ValueError) as exc:
            failed += 1
            print(f'failed: {exc if str(path) in str(exc) else f"{path}: {exc}"}', file=sys.stderr, flush=True)
    return 1 if failed or not items else 0


def _input_files(paths: Sequence[str], pattern: str, what: str) -> tuple[list[Path], int]:
    """The files given and those matching ``pattern`` in the folders given; a folder without any is one
    ``failed:`` line (counted: the second value)."""
    files: list[Path] = []
    empty = 0
    for p in map(Path, paths):
        found = sorted(p.glob(pattern)) if p.is_dir() else [p]
        if not found:
            empty += 1
            print(f'failed: {p}: no {what} files', file=sys.stderr)
        files += found
    return files, empty


def run_import_utkinect(args: argparse.Namespace) -> int:
    from ..real_formats import UTKINECT_NAME, read_utkinect, read_utkinect_labels

    check_topic_name(args.topic)
    files, empty = _input_files(args.paths, 'joints_s*_e*.txt', 'joints_sXX_eYY.txt')
    label_cache: dict[Path, dict | None] = {}

    def labels_for(f: Path) -> dict | None:
        src = Path(args.labels) if args.labels else f.with_name('actionLabel.txt')
        if src not in label_cache:
            label_cache[src] = read_utkinect_labels(src) if (args.labels or src.exists()) else None
        return label_cache[src]

    def convert(f: Path, _item: object) -> str:
        rec = read_utkinect(f, labels_for(f))
        m = UTKINECT_NAME.search(f.name)
        return _write_imported(rec, Path(args.out) / (m.group(1) if m else f.stem), args,
                               f'UTKinect-Action3D {f.name} (movrec import-utkinect)')

    return max(_import_each([(f, None) for f in files], convert), 1 if empty else 0)


def run_import_msr_action3d(args: argparse.Namespace) -> int:
    from ..real_formats import read_msr_action3d

    check_topic_name(args.topic)
    files, empty = _input_files(args.paths, 'a*_s*_e*_skeleton3D.txt', 'aXX_sYY_eZZ_skeleton3D.txt')

    def convert(f: Path, _item: object) -> str:
        rec = read_msr_action3d(f)
        return _write_imported(rec, Path(args.out) / rec.name, args,
                               f'MSR Action3D {f.name} (movrec import-msr-action3d)')

    return max(_import_each([(f, None) for f in files], convert), 1 if empty else 0)


PKU_LABEL_DIR = 'Train_Label_PKU_final'


def pku_label_file(skeleton: Path, labels_dir: str | None) -> Path | None:
    """The label file of a PKU-MMD skeleton file: in ``labels_dir``, else in the folders the set unpacks to
    (``<parent>/Train_Label_PKU_final``, ``<grandparent>/Label/Train_Label_PKU_final``); None when none is."""
    if labels_dir:
        return Path(labels_dir) / skeleton.name
    here = skeleton.resolve().parent
    for folder in (here.parent / PKU_LABEL_DIR, here.parent.parent / 'Label' / PKU_LABEL_DIR):
        if (folder / skeleton.name).is_file():
            return folder / skeleton.name
    return None


def run_import_pku_mmd(args: argparse.Namespace) -> int:
    from ..real_formats import read_pku_mmd, read_pku_mmd_labels

    check_topic_name(args.topic)
    if args.labels and not Path(args.labels).is_dir():
        raise CommandError(f'--labels {args.labels}: not a folder')
    files, empty = _input_files(args.paths, '*-[LMR].txt', 'NNNN-V.txt')

    def convert(f: Path, _item: object) -> str:
        src = pku_label_file(f, args.labels)
        labels = read_pku_mmd_labels(src) if src is not None else None
        rec = read_pku_mmd(f, labels)
        if src is None:
            rec.notes.append('no label file: no actions')
        return _write_imported(rec, Path(args.out) / rec.name, args, f'PKU-MMD {f.name} (movrec import-pku-mmd)')

    return max(_import_each([(f, None) for f in files], convert), 1 if empty else 0)


def run_import_mocap(args: argparse.Namespace) -> int:
    from ..real_formats import read_joint_map, read_mocap_csv

    check_topic_name(args.topic)
    if args.rate < 0:
        raise CommandError('--rate must be 0 (every frame) or more')
    joint_map = read_joint_map(Path(args.config))

    def convert(f: Path, _item: object) -> str:
        rec = read_mocap_csv(f, joint_map, args.unit, args.label, args.rate)
        return _write_imported(rec, Path(args.out) / rec.name, args, f'{f.name} (movrec import-mocap-csv)')

    return _import_each([(Path(p), None) for p in args.paths], convert)


# --- bag info / validate ----------------------------------------------------------------------------------

def _size(n: int) -> str:
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if n < 1024 or unit == 'GiB':
            return f'{n:.1f} {unit}' if unit != 'B' else f'{n} B'
        n /= 1024
    return f'{n} B'


def _when(ns: int) -> str:
    sec, nsec = divmod(ns, 1_000_000_000)
    dt = datetime.fromtimestamp(sec, tz=UTC)
    return f'{dt.strftime("%b %e %Y %H:%M:%S")}.{nsec:09d} ({sec}.{nsec:09d})'


def _tag_path(bag: Path, explicit: str | None) -> Path | None:
    return Path(explicit) if explicit else find_tag_file(bag)


def format_info(info: BagInfo) -> list[str]:
    """The lines of ``ros2 bag info`` (rosbag2 Jazzy layout), with the rate of each topic added."""
    lines = [f'Files:             {", ".join(name for name, _ in info.files)}',
             f'Bag size:          {_size(info.size_bytes)}',
             f'Storage id:        {info.storage}',
             f'ROS Distro:        {info.ros_distro or "unknown"}',
             f'Duration:          {info.duration_ns * 1e-9:.9f}s']
    if info.message_count:
        lines += [f'Start:             {_when(info.start_ns)}', f'End:               {_when(info.end_ns)}']
    lines.append(f'Messages:          {info.message_count}')
    if info.compression:
        lines.append(f'Compression:       {info.compression}')
    for k, t in enumerate(info.topics):
        lead = 'Topic information: ' if k == 0 else ' ' * 19
        rate = f' | Rate: {t.rate_hz:.2f} Hz' if t.count > 1 else ''
        if t.median_interval_s:
            rate += f' (median interval {1000 * t.median_interval_s:.1f} ms)'
        lines.append(f'{lead}Topic: {t.name} | Type: {t.msgtype} | Count: {t.count} | '
                     f'Serialization Format: {t.serialization_format}{rate}')
    if not info.topics:
        lines.append('Topic information: ')
    for k, (key, value) in enumerate(sorted(info.custom_data.items())):
        lines.append(f'{"Custom data:       " if k == 0 else " " * 19}{key}: {value}')
    return lines


def tag_summary(tags: Sequence[Tag], path: Path, info: BagInfo | None = None) -> list[str]:
    labels = sorted({t.label for t in tags})
    lines = [f'Tags:              {len(tags)} in {path} ({len(labels)} labels)']
    if tags:
        total = sum(t.duration_s for t in tags)
        lines.append(f'                   movement {total:.1f} s in all, {total / len(tags):.2f} s mean '
                     f'({min(t.duration_s for t in tags):.2f}-{max(t.duration_s for t in tags):.2f} s)')
        first = tags[0]
        offset = f' (+{first.start_s - info.start_ns * 1e-9:.3f} s)' if info and info.message_count else ''
        lines.append(f'                   first: {first.label} {first.start_s:.6f}-{first.end_s:.6f}{offset}')
        counts = {label: sum(t.label == label for t in tags) for label in labels}
        shown = ', '.join(f'{label} {n}' for label, n in list(counts.items())[:8])
        lines.append(f'                   per label: {shown}{", ..." if len(counts) > 8 else ""}')
    return lines


def run_info(args: argparse.Namespace) -> int:
    bag = Path(args.bag)
    info = bag_info(bag)
    for line in format_info(info):
        print(line)
    skeleton = [t for t in info.topics if t.msgtype == SKELETON_TYPE or t.name.endswith('body_tracking_data')]
    if skeleton:
        with SkeletonBagReader(bag, topics=[t.name for t in skeleton], check=False) as reader:
            first = next(iter(reader.frames()), None)
        if first is not None:
            print(f'Skeleton:          {first.layout.name} ({first.layout.n_joints} joints) on {first.topic}, '
                  f'frame {first.frame_id}')
    tag_path = _tag_path(bag, args.tags)
    if tag_path is None:
        print('Tags:              none (no tags.xml or tags.csv in the bag)')
        return 0
    tags = read_tags(tag_path)
    for line in tag_summary(tags, tag_path, info):
        print(line)
    if info.message_count:
        check_tags_within(tags, info.start_ns * 1e-9, info.end_ns * 1e-9, str(tag_path))
    return 0


def validate_bag(bag: Path, tags_file: str | None = None, topics: Sequence[str] | None = None) -> list[str]:
    """Check a bag as the graph will use it; return the report lines or raise :class:`BagError`/``TagError``."""
    info = bag_info(bag)
    frames = 0
    bodies: set[tuple[str, int]] = set()
    layouts: set[str] = set()
    first_ns = last_ns = None
    with SkeletonBagReader(bag, topics=topics) as reader:
        for frame in reader.frames():
            frames += 1
            bodies.add((frame.topic, frame.body_id))
            layouts.add(frame.layout.name)
            first_ns = frame.stamp_ns if first_ns is None else min(first_ns, frame.stamp_ns)
            last_ns = frame.stamp_ns if last_ns is None else max(last_ns, frame.stamp_ns)
        names = reader.topics
    if not frames:
        raise BagError(f'{bag}: the skeleton topic{"s" if len(names) > 1 else ""} {", ".join(names)} '
                       f'hold{"" if len(names) > 1 else "s"} no body')
    lines = [f'{bag}: {frames} skeleton frames ({", ".join(sorted(layouts))}) on {", ".join(names)}, bodies '
             f'{", ".join(str(b) for _, b in sorted(bodies))}, {(last_ns - first_ns) * 1e-9:.1f} s: '
             'joint counts, coordinates and stamps OK']
    tag_path = _tag_path(bag, tags_file)
    if tag_path is None:
        lines.append(f'{bag}: no tag file (tags.xml or tags.csv)')
        return lines
    tags = read_tags(tag_path)
    lo = min(info.start_ns, first_ns) * 1e-9
    hi = max(info.end_ns, last_ns) * 1e-9
    check_tags_within(tags, lo, hi, str(tag_path))
    if tags_file is None:
        other = bag / ('tags.csv' if tag_path.name == 'tags.xml' else 'tags.xml')
        if other.is_file() and read_tags(other) != tags:
            raise BagError(f'{other}: differs from {tag_path}')
    lines.append(f'{tag_path}: {len(tags)} tags, all inside the bag\'s time range')
    return lines


def run_validate(args: argparse.Namespace) -> int:
    for line in validate_bag(Path(args.bag), args.tags, args.topic):
        print(line)
    print('OK')
    return 0

