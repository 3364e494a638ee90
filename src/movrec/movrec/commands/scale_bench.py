"""``movrec scale-bench``: K cameras in real time on this machine; the largest K it sustains, and what it costs.

See :mod:`movrec.lab.scale_runs` for what is measured. Prints a table per K, writes ``scale.json`` and
``scale.png`` into ``--out``; the synthesised camera bags are kept in ``--out/bags`` and reused.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from ..errors import CommandError
from ..launch.graph import Graph, NodeLog, NodeSpec, default_params_file, graph_nodes, recorder_spec, ros_environment

RECOGNIZERS = ('dmp', 'hmm')
#: Exit status of a ``--scene`` run that completed but whose input did not keep up (not a real-time figure).
NOT_REAL_TIME = 3


def register(sub) -> None:
    p = sub.add_parser('scale-bench', help='K cameras in real time: latency, dropped frames, CPU and RSS per node',
                       description='Play K synthesised camera streams together at real-time speed through the '
                                   'graph (one detector per camera, one DMP and one HMM recognizer for the house) '
                                   'and report per K the latency, dropped frames, CPU %% and RSS per node, and the '
                                   'largest K sustained with 0 dropped frames and p99 <= 20 ms.')
    p.add_argument('--cameras', default='1,2,4,8,13', help='the values of K (default 1,2,4,8,13)')
    p.add_argument('--people', default='1,2', help='people per camera, one run per value (default 1,2)')
    p.add_argument('--duration', type=float, default=60.0, help='sensor seconds per camera (default 60)')
    p.add_argument('--rate', type=float, default=1.0, help='replay rate (default 1: real time)')
    p.add_argument('--loop', action='store_true', help='loop the bags (with --duration-wall, for a soak)')
    p.add_argument('--wall', type=float, default=0.0, metavar='S',
                   help='with --loop: stop after this many wall seconds (0: one pass)')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--cpu-list', default='', metavar='LIST',
                   help='pin every node to these CPUs (taskset -c LIST), e.g. 0 to see what one core does')
    p.add_argument('--phase', choices=('random', 'locked'), default='random',
                   help='random: each camera\'s frames start at its own fraction of a frame period, as free-running '
                        'cameras do (default); locked: every camera\'s frame n has the same stamp (one trigger)')
    p.add_argument('--detectors', choices=('group', 'per-camera'), default='group',
                   help='group: every camera\'s detector in one motion_detector_group process (default); '
                        'per-camera: one motion_detector_node process per camera')
    p.add_argument('--house', metavar='FILE',
                   help='house model YAML (movement_common/house.py): the cameras are its cameras (the first K) and '
                        'house_fusion runs with it; reports fusion\'s part of the latency (LetterEvent after the '
                        'last final Recognition) and its corrections')
    p.add_argument('--scene', metavar='DIR',
                   help='play a scene directory (movrec make-bag --scene: one tagged bag per camera and house.yaml) '
                        'instead of synthesised cameras: K is its number of cameras, house_fusion runs with its '
                        'house.yaml (or --house), and the letters on `letters` are matched to the tags')
    p.add_argument('--live', action='store_true',
                   help='play as live drivers would: each frame stamped with its wall-clock capture time, best '
                        'effort (sensor-data QoS, the detectors\' live input), no /clock, every node on wall time '
                        '(rate 1 only)')
    p.add_argument('--params', metavar='FILE', help='YAML parameter file (default ros2_ws/config/recognition.yaml)')
    p.add_argument('--out', default='out/scale', help='output directory (default out/scale)')
    p.set_defaults(func=run)


def _ints(text: str, what: str) -> list[int]:
    try:
        values = [int(v) for v in text.split(',') if v.strip()]
    except ValueError:
        raise CommandError(f'--{what}: a comma-separated list of whole numbers, not {text!r}') from None
    if not values or min(values) < 1:
        raise CommandError(f'--{what}: values must be 1 or more')
    return values


def house_params(base: Path, bags: list[Path], rate: float, loop: bool, out: Path, cams: list[str] | None = None,
                 house_file: str = '', live: bool = False) -> Path:
    """The parameter file of a K-camera house: the base file's sections, one detector section per camera (named
    ``cams``, default cam00, cam01, ...), and house_fusion's ``house_file``. ``live``: the source plays as live
    drivers (wall-clock stamps, best effort, no /clock), the detectors take sensor-data QoS and every node runs
    on wall time."""
    import yaml

    doc = yaml.safe_load(base.read_text(encoding='utf-8')) or {}

    def key_of(node: str) -> str:
        """The section of ``node``: plain (``node:``) or for any namespace (``/**/node:``)."""
        return next((k for k in doc if k.split('/')[-1] == node), f'/**/{node}')

    det_key, src_key = key_of('motion_detector'), key_of('skeleton_source')
    det = dict((doc.pop(det_key, None) or {}).get('ros__parameters', {}))
    src = dict((doc.get(src_key) or {}).get('ros__parameters', {}))
    cams = cams or [f'cam{k:02d}' for k in range(len(bags))]
    src.update(bags=[str(b.resolve()) for b in bags], together=True, output_topics=[f'{c}/skeleton' for c in cams],
               rate=float(rate), loop=bool(loop), max_lag_frames=0, wait_for_subscribers=1, markers_topic='')
    if live:
        src.update(live=True, publish_clock=False)
        det.update(input_qos='sensor', use_sim_time=False)
        for section in doc.values():
            if isinstance(section, dict) and isinstance(section.get('ros__parameters'), dict):
                section['ros__parameters']['use_sim_time'] = False
    doc[src_key] = {'ros__parameters': src}
    prefix = det_key[: -len('motion_detector')]
    for c in cams:
        doc[f'{prefix}motion_detector_{c}'] = {'ros__parameters': dict(det, camera=c)}
    if house_file:
        fusion_key = key_of('house_fusion')
        fusion = dict((doc.get(fusion_key) or {}).get('ros__parameters', {}))
        doc[fusion_key] = {'ros__parameters': dict(fusion, house_file=str(Path(house_file).resolve()))}
    out.write_text(yaml.safe_dump(doc, sort_keys=False), encoding='utf-8')
    return out


def detector_specs(cams: list[str], grouped: bool) -> list[NodeSpec]:
    """The detectors of these cameras: one group process, or one process each (reading ``<camera>/skeleton``)."""
    if grouped:
        return [NodeSpec('motion_detector_group', 'motion_detector', 'motion_detector_group', 'motion_detector.group',
                         args=list(cams), group=True, ready_nodes=[f'motion_detector_{c}' for c in cams])]
    return [NodeSpec(f'motion_detector_{c}', 'motion_detector', 'motion_detector_node', 'motion_detector.node',
                     ros_args=['-r', f'skeleton:={c}/skeleton']) for c in cams]


def run_house(bags: list[Path], params: Path, rate: float, loop: bool, wall_s: float, work: Path,
              cpu_list: str, grouped: bool = True, cams: list[str] | None = None, house_file: str = '',
              expected: list[int] | None = None, live: bool = False) -> dict:
    """Run the graph once on these camera bags (cameras named ``cams``; with ``house_file`` house_fusion too); the
    measured row."""
    from ..lab.scale_runs import (
        ProcSampler,
        analyse_recording,
        bag_frame_counts,
        closing_counts,
        detector_counts,
        detector_lateness_ms,
        input_verdict,
        replay_record,
    )

    cams = cams or [f'cam{k:02d}' for k in range(len(bags))]
    base = {s.name: s for s in graph_nodes()}
    rec_file = work / 'recognitions.jsonl'
    specs = detector_specs(cams, grouped)
    counters = [f'motion_detector_{c}/frames_received' for c in cams]
    letters = ['-p', 'letter_events_topic:=letters'] if house_file else []
    specs += [base['dmp_recognizer'], base['hmm_recognizer'],
              recorder_spec(['-p', f'out:={rec_file}', '-p', f'recognizers:={json.dumps(list(RECOGNIZERS))}',
                             '-p', f'count_topics:={json.dumps(counters)}', *letters]),
              base['skeleton_source']]
    if house_file:
        specs.insert(-1, base['house_fusion'])
    if cpu_list:
        specs = [replace(s, command_prefix=['taskset', '-c', cpu_list]) for s in specs]
    lines: list[str] = []
    sampler = ProcSampler()
    log = NodeLog(work / 'nodes.log', verbose=False)

    def out(line: str) -> None:
        lines.append(line)
        log(line)
        m = re.match(r'\[launch\] (?:started (\S+)|(\S+) respawned) \(pid (\d+)', line)
        if m:
            sampler.watch(m.group(1) or m.group(2), int(m.group(3)))

    env = ros_environment(str(work / 'ros_log'))
    graph = Graph(specs, [house_params(params, bags, rate, loop, work / 'params.yaml', cams, house_file, live)], env,
                  out=out, ready_timeout=90.0)
    sampler.start()
    started = time.monotonic()
    deadline = started + wall_s if wall_s > 0 else None

    def poll() -> None:
        if deadline is not None and time.monotonic() > deadline:
            raise TimeoutError

    expected = expected or bag_frame_counts(bags)
    detectors = [f'motion_detector_{c}' for c in cams]
    checked = [0.0, False]

    def drained() -> bool:
        """Every detector has counted all its bag's frames (read twice a second; a lagging detector catches up)."""
        if not checked[1] and time.monotonic() - checked[0] >= 0.5:
            checked[0] = time.monotonic()
            counts = detector_counts(rec_file) if rec_file.is_file() else {}
            checked[1] = all(counts.get(d, 0) >= e for d, e in zip(detectors, expected))
        return bool(checked[1])

    try:
        code = graph.run(poll=poll, drain_s=3.0, drained=None if loop else drained)
    except TimeoutError:
        time.sleep(3.0)   # the movements in progress at the deadline finish their recognition
        code = graph.stop()
    finally:
        sampler.stop()
        log.close()
    counts = detector_counts(rec_file) if rec_file.is_file() else {}
    for name, n in closing_counts(lines).items():
        counts[name] = max(counts.get(name, 0), n)
    dropped = {c: (None if f'motion_detector_{c}' not in counts else max(0, e - counts[f'motion_detector_{c}']))
               for c, e in zip(cams, expected)}
    row = {'cameras': len(bags), 'wall_s': round(time.monotonic() - started, 1), 'exit_status': code,
           'failed': code != 0 and not loop, 'frames_expected': sum(expected),
           'dropped_frames': sum(v if v is not None else e for v, e in zip(dropped.values(), expected))
           if not loop else None,
           'dropped_by_camera': dropped, 'processes': sampler.summary(),
           'restarts': dict(graph.restarts), 'died': [s for s in lines if ' died (' in s]}
    record = replay_record(lines)
    shift = tag_shift_s(record)
    row['latency'] = (analyse_recording(rec_file, RECOGNIZERS, {c: shifted(t, shift) for c, t in
                                                                camera_tags(bags, cams).items()})
                      if rec_file.is_file() else {})
    if not loop:
        late = detector_lateness_ms(rec_file, record) if rec_file.is_file() else {}
        row['input'] = input_verdict(cams, expected, {c: counts.get(f'motion_detector_{c}') for c in cams}, record,
                                     late)
    row['replay'] = record
    if house_file and rec_file.is_file():
        from ..lab.scale_runs import analyse_letters

        row['letters'] = analyse_letters(rec_file)
    row['_recording'] = rec_file.read_text(encoding='utf-8') if rec_file.is_file() else ''
    return row


def house_cameras(house_file: str, k: int) -> list[str]:
    """The first ``k`` camera names of a house file (checked: one clear error for a bad file)."""
    from movement_common.house import HouseError, load_house

    try:
        house = load_house(house_file)
    except HouseError as exc:
        raise CommandError(str(exc)) from None
    if len(house.cameras) < k:
        raise CommandError(f'--house {house_file}: {len(house.cameras)} cameras, --cameras asks for {k}')
    return list(house.cameras)[:k]


def run_scene(args: argparse.Namespace, params: Path, out: Path, results: dict) -> int:
    """One run on a scene directory's camera bags with house_fusion; the letters against the tags."""
    from movement_common.bags import find_tag_file
    from movement_common.tags import read_tags

    from ..lab.scale_runs import analyse_letters, bag_skeleton_count, format_input

    scene = Path(args.scene)
    bags = sorted(p for p in scene.iterdir() if (p / 'metadata.yaml').is_file()) if scene.is_dir() else []
    if not bags:
        raise CommandError(f'--scene {scene}: no camera bags in it')
    house_file = args.house or (str(scene / 'house.yaml') if (scene / 'house.yaml').is_file() else '')
    if not house_file:
        raise CommandError(f'--scene {scene}: no house.yaml in it (give --house)')
    cams = [b.name for b in bags]
    house_cameras(house_file, 0)
    truth = {}
    for b in bags:
        tag_file = find_tag_file(b)
        truth[b.name] = read_tags(tag_file) if tag_file is not None else []
    expected = [bag_skeleton_count(b) for b in bags]
    with tempfile.TemporaryDirectory(prefix='movrec-scale.') as tmp:
        row = run_house(bags, params, args.rate, False, 0.0, Path(tmp), args.cpu_list, args.detectors == 'group',
                        cams, house_file, expected, args.live)
        rec = row.pop('_recording', '')
        (out / 'scene_recording.jsonl').write_text(rec, encoding='utf-8')
        if (Path(tmp) / 'nodes.log').is_file():   # house_fusion's own summary (its delay after the last input)
            shutil.copyfile(Path(tmp) / 'nodes.log', out / 'scene_nodes.log')
    duration = max((max(t.end_s for t in tags) - min(t.start_s for t in tags)) for tags in truth.values() if tags)
    shift = tag_shift_s(row.get('replay'))
    row['letters'] = analyse_letters(out / 'scene_recording.jsonl', {c: shifted(t, shift) for c, t in truth.items()},
                                     duration)
    row.update(people=0, scene=str(scene), house=house_file)   # people 0: a scene's own people
    kept_up = row['input']['kept_up']
    row['valid'] = kept_up and not row['failed']
    results['runs'].append(row)
    (out / 'scale.json').write_text(json.dumps(results, indent=1), encoding='utf-8')
    print(format_row(row), flush=True)
    print(format_input(row['input']), flush=True)
    if kept_up:
        print(format_letters(row['letters']), flush=True)
    else:
        print('  not reported as letters or latency: the graph did not get its input in real time (see why; '
              f'the figures are in {out / "scale.json"}, "valid": false, for diagnosis only)', flush=True)
    if row['failed']:
        return 1
    return 0 if kept_up else NOT_REAL_TIME


def format_letters(d: dict) -> str:
    """house_fusion's events and its part of the latency, one line (and the letters against the tags)."""
    text = (f'  letters: {d["letter_events"]} LETTER, {d["corrections"]} CORRECTION, {d["retractions"]} RETRACTION, '
            f'{d["movement_ended"]} MOVEMENT_ENDED; fusion after the last final p50/p99/max '
            f'{d["fusion_after_last_final_ms_p50"]}/{d["fusion_after_last_final_ms_p99"]}/'
            f'{d["fusion_after_last_final_ms_max"]} ms; segment -> LETTER p50/p99 {d["segment_to_letter_ms_p50"]}/'
            f'{d["segment_to_letter_ms_p99"]} ms; segment -> MOVEMENT_ENDED p50/p99 '
            f'{d["segment_to_movement_ended_ms_p50"]}/{d["segment_to_movement_ended_ms_p99"]} ms')
    text += f'; {d.get("first_letters_changed", 0)} first LETTERs later corrected or retracted'
    if d.get('hand_end_to_letter_ms_p50') is not None:
        text += (f'\n  hand end (tag end) -> first LETTER p50/p99 {d["hand_end_to_letter_ms_p50"]}/'
                 f'{d["hand_end_to_letter_ms_p99"]} ms = decision {d["hand_end_decision_ms_p50"]}/'
                 f'{d["hand_end_decision_ms_p99"]} + recognition {d["hand_end_recognition_ms_p50"]}/'
                 f'{d["hand_end_recognition_ms_p99"]} + fusion {d["hand_end_fusion_ms_p50"]}/'
                 f'{d["hand_end_fusion_ms_p99"]} (p50s and p99s do not add up)')
    h = d.get('house')
    if h:
        text += (f'\n  against the tags: {h["letters_recognized"]}/{h["letters"]} letters right, '
                 f'{h["false_letters"]} false, {h["duplicates"]} duplicates, {h["wrong_body"]} from the wrong body, '
                 f'{h["insertions"]} insertions; rooms named: {len(d.get("rooms", []))}')
    return text


def tag_shift_s(record: dict | None) -> float:
    """Seconds to add to the bags' tag times to compare them with a run's stamps: 0 on the bags' own clock (/clock),
    the player's wall-clock origin minus its bag-time origin when it played live (rate 1)."""
    if not record or not record.get('live') or record.get('wall0') is None or record.get('bag0') is None:
        return 0.0
    return float(record['wall0']) - float(record['bag0'])


def shifted(tags: list, shift_s: float) -> list:
    return [replace(t, start_s=t.start_s + shift_s, end_s=t.end_s + shift_s) for t in tags] if shift_s else list(tags)


def camera_tags(bags: list[Path], cams: list[str]) -> dict[str, list]:
    """Each camera's tags (its bag's tag file): the ends of the hands' movements the latency counts from."""
    from movement_common.bags import find_tag_file
    from movement_common.tags import read_tags

    out = {}
    for cam, bag in zip(cams, bags, strict=True):
        tag_file = find_tag_file(bag)
        out[cam] = sorted(read_tags(tag_file), key=lambda t: t.start_s) if tag_file else []
    return out


def run(args: argparse.Namespace) -> int:
    from ..lab.scale_runs import camera_bag, format_input, sustained

    cameras, people = _ints(args.cameras, 'cameras'), _ints(args.people, 'people')
    params = Path(args.params) if args.params else default_params_file()
    if params is None or not params.is_file():
        raise CommandError('no parameter file (give --params)')
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results: dict = {'rate': args.rate, 'duration_s': args.duration, 'seed': args.seed, 'cpu_list': args.cpu_list,
                     'detectors': args.detectors, 'phase': args.phase, 'runs': []}
    print('latency ms, p50/p99: hand end = from the end of the hand\'s movement (tag end) to the final '
          'Recognition = decision + segment -> final', flush=True)
    print(f'{"people":>6s} {"K":>3s} {"frames":>7s} {"dropped":>7s} {"moves":>5s} '
          f'{"dmp seg->final":>15s} {"hmm seg->final":>15s} {"hand end dmp":>15s} {"hand end hmm":>15s} '
          f'{"decision":>15s} {"lost":>5s} {"cpu % (top)":>26s} {"rss MB":>7s} ok', flush=True)
    if args.live and args.rate != 1.0:
        raise CommandError('--live plays at real time: --rate must be 1')
    if args.scene:
        return run_scene(args, params, out, results)
    house_cams = house_cameras(args.house, max(cameras)) if args.house else None
    for n_people in people:
        for k in cameras:
            bags = [camera_bag(out / 'bags', c, n_people, args.duration, args.seed, args.phase == 'random')[0]
                    for c in range(k)]
            with tempfile.TemporaryDirectory(prefix='movrec-scale.') as tmp:
                row = run_house(bags, params, args.rate, args.loop, args.wall, Path(tmp), args.cpu_list,
                                args.detectors == 'group', house_cams[:k] if house_cams else None, args.house or '',
                                live=args.live)
            row.pop('_recording', None)
            row['people'] = n_people
            # A looping run (the soak) counts no dropped frames: it is judged by its RSS, deaths and lost movements.
            row['sustained'] = None if args.loop else bool(row['latency']) and sustained(row, RECOGNIZERS)
            results['runs'].append(row)
            (out / 'scale.json').write_text(json.dumps(results, indent=1), encoding='utf-8')
            print(format_row(row), flush=True)
            if row.get('input'):
                print(format_input(row['input']), flush=True)
            if row.get('letters'):
                print(format_letters(row['letters']), flush=True)
            if args.loop:
                print(format_soak(row), flush=True)
    for n_people in people if not args.loop else ():
        ok = [r['cameras'] for r in results['runs'] if r['people'] == n_people and r['sustained']]
        results[f'largest_k_{n_people}_people'] = max(ok) if ok else 0
        print(f'largest K sustained in real time with {n_people} person(s) per camera: {max(ok) if ok else 0}')
    (out / 'scale.json').write_text(json.dumps(results, indent=1), encoding='utf-8')
    plot(results, out / 'scale.png')
    print(f'[scale-bench] {out / "scale.json"}, {out / "scale.png"}')
    return 0


def format_row(row: dict) -> str:
    lat = row.get('latency') or {}

    def cell(r: str, what: str = 'segment_to_final_ms') -> str:
        st = lat.get(r) or {}
        p50, p99 = st.get(f'{what}_p50'), st.get(f'{what}_p99')
        return f'{p50 if p50 is not None else float("nan"):6.1f}/{p99 if p99 is not None else float("nan"):7.1f}'

    procs = row['processes']
    top = sorted(procs.items(), key=lambda kv: -kv[1]['cpu_pct'])[:2]
    cpu = ', '.join(f'{n.replace("_recognizer", "").replace("motion_detector_", "")} {v["cpu_pct"]:.0f}'
                    for n, v in top)
    total_cpu = sum(v['cpu_pct'] for v in procs.values())
    rss = sum(v['rss_mb_max'] for v in procs.values())
    lost = sum((lat.get(r) or {}).get('lost', 0) for r in RECOGNIZERS)
    dropped = row['dropped_frames'] if row['dropped_frames'] is not None else '-'
    return (f'{row["people"]:>6d} {row["cameras"]:>3d} {row["frames_expected"]:>7d} {dropped!s:>7s} '
            f'{lat.get("n_segments", 0):>5d} {cell("dmp"):>15s} {cell("hmm"):>15s} '
            f'{cell("dmp", "hand_end_to_final_ms"):>15s} {cell("hmm", "hand_end_to_final_ms"):>15s} '
            f'{cell("dmp", "decision_ms"):>15s} {lost:>5d} '
            f'{f"{total_cpu:.0f} ({cpu})":>26s} {rss:>7.0f} '
            f'{"-" if row.get("sustained") is None else "yes" if row["sustained"] else "no"}')


def format_soak(row: dict) -> str:
    """RSS of every node after warm-up and at the end, deaths and lost movements of a looping run."""
    lines = [f'soak: {row["wall_s"]:.0f} s wall, {row["latency"].get("n_segments", 0)} movements, '
             f'restarts {row["restarts"] or "none"}, deaths {len(row["died"])}']
    for name, st in sorted(row['processes'].items()):
        # The highest RSS after the warm-up, not the last sample (taken while the node stops and frees memory).
        growth = 100.0 * (st['rss_mb_max'] - st['rss_mb_warm']) / max(1e-9, st['rss_mb_warm'])
        lines.append(f'  {name:28s} cpu {st["cpu_pct"]:5.1f} %  rss after warm-up {st["rss_mb_warm"]:6.1f} MB, '
                     f'highest since {st["rss_mb_max"]:6.1f} MB ({growth:+.1f} %), last {st["rss_mb_end"]:.1f}')
    return '\n'.join(lines)


def plot(results: dict, path: Path) -> None:
    """p99 latency and total CPU against K, one line per people count."""
    try:
        import matplotlib

        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    for n_people in sorted({r['people'] for r in results['runs']}):
        runs = [r for r in results['runs'] if r['people'] == n_people and r.get('latency')]
        ks = [r['cameras'] for r in runs]
        for rec, style in (('dmp', '-o'), ('hmm', '--s')):
            ax1.plot(ks, [r['latency'][rec]['segment_to_final_ms_p99'] or float('nan') for r in runs], style,
                     label=f'{rec}, {n_people} person(s)/camera')
        ax2.plot(ks, [sum(v['cpu_pct'] for v in r['processes'].values()) for r in runs], '-o',
                 label=f'{n_people} person(s)/camera')
    ax1.axhline(20.0, color='grey', lw=0.8, ls=':')
    ax1.set_yscale('log')   # the goal (20 ms) and an overloaded house (hundreds of ms) on one axis
    ax1.set(xlabel='cameras K', ylabel='segment -> final Recognition p99 (ms, log)', title='Latency (goal 20 ms)')
    ax2.axhline(100.0 * __import__('os').cpu_count(), color='grey', lw=0.8, ls=':')
    ax2.set(xlabel='cameras K', ylabel='CPU % (all node processes)', title='CPU (100 % = one core)')
    for ax in (ax1, ax2):
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
