"""real_eval's live part without ROS: what the graph said per annotated action, and the one-action clips."""

import numpy as np
import pytest

from movement_common.bags import SkeletonBagWriter, SkeletonFrame, read_frames
from movement_common.layouts import KINECT_V1
from movement_common.tags import Tag, read_tags, tags_to_xml
from movement_synthesis.house_synth import TRUTH_FILE
from movrec.lab.real_eval import CLIP_GAP_S, clips_bag, live_labels


def test_each_action_takes_the_label_of_the_movement_over_it_most():
    truth = [Tag('drink', 0.0, 2.0), Tag('wave', 3.0, 5.0), Tag('idle', 6.0, 8.0), Tag('sit', 9.0, 10.0)]
    movements = [{'start': 0.1, 'end': 4.0, 'dmp': {'label': 'drink'}},   # over drink 1.9 s and wave 1.0 s
                 {'start': 4.2, 'end': 5.0, 'dmp': {'label': 'wave'}},    # over wave 0.8 s only
                 {'start': 6.5, 'end': 7.0, 'dmp': {'label': 'sit'}}]     # idle: counts for no action
    rows = live_labels(truth, movements, ['dmp'])
    assert [(r['label'], r['dmp']) for r in rows] == [('drink', 'drink'), ('wave', 'drink'), ('sit', None)]


def test_clips_hold_one_annotated_action_each_with_the_stream_stopped_between(tmp_path):
    bag = tmp_path / 'rec' / 's01_e01'
    pos = np.zeros((KINECT_V1.n_joints, 3))
    conf = np.full(KINECT_V1.n_joints, 2, np.uint8)
    with SkeletonBagWriter(bag) as w:
        for k in range(300):  # 10 s at 30 Hz from t = 50 s
            w.write(SkeletonFrame(int((50 + k / 30) * 1e9), 1, KINECT_V1, pos + 0.001 * k, conf))
        w.add_file(TRUTH_FILE, tags_to_xml([Tag('walk', 51.0, 53.0), Tag('idle', 53.0, 55.0),
                                            Tag('sit', 56.0, 58.0), Tag('wave', 80.0, 81.0)]))  # no frames there
    out = tmp_path / 'clips'
    assert clips_bag([bag], out) == 2
    clips = read_tags(out / TRUTH_FILE)
    assert [c.label for c in clips] == ['walk', 'sit']
    t = np.array([f.stamp_s for f in read_frames(out)])
    assert t.size == 2 * 61 and np.all(np.diff(t) > 0)
    gap = np.diff(t).max()
    assert gap == pytest.approx(CLIP_GAP_S) and clips[1].start_s - clips[0].end_s == pytest.approx(gap)
    for c in clips:  # each clip's frames, and nothing else, within its tag
        assert ((t >= c.start_s - 1e-6) & (t <= c.end_s + 1e-6)).sum() == 61
        assert abs((c.end_s - c.start_s) - 2.0) < 1e-6
    first = read_frames(out)[0]
    assert np.allclose(first.positions, pos + 0.001 * 30)  # the walk's first frame, moved in time only
