"""Benchmark and evaluation of ``movrec autotag`` on synthesised house recordings.

``python -m movrec.lab.autotag_bench speed --work DIR``: hours of recording per second of the lean
reader + vectorised detection against the current per-frame path (the tag editor's
``load_recording`` + the node's loop frame by frame) on the same 1-hour bags (an Azure Kinect
MarkerArray bag with two bodies, a Kinect v2 Skeleton bag), and ``movrec autotag`` over a
folder of many bags with one process and with all cores. Prints a table and writes JSON.

``python -m movrec.lab.autotag_bench eval --work DIR``: a house tree (3 cameras, 2 bags each, two
people per bag, 20-60 s of idle between letters) holding the 120 canonical LASA test letters;
autotag with both default models; segment F1 against the generation tags (the matching rule
of ``replay-eval``: one to one, both boundaries within 0.3 s) and the accuracy of each
recognizer's suggestion on the matched movements, beside the graph's figure on lasa_demo.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from ..matching import match_tags
from ..tagging import autotagger as autotag
from ..tagging.editor.recording import Recording, run_detection


def _tree_samples(split: str = 'test'):
    from movement_common.datasets import load_lasa_split

    return load_lasa_split(split)


def _hour_bag(path: Path, azure: bool, bodies: int, seed: int) -> Path:
    from movement_synthesis.house_synth import write_house_bag

    if (path / 'metadata.yaml').is_file():
        return path
    samples = _tree_samples()
    rng = np.random.default_rng(seed)
    pick = [samples[int(k)] for k in rng.choice(len(samples), 20 * bodies, replace=False)]
    path.parent.mkdir(parents=True, exist_ok=True)
    write_house_bag(path, pick, bodies, seed, (150.0, 200.0), azure=azure)
    return path


def _timed(fn):
    """Result, wall seconds and CPU seconds of this process (the machine is shared: CPU time is per core)."""
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - wall, time.process_time() - cpu


def _per_frame_path(bag: Path, minutes: float):
    """The current per-frame path on the first ``minutes`` of ``bag``: every message deserialised by the bag
    reader (what the tag editor does for MarkerArray bags), the first body's arrays, the node's loop per frame."""
    from movement_common.bags import SkeletonBagReader, bag_info

    info = bag_info(bag, scan=False)
    stop = info.start_ns + int(minutes * 60e9)
    with SkeletonBagReader(bag) as reader:
        frames, body = [], None
        for f in reader.frames(stop_ns=stop):
            body = f.body_id if body is None else body
            if f.body_id == body:
                frames.append(f)
    t_ns = np.array([f.stamp_ns for f in frames], dtype=np.int64)
    rec = Recording(bag, frames[0].layout, t_ns, np.stack([f.common() for f in frames]),
                    np.stack([f.confidence for f in frames]), int(t_ns[0]), int(t_ns[-1]))
    return rec, run_detection(rec, {}, per_frame=True)


def speed(work: Path, jobs: int, folder_bags: int, per_frame_minutes: float, profile: str = 'actions') -> dict:
    from motion_detector.actions import body_joints
    from motion_detector.skeleton_input import detector_joints
    from movement_common.bags import bag_info, read_body_streams

    results: dict = {'machine_cores': os.cpu_count(), 'load_average_at_start': os.getloadavg(), 'bags': {},
                     'profile': profile}
    settings = autotag.Settings(profile=profile)
    wanted = body_joints if settings.config().signal == 'body' else detector_joints
    read_body_streams(Path(__file__).resolve().parents[3] / 'bags' / 'lasa_short')  # imports, typestore
    for name, azure, bodies in (('azure_2_bodies_1h', True, 2), ('kinect_v2_1h', False, 1)):
        bag = _hour_bag(work / name, azure, bodies, seed=7 if azure else 8)
        info = bag_info(bag, scan=False)
        hours = info.duration_ns * 1e-9 / 3600
        streams, read_s, read_cpu = _timed(lambda bag=bag: read_body_streams(bag, joints=wanted))
        moves, detect_s, detect_cpu = _timed(lambda streams=streams: [autotag.detect_body(s, settings)[0]
                                                                      for s in streams])
        new_s, new_cpu = read_s + detect_s, read_cpu + detect_cpu
        row = {'hours': hours, 'bodies': len(streams), 'size_mb': info.size_bytes / 1e6,
               'movements': sum(len(m) for m in moves), 'lean_read_s': read_s, 'vectorised_detect_s': detect_s,
               'new_wall_s': new_s, 'new_cpu_s': new_cpu, 'new_x_real_time_wall': hours * 3600 / new_s,
               'new_x_real_time_cpu': hours * 3600 / new_cpu, 'new_hours_per_cpu_s': hours / new_cpu,
               'lean_read_cpu_s': read_cpu, 'vectorised_detect_cpu_s': detect_cpu, 'load_average': os.getloadavg()}
        if per_frame_minutes > 0:
            (rec, det), pf_s, pf_cpu = _timed(lambda bag=bag: _per_frame_path(bag, per_frame_minutes))
            pf_hours = (rec.t_ns[-1] - rec.t_ns[0]) * 1e-9 / 3600
            first = [(m.start, m.end) for m in moves[0] if m.end <= rec.t_ns[-1] * 1e-9 - 15]
            row.update({'per_frame_minutes_of_one_body': pf_hours * 60, 'per_frame_wall_s': pf_s,
                        'per_frame_cpu_s': pf_cpu, 'per_frame_x_real_time_cpu': pf_hours * 3600 / pf_cpu,
                        # Rates per body-hour: the per-frame path did one body, the new one every body.
                        'ratio_cpu_per_body_hour': (pf_cpu / pf_hours) / (new_cpu / (hours * len(streams))),
                        'ratio_wall_per_body_hour': (pf_s / pf_hours) / (new_s / (hours * len(streams))),
                        'same_segments_first_body': det.segments[:len(first)] == first})
        results['bags'][name] = row
        print(json.dumps({name: row}), flush=True)
    folder = work / 'folder'
    if not folder.is_dir():
        from movement_synthesis.house_synth import write_house_tree

        write_house_tree(folder, _tree_samples()[:folder_bags * 3], cameras=max(2, folder_bags // 4),
                         bags_per_camera=4, bodies=2, idle_s=(30.0, 90.0), seed=3)
    for n_jobs in sorted({1, jobs}):
        out = work / f'index_jobs{n_jobs}'
        before = os.times()
        s, wall, _cpu = _timed(lambda n_jobs=n_jobs, out=out: autotag.run([str(folder)], settings, out, jobs=n_jobs,
                                                                          force=True))
        after = os.times()  # the worker processes are reaped by now: their CPU time is the children's
        cpu = sum(getattr(after, f) - getattr(before, f) for f in ('user', 'system', 'children_user',
                                                                   'children_system'))
        results[f'folder_jobs{n_jobs}'] = {'bags': s['done'], 'hours': s['hours_processed'], 'wall_s': wall,
                                           'cpu_s': cpu, 'x_real_time_cpu': s['hours_processed'] * 3600 / cpu,
                                           'x_real_time_wall': s['hours_processed'] * 3600 / wall,
                                           'x_real_time_wall_per_process': s['hours_processed'] * 3600 / wall / n_jobs,
                                           'load_average': os.getloadavg()}
        print(json.dumps({f'folder_jobs{n_jobs}': results[f'folder_jobs{n_jobs}']}), flush=True)
    azure = results['bags']['azure_2_bodies_1h']
    house_month_h = 13 * 30 * 24
    results['house_month'] = {
        'recording_hours': house_month_h,
        'core_hours_at_the_azure_cpu_rate': house_month_h / azure['new_x_real_time_cpu'],
        'core_hours_at_the_kinect_v2_cpu_rate': house_month_h / results['bags']['kinect_v2_1h']['new_x_real_time_cpu'],
        'core_hours_at_the_folder_cpu_rate': house_month_h / results[f'folder_jobs{jobs}']['x_real_time_cpu'],
        'machine_hours_on_this_2_core_machine_at_the_folder_rate': house_month_h
        / results[f'folder_jobs{jobs}']['x_real_time_wall']}
    return results


def _default_models() -> list[str]:
    here = Path(__file__).resolve()
    for parent in here.parents:
        d = parent / 'ros2_ws' / 'models'
        if (d / 'dmp_default.npz').is_file():
            return [str(d / 'dmp_default.npz'), str(d / 'hmm_default.npz')]
    return []


def evaluate_tree(work: Path, jobs: int) -> dict:
    """Segment F1 and suggestion accuracy of autotag on a generated house tree (see the module docstring)."""
    from movement_common.tags import read_tags
    from movement_synthesis.house_synth import TRUTH_FILE, write_house_tree

    tree = work / 'eval_tree'
    if not tree.is_dir():
        write_house_tree(tree, _tree_samples(), cameras=3, bags_per_camera=2, bodies=2, idle_s=(20.0, 60.0), seed=1)
    models = _default_models()
    settings = autotag.Settings(models=models, profile='letters')
    summary = autotag.run([str(tree)], settings, work / 'eval_index', jobs=jobs, force=True)
    index = json.loads((work / 'eval_index' / 'autotag_index.json').read_text())
    by_bag: dict[str, list] = {}
    for row in index['movements']:
        if not row.get('error'):
            by_bag.setdefault(row['bag'], []).append(row)
    n_seg = n_tag = n_match = 0
    correct: dict[str, int] = {}
    for bag in sorted(p.parent for p in tree.rglob(TRUTH_FILE)):
        truth = read_tags(bag / TRUTH_FILE)
        rel = str(Path(tree.name) / bag.relative_to(tree))
        rows = by_bag.get(rel, [])
        matched = match_tags([(r['start'], r['end']) for r in rows], truth)
        n_seg += len(rows)
        n_tag += len(truth)
        n_match += len(matched)
        for i, j in matched.items():
            for kind, (label, _conf) in rows[i]['scores'].items():
                correct[kind] = correct.get(kind, 0) + (label == truth[j].label)
    f1 = 2 * n_match / (n_seg + n_tag) if n_seg + n_tag else 0.0
    return {'bags': summary['done'], 'hours': summary['hours'], 'tags': n_tag, 'segments': n_seg,
            'matched': n_match, 'f1': f1,
            'suggestion_accuracy_on_matched': {k: v / max(n_match, 1) for k, v in correct.items()},
            'suggestion_accuracy_on_all_tags': {k: v / max(n_tag, 1) for k, v in correct.items()},
            'graph_on_lasa_demo': {'dmp': 0.883, 'hmm': 0.892}, 'wall_s': summary['wall_s']}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog='python -m movrec.lab.autotag_bench', description=__doc__.split('\n\n')[0])
    p.add_argument('what', choices=('speed', 'eval'))
    p.add_argument('--work', default='/tmp/movrec-autotag-bench', help='generated bags are kept here')
    p.add_argument('--jobs', type=int, default=os.cpu_count() or 1)
    p.add_argument('--folder-bags', type=int, default=24)
    p.add_argument('--per-frame-minutes', type=float, default=10.0,
                   help='time the per-frame path on the first this many minutes of each 1-hour bag (0: not at all)')
    p.add_argument('--profile', default='actions', choices=('actions', 'letters'), help='speed: detection profile')
    p.add_argument('--json', help='write the results here')
    p.add_argument('--clean', action='store_true', help='regenerate the bags')
    a = p.parse_args(argv)
    work = Path(a.work)
    if a.clean:
        shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True, exist_ok=True)
    if a.what == 'speed':
        res = speed(work, a.jobs, a.folder_bags, a.per_frame_minutes, a.profile)
    else:
        res = evaluate_tree(work, a.jobs)
    text = json.dumps(res, indent=1)
    print(text)
    if a.json:
        Path(a.json).write_text(text + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
