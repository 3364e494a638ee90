"""The scale benchmark's bookkeeping (no ROS): latencies per camera, lost movements, dropped frames, the verdict."""

import json

import pytest
import yaml

from movrec.commands.scale_bench import house_params
from movrec.lab.scale_runs import analyse_letters, analyse_recording, detector_counts, sustained


def _lines(path, records):
    path.write_text(''.join(json.dumps(r) + '\n' for r in records))
    return path


def test_latencies_per_camera_and_lost_movements(tmp_path):
    seg = {'kind': 'segment', 'n': 50, 'start': 10.0, 'end': 13.0, 'decided': 14.0}
    fin = {'kind': 'recognition', 'partial': False, 'label': 'a'}
    recs = [dict(seg, camera='cam00', body_id='b1', movement_id=1, recv=100.0),
            dict(fin, recognizer='dmp', camera='cam00', body_id='b1', movement_id=1, recv=100.004),
            dict(fin, recognizer='hmm', camera='cam00', body_id='b1', movement_id=1, recv=100.010),
            dict(seg, camera='cam01', body_id='b7', movement_id=1, recv=101.0),
            dict(fin, recognizer='dmp', camera='cam01', body_id='b7', movement_id=1, recv=101.002),
            # a partial never counts as the final one; the HMM's final for cam01 never came: lost
            dict(fin, recognizer='hmm', camera='cam01', body_id='b7', movement_id=1, recv=101.5, partial=True),
            # the same key again (a looping replay): a movement of its own, whose final is not the first one's
            dict(seg, camera='cam00', body_id='b1', movement_id=1, recv=200.0),
            dict(fin, recognizer='dmp', camera='cam00', body_id='b1', movement_id=1, recv=200.006)]
    out = analyse_recording(_lines(tmp_path / 'r.jsonl', recs), ('dmp', 'hmm'))
    assert out['n_segments'] == 3
    cam0, cam1 = out['cameras']['cam00'], out['cameras']['cam01']
    assert cam0['movements'] == 2 and cam0['dmp']['lost'] == 0 and cam0['hmm']['lost'] == 1
    assert cam1['hmm']['lost'] == 1 and cam1['dmp']['lost'] == 0
    assert abs(cam1['dmp']['segment_to_final_ms_p50'] - 2.0) < 1e-6
    assert abs(cam1['dmp']['end_to_final_ms_p50'] - 1002.0) < 1e-6   # 1 s decision delay + 2 ms
    assert out['hmm']['lost'] == 2 and out['dmp']['lost'] == 0


def test_dropped_frames_come_from_each_detectors_frames_received_count(tmp_path):
    """The recorder's ``count`` lines (the detectors' latched ~/frames_received): the last, largest count each."""
    recs = [{'kind': 'count', 'topic': 'motion_detector_cam00/frames_received', 'data': 30},
            {'kind': 'count', 'topic': 'motion_detector_cam00/frames_received', 'data': 1800},
            {'kind': 'count', 'topic': '/motion_detector_cam01/frames_received', 'data': 1795},
            {'kind': 'segment', 'n': 3, 'camera': 'cam00', 'body_id': 'b', 'movement_id': 1},
            {'kind': 'letter', 'label': 'count'}]
    assert detector_counts(_lines(tmp_path / 'r.jsonl', recs)) == {'motion_detector_cam00': 1800,
                                                                   'motion_detector_cam01': 1795}


def test_sustained_needs_no_drop_no_loss_and_p99_within_20_ms():
    lat = {'dmp': {'lost': 0, 'segment_to_final_ms_p99': 12.0}, 'hmm': {'lost': 0, 'segment_to_final_ms_p99': 19.0}}
    row = {'dropped_frames': 0, 'latency': lat}
    assert sustained(row, ('dmp', 'hmm'))
    assert not sustained(dict(row, dropped_frames=1), ('dmp', 'hmm'))
    assert not sustained({'dropped_frames': 0, 'latency': dict(lat, hmm={'lost': 0, 'segment_to_final_ms_p99': 21})},
                         ('dmp', 'hmm'))
    assert not sustained({'dropped_frames': 0, 'latency': dict(lat, dmp={'lost': 1, 'segment_to_final_ms_p99': 1})},
                         ('dmp', 'hmm'))


@pytest.mark.parametrize('prefix', ['', '/**/'])
def test_house_params_give_every_camera_a_detector_section_and_the_source_all_bags(tmp_path, prefix):
    base = tmp_path / 'base.yaml'
    base.write_text(yaml.safe_dump({
        f'{prefix}skeleton_source': {'ros__parameters': {'rate': 1.0, 'max_lag_frames': 300}},
        f'{prefix}motion_detector': {'ros__parameters': {'threshold': 0.08, 'camera': ''}},
        f'{prefix}dmp_recognizer': {'ros__parameters': {'reject_below': -1.0}}}))
    bags = [tmp_path / 'a', tmp_path / 'b']
    doc = yaml.safe_load(house_params(base, bags, 1.0, False, tmp_path / 'house.yaml').read_text())
    assert f'{prefix}motion_detector' not in doc
    assert doc[f'{prefix}motion_detector_cam01']['ros__parameters'] == {'threshold': 0.08, 'camera': 'cam01'}
    src = doc[f'{prefix}skeleton_source']['ros__parameters']
    assert src['together'] is True and src['max_lag_frames'] == 0   # live cameras never wait
    assert src['output_topics'] == ['cam00/skeleton', 'cam01/skeleton']
    assert src['bags'] == [str(b.resolve()) for b in bags]
    assert doc[f'{prefix}dmp_recognizer'] == {'ros__parameters': {'reject_below': -1.0}}


def test_the_detectors_of_a_house_are_one_group_process_or_one_process_per_camera():
    from movrec.commands.scale_bench import detector_specs
    from movrec.launch.graph import Graph

    group, = detector_specs(['cam00', 'cam01'], grouped=True)
    assert group.executable == 'motion_detector_group' and group.args == ['cam00', 'cam01']
    assert group.ready_names == ['motion_detector_cam00', 'motion_detector_cam01']   # the launcher waits for both
    cmd = Graph([group], [], {}).command(group)
    assert cmd[-3:] == ['cam00', 'cam01', '--ros-args']   # no __node rename: it names its nodes itself
    lone, = detector_specs(['cam00'], grouped=True)
    assert Graph([lone], [], {}).command(lone)[-2:] == ['cam00', '--ros-args']
    single = detector_specs(['cam00', 'cam01'], grouped=False)
    assert [s.name for s in single] == ['motion_detector_cam00', 'motion_detector_cam01']
    assert '__node:=motion_detector_cam01' in Graph(single, [], {}).command(single[1])


def test_a_detectors_closing_line_counts_its_frames_when_its_last_count_message_was_not_recorded():
    from movrec.lab.scale_runs import closing_counts

    lines = ['[motion_detector_group] [INFO] [1.5] [motion_detector_cam00]: 1791 input messages, 1791 body frames',
             '[motion_detector_cam01] [INFO] [1.6] [motion_detector_cam01]: 12 input messages, 12 body frames',
             '[hmm_recognizer] [INFO] [1.7] [hmm_recognizer]: 3 input messages']
    assert closing_counts(lines) == {'motion_detector_cam00': 1791, 'motion_detector_cam01': 12}


def test_with_a_house_the_cameras_take_its_names_and_house_fusion_reads_it(tmp_path):
    base = tmp_path / 'base.yaml'
    base.write_text(yaml.safe_dump({'/**/motion_detector': {'ros__parameters': {'threshold': 0.08}},
                                    '/**/house_fusion': {'ros__parameters': {'min_confidence': 0.5}}}))
    house = tmp_path / 'h.yaml'
    house.write_text('cameras: [{name: kitchen, position: [0, 0, 1], rpy_deg: [0, 0, 0]}]\n')
    doc = yaml.safe_load(house_params(base, [tmp_path / 'a'], 1.0, False, tmp_path / 'p.yaml', ['kitchen'],
                                      str(house)).read_text())
    assert doc['/**/motion_detector_kitchen']['ros__parameters']['camera'] == 'kitchen'
    assert doc['/**/house_fusion']['ros__parameters'] == {'min_confidence': 0.5, 'house_file': str(house.resolve())}


def test_fusions_part_of_the_latency_and_the_letters_a_robot_keeps(tmp_path):
    from movement_common.tags import Tag

    seg = {'kind': 'segment', 'n': 50, 'start': 10.0, 'end': 13.0, 'decided': 13.2}
    fin = {'kind': 'recognition', 'partial': False, 'label': 'A'}
    key = {'camera': 'kitchen', 'body_id': '1_1', 'movement_id': 1}
    ev = {'kind': 'letter_event', 'camera': 'kitchen', 'body_id': '1_1', 'room': 'kitchen', 'start': 10.0,
          'end': 13.0, 'event_id': 'x-1', 'revision': 0}
    views = [['kitchen', '1_1', 1, 'dmp'], ['kitchen', '1_1', 1, 'hmm']]
    recs = [dict(seg, **key, recv=100.0),
            dict(ev, event_kind=3, label='', evidence=[], recv=100.001),
            dict(fin, recognizer='dmp', **key, recv=100.004),
            dict(fin, recognizer='hmm', **key, recv=100.010),
            dict(ev, event_kind=0, label='A', evidence=views, recv=100.012),
            # a second movement: its letter is corrected, a third one's is retracted
            dict(seg, **dict(key, movement_id=2), start=20.0, end=23.0, decided=23.3, recv=110.0),
            dict(fin, recognizer='dmp', **dict(key, movement_id=2), recv=110.005),
            dict(ev, event_kind=0, label='B', event_id='x-2', start=20.0, end=23.0,
                 evidence=[['kitchen', '1_1', 2, 'dmp']], recv=110.1),
            dict(ev, event_kind=1, label='C', event_id='x-2', start=20.0, end=23.0, evidence=[], recv=110.2),
            dict(ev, event_kind=0, label='A', event_id='x-3', start=30.0, end=33.0, evidence=[], recv=120.0),
            dict(ev, event_kind=2, label='A', event_id='x-3', start=30.0, end=33.0, evidence=[], recv=120.1)]
    truth = {'kitchen': [Tag('A', 10.0, 13.0, 'lasa:A;action=0;actor=w;body=1'),
                         Tag('C', 20.0, 23.0, 'lasa:C;action=1;actor=w;body=1')]}
    out = analyse_letters(_lines(tmp_path / 'r.jsonl', recs), truth, 60.0)
    assert out['letter_events'] == 3 and out['corrections'] == 1 and out['retractions'] == 1
    assert out['movement_ended'] == 1 and out['letters_kept'] == 2
    assert out['fusion_after_last_final_ms_p50'] == pytest.approx(48.5)    # 2 ms and 95 ms after the last final
    assert out['segment_to_movement_ended_ms_p50'] == pytest.approx(1.0)
    assert out['house']['letters_recognized'] == 2 and out['house']['duplicates'] == 0 and out['rooms'] == ['kitchen']
    # What a robot sees, from the end of the hand's movement to the first LETTER: A 200 ms decision + 10 ms
    # recognition + 2 ms fusion, B 300 + 5 + 95 (x-3 has no evidence to place it); two first letters changed.
    assert out['hand_end_to_letter_ms_p50'] == pytest.approx((212 + 400) / 2)
    assert out['hand_end_decision_ms_p50'] == pytest.approx(250)
    assert out['hand_end_recognition_ms_p50'] == pytest.approx(7.5)
    assert out['hand_end_fusion_ms_p50'] == pytest.approx(48.5)
    assert out['first_letters_changed'] == 2


def test_a_real_time_run_says_whether_its_input_kept_up_per_camera(tmp_path):
    """Frames in the bags, sent by the player (its closing record), received by each camera's detector, and how late
    the player sent and the detectors decided: any shortfall makes the run one whose letters are no accuracy."""
    from movrec.lab.scale_runs import detector_lateness_ms, input_verdict, replay_record

    lines = ['[skeleton_source]: ready',
             '[INFO] [1.0] [skeleton_source]: replay sent 3600 frames (1800, 1800 per bag), late p50/p99/max 1/3/9 ms; '
             'stats {"published_by_bag": [1800, 1800], "wall0": 1000.0, "bag0": 50.0, "rate": 1.0, '
             '"late_ms_p50": 1.0, "late_ms_p99": 3.0, "late_ms_max": 9.0}']
    record = replay_record(lines)
    assert record['published_by_bag'] == [1800, 1800] and replay_record(lines[:1]) is None
    seg = {'kind': 'segment', 'n': 40, 'start': 55.0, 'end': 58.0, 'body_id': '1', 'movement_id': 1}
    rec = _lines(tmp_path / 'r.jsonl', [dict(seg, camera='a', decided=58.3, recv=1008.305),
                                        dict(seg, camera='b', decided=60.0, recv=1010.004)])
    late = detector_lateness_ms(rec, record)
    assert late['a'] == pytest.approx([5.0]) and late['b'] == pytest.approx([4.0])
    ok = input_verdict(['a', 'b'], [1800, 1800], {'a': 1800, 'b': 1800}, record, late)
    assert ok['kept_up'] and ok['reasons'] == [] and ok['cameras']['b']['lost'] == 0
    lost = input_verdict(['a', 'b'], [1800, 1800], {'a': 1800, 'b': 1707}, record, late)
    assert not lost['kept_up'] and lost['cameras']['b']['lost'] == 93 and 'b: 93 of 1800' in lost['reasons'][0]
    slow = input_verdict(['a', 'b'], [1800, 1800], {'a': 1800, 'b': 1800}, dict(record, late_ms_p99=220.0), late)
    assert 'player sent late' in slow['reasons'][0]
    behind = input_verdict(['a', 'b'], [1800, 1800], {'a': 1800, 'b': 1800}, record, {'a': [5.0], 'b': [900.0]})
    assert not behind['kept_up'] and 'decided late' in behind['reasons'][0]
    unsent = input_verdict(['a', 'b'], [1900, 1800], {'a': 1800, 'b': 1800}, record, late)
    assert 'a: 100 of 1900 frames never sent' in unsent['reasons']
    assert not input_verdict(['a', 'b'], [1800, 1800], {'a': 1800, 'b': 1800}, None, {})['kept_up']


def test_a_live_house_runs_on_wall_time_with_best_effort_input_and_its_tags_move_to_the_wall_clock(tmp_path):
    from movement_common.tags import Tag
    from movrec.commands.scale_bench import shifted, tag_shift_s

    base = tmp_path / 'base.yaml'
    base.write_text(yaml.safe_dump({
        '/**/skeleton_source': {'ros__parameters': {'use_sim_time': False}},
        '/**/motion_detector': {'ros__parameters': {'use_sim_time': True, 'input_qos': 'replay'}},
        '/**/hmm_recognizer': {'ros__parameters': {'use_sim_time': True}}}))
    doc = yaml.safe_load(house_params(base, [tmp_path / 'a'], 1.0, False, tmp_path / 'h.yaml', live=True).read_text())
    src = doc['/**/skeleton_source']['ros__parameters']
    assert src['live'] is True and src['publish_clock'] is False
    assert doc['/**/motion_detector_cam00']['ros__parameters']['input_qos'] == 'sensor'
    assert all(s['ros__parameters']['use_sim_time'] is False for s in doc.values())
    replay = yaml.safe_load(house_params(base, [tmp_path / 'a'], 1.0, False, tmp_path / 'r.yaml').read_text())
    assert replay['/**/hmm_recognizer']['ros__parameters']['use_sim_time'] is True and 'live' not in \
        replay['/**/skeleton_source']['ros__parameters']
    record = {'live': True, 'wall0': 1000.5, 'bag0': 50.0}
    (tag,) = shifted([Tag('A', 52.0, 55.0)], tag_shift_s(record))
    assert (tag.start_s, tag.end_s) == (1002.5, 1005.5)
    assert tag_shift_s(dict(record, live=False)) == 0.0 and tag_shift_s(None) == 0.0
    from movrec.lab.scale_runs import detector_lateness_ms

    seg = {'kind': 'segment', 'n': 40, 'start': 1000.0, 'end': 1001.7, 'decided': 1002.0, 'recv': 1002.03,
           'camera': 'a', 'body_id': '1', 'movement_id': 1}
    assert detector_lateness_ms(_lines(tmp_path / 'l.jsonl', [seg]), record)['a'] == pytest.approx([30.0])
