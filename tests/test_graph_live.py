"""Live sensors: the graph on the Azure Kinect driver's topic, without skeleton_source and without /clock.

A stand-in for the driver (tests/graph_helpers/publish_markers.py, a process of its own) publishes the first
25 s of ``bags/lasa_short`` as ``body_tracking_data`` MarkerArrays in real time, stamped with the wall clock;
the graph runs with ``movrec_bringup/config/live.yaml`` (no sim time, sensor-data QoS, no bag code). Its final labels
must be those of the replay of the same 25 s (``skeleton_source``, ``recognition.yaml``). The launcher bounds
every node (``node_timeout``) and stops them; the graph runs in a domain of the test's own (conftest.py).

The stand-in publishes reliable (as the driver's default QoS) and the detector takes it reliable here
(``input_qos: replay`` on top of live.yaml): with live.yaml's best-effort input a machine under a load of 30
dropped frames of the first letter and its label changed, which is what sensor QoS is for, but not what this
test compares. Best-effort input is tested in tests/test_graph_interfaces.py.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from movrec.launch.graph import NodeSpec, build_graph, keep_recognizers, recorder_spec

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(600)]

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / 'bags' / 'lasa_short'
MODEL = ROOT / 'ros2_ws' / 'models' / 'dmp_default.npz'
SECONDS = 25.0  # the first three letters of the bag


def _run(tmp: Path, live: bool, stall: int | None = None) -> tuple[list[dict], str]:
    tmp.mkdir()
    out = tmp / 'recognitions.jsonl'
    lines: list[str] = []
    recorder = recorder_spec(['-p', f'out:={out}', '-p', 'recognizers:=["dmp"]'])
    if live:
        args = [str(BAG), str(SECONDS)] + (['--stall', str(stall)] if stall is not None else [])
        publisher = NodeSpec('driver', 'none', 'none', 'publish_markers', args=args, source=True)
        graph = build_graph([], None, None, tmp, extra=[recorder, publisher], out=lines.append, node_timeout=90,
                            live=True)
        lossless = tmp / 'lossless.yaml'
        lossless.write_text('/**/motion_detector:\n  ros__parameters:\n    input_qos: replay\n', encoding='utf-8')
        graph.params_files.append(lossless)
        graph.env['PYTHONPATH'] = os.pathsep.join([str(ROOT / 'tests' / 'graph_helpers'),
                                                   graph.env.get('PYTHONPATH', '')])
    else:
        graph = build_graph([str(BAG)], None, 5.0, tmp, extra=[recorder], out=lines.append, node_timeout=90,
                            source_params={'duration': SECONDS})
    keep_recognizers(graph, ['dmp'], tmp)
    code = graph.run(poll=None, drain_s=3.0)
    log = '\n'.join(lines)
    assert code == 0, log[-4000:]
    recs = [json.loads(x) for x in out.read_text().splitlines() if x.strip()]
    # Each movement once, as its newest revision (a movement that went on after its end was published is
    # re-published extended and recognized again).
    newest: dict = {}
    for r in recs:
        if r['kind'] == 'recognition' and not r['partial']:
            key = (r['camera'], r['body_id'], r['movement_id'])
            if key not in newest or r['revision'] >= newest[key]['revision']:
                newest[key] = r
    return sorted(newest.values(), key=lambda r: r['start']), log


def test_live_markers_give_the_labels_of_the_replay(tmp_path, ros_env, monkeypatch):
    if not BAG.is_dir() or not MODEL.is_file():
        pytest.skip('needs bags/lasa_short and the default models (bash ros2_ws/setup.sh)')
    monkeypatch.setenv('ROS_DOMAIN_ID', ros_env['ROS_DOMAIN_ID'])  # build_graph takes the process's domain
    replay, _ = _run(tmp_path / 'replay', live=False)
    live, log = _run(tmp_path / 'live', live=True)
    assert len(replay) == 3, replay
    assert [r['label'] for r in live] == [r['label'] for r in replay], (live, replay, log[-3000:])
    assert all(r['body_id'] for r in live) and 'skeleton_source' not in log, log[-3000:]
    assert 'on body_tracking_data (replay QoS)' in log and 'use_sim_time' not in log, log[-3000:]


def test_a_stalling_driver_and_the_arm_lowered_after_each_letter_change_no_letter(tmp_path, ros_env, monkeypatch):
    """Issue 18: a driver that stalls 0.22 s and catches up (frames 4-8 ms apart, stamped on arrival) every 1.5-4 s,
    live through the real nodes, gives the replay's letters; and the arm lowered straight after each letter (as
    the bag's writer does) is not in the movement: each movement ends at most 0.15 s after its letter's end."""
    if not BAG.is_dir() or not MODEL.is_file():
        pytest.skip('needs bags/lasa_short and the default models (bash ros2_ws/setup.sh)')
    from movement_common.tags import read_tags

    monkeypatch.setenv('ROS_DOMAIN_ID', ros_env['ROS_DOMAIN_ID'])
    replay, _ = _run(tmp_path / 'replay', live=False)
    stalled, log = _run(tmp_path / 'stalled', live=True, stall=7)
    assert len(replay) == 3, replay
    assert [r['label'] for r in stalled] == [r['label'] for r in replay], (stalled, replay, log[-3000:])
    tags = sorted(read_tags(BAG / 'tags.csv'), key=lambda tag: tag.start_s)[:3]
    # The lowering is not in a movement; a slow last creep of under 5 cm may be left out (no revision for it).
    assert all(-0.4 <= r['end'] - tag.end_s <= 0.15 for r, tag in zip(replay, tags, strict=True)), (replay, tags)
    # Live, stamps are the wall clock: the same movements, the same length (the stall re-timed evenly).
    lengths = [(round(a['end'] - a['start'], 3), round(b['end'] - b['start'], 3))
               for a, b in zip(stalled, replay, strict=True)]
    assert all(abs(a - b) <= 0.15 for a, b in lengths), lengths
