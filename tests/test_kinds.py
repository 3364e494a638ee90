"""Near pauses (the actions profile): two actions with a few seconds of slow shuffling between them are two tags."""

import sys
from pathlib import Path

import numpy as np

from motion_detector.actions import ActionSegmenter, detect_stream
from motion_detector.detection import DetectorConfig, profile_config, profile_settings
from motion_detector.kinds import KindCuts, arm_raise, near_pauses
from movement_common.layouts import KINECT_V2
from movement_synthesis.testing import standing_v2_pose

sys.path.insert(0, str(Path(__file__).parent))
from action_paths import assert_same_per_frame_vectorised_and_in_the_node_s_bodies


def _bursts(rate: float, low_s: float, low: float = 0.2, seed: int = 0):
    """3 s at 0.8 m/s, ``low_s`` at ``low``, 3 s at 0.8 (m/s), with 0.03 m/s of noise, at ``rate`` Hz."""
    rng = np.random.default_rng(seed)
    t = np.arange(0, 6.0 + low_s, 1 / rate)
    a = np.where((t >= 3.0) & (t < 3.0 + low_s), low, 0.8) + 0.03 * rng.standard_normal(t.size)
    a[np.argmin(np.abs(t - (3.0 + 0.7 * low_s)))] = low / 4  # the stretch's slowest frame
    return t, np.abs(a)


def test_a_long_low_stretch_is_one_cut_at_its_slowest_frame_whatever_the_frame_rate():
    for rate in (8.0, 30.0, 120.0):
        t, a = _bursts(rate, 2.5)
        cuts = near_pauses(t, a, ratio=0.5, hold_s=1.5, min_len_s=0.5)
        assert [round(float(t[k]), 2) for k in cuts] == [round(float(t[np.argmin(a)]), 2)], rate


def test_a_short_slowing_or_one_not_low_for_the_movement_is_no_near_pause():
    t, a = _bursts(30.0, 1.0)  # 1 s: the turn of a wave, not a pause
    assert near_pauses(t, a, ratio=0.5, hold_s=1.5, min_len_s=0.5) == []
    t, a = _bursts(30.0, 2.5, low=0.6)  # 0.6 against 0.8: still moving, for this movement
    a[np.argmin(a)] = 0.6
    assert near_pauses(t, a, ratio=0.5, hold_s=1.5, min_len_s=0.5) == []
    t, a = _bursts(30.0, 2.5)
    assert near_pauses(t, a, ratio=0.0, hold_s=1.5, min_len_s=0.5) == []  # 0: off
    assert near_pauses(t, a, ratio=0.5, hold_s=1.5, min_len_s=4.0) == []  # a piece would be under 4 s


def test_slow_writing_between_a_quick_raise_and_lowering_of_the_arm_is_no_near_pause():
    """A letter in the air: the arm up in 0.7 s (1 m/s), 3 s of writing at 0.2 m/s, the arm down in 0.7 s."""
    t = np.arange(0, 4.4, 1 / 30)
    a = np.where((t < 0.7) | (t >= 3.7), 1.0, 0.2)
    assert near_pauses(t, a, ratio=0.5, hold_s=1.5, min_len_s=0.5, active_s=1.2) == []
    assert len(near_pauses(t, a, ratio=0.5, hold_s=1.5, min_len_s=0.5, active_s=0.0)) == 1  # without the rule: cut
    t, a = _bursts(30.0, 2.5)  # 3 s of action on either side: cut
    assert len(near_pauses(t, a, ratio=0.5, hold_s=1.5, min_len_s=0.5, active_s=1.2)) == 1


def test_a_body_that_travels_while_its_limbs_are_quiet_is_not_pausing():
    t, a = _bursts(30.0, 2.5)
    walk = np.where((t >= 3.0) & (t < 5.5), 0.8, 0.05)  # the torso moves on (jumping forward, walking)
    x = np.column_stack([walk, np.zeros_like(t), a])
    cuts = KindCuts(penalty=0.0, min_len_s=0.5, near_ratio=0.5, near_hold_s=1.5, near_active_s=1.2)
    assert cuts(t, x) == []
    x[:, 0] = 0.05
    assert len(cuts(t, x)) == 1


def test_the_near_pause_is_the_actions_profile_s_only_and_off_for_letters():
    assert profile_settings('letters') == vars(DetectorConfig())
    assert DetectorConfig().near_pause_ratio == 0.0 and DetectorConfig().near_pause_rest == 0.0
    assert profile_config('actions').near_pause_ratio > 0 and profile_config('actions').near_pause_rest > 0


def test_the_arms_raise_is_0_hanging_1_level_2_up_whatever_the_forearm_s_length():
    def arms(right: tuple, left: tuple, length: float = 0.3) -> np.ndarray:
        """Hands, elbows (elbows at the origin), head, knees: the action joints in the person frame."""
        p = np.zeros((1, 7, 3))
        p[0, 0], p[0, 1] = length * np.asarray(right, float), length * np.asarray(left, float)
        return p
    down, level, up = (0, -1, 0), (0, 0, -1), (0, 1, 0)
    assert arm_raise(arms(down, down))[0] == 0.0
    assert arm_raise(arms(down, level, 0.25))[0] == 1.0  # the higher arm counts
    assert arm_raise(arms(up, down, 0.4))[0] == 2.0
    assert np.isnan(arm_raise(np.full((1, 7, 3), np.nan))[0])
    assert np.isnan(arm_raise(np.zeros((3, 2, 3)))).all()  # no arms in the layout: no raise


def _hold_between(held: float, low_s: float = 2.5, low_level: float = 0.2):
    """Two actions at 0.8 m/s, ``low_s`` at ``low_level`` between, the arms raised ``held`` there (2 in the actions)."""
    t, a = _bursts(30.0, low_s, low_level)
    raised = np.where((t >= 3.0) & (t < 3.0 + low_s), held, 1.5)
    return t, a, raised


def test_a_held_posture_is_no_near_pause_a_return_to_rest_is():
    """Hands together or at another person (the arms raised, nearly still) is inside an action; the same low
    stretch with the arms hanging is a pause."""
    args = dict(ratio=0.5, hold_s=1.2, min_len_s=0.5, active_s=1.2, rest=0.5, rest_s=0.6)
    t, a, raised = _hold_between(1.0)
    assert near_pauses(t, a, **args, raised=raised) == []
    assert len(near_pauses(t, a, ratio=0.5, hold_s=1.2, min_len_s=0.5, active_s=1.2)) == 1  # before: cut
    t, a, raised = _hold_between(0.1)
    assert len(near_pauses(t, a, **args, raised=raised)) == 1


def test_a_short_return_to_rest_between_arm_actions_cuts_between_leg_actions_not():
    """0.8 s with the arms down at 0.45 m/s (stepping back to the marks: above the level of 0.4, under 1.4 x it)
    between two arm actions is a pause; between two jumps (the arms at rest throughout) it is not."""
    args = dict(ratio=0.5, hold_s=1.2, min_len_s=0.5, active_s=1.2, rest=0.5, rest_s=0.6)
    t, a, raised = _hold_between(0.1, low_s=0.8, low_level=0.45)
    cuts = near_pauses(t, a, **args, raised=raised)
    assert len(cuts) == 1 and 3.0 <= t[cuts[0]] < 3.8
    assert near_pauses(t, a, ratio=0.5, hold_s=1.2, min_len_s=0.5, active_s=1.2) == []  # before: one movement
    assert near_pauses(t, a, **args, raised=np.full_like(t, 0.1)) == []  # jumps: the arms never raised
    assert near_pauses(t, a, **(args | {'rest': 0.0}), raised=raised) == []  # 0: off


def _wave_shuffle_wave(hold_up: bool = False):
    """A Kinect v2 body: still 4 s, waves the right hand 5 s, lowers it and for 2.5 s moves the left hand slowly
    (0.15 m/s: above the segmenter's off threshold, no rest), waves again 5 s, then stands still 4 s; ``hold_up``:
    the right arm stays raised between the waves (a held posture). Returns t, positions, confidence and the
    middle of the shuffle."""
    rng = np.random.default_rng(5)
    rate = 30.0
    t = 20.0 + np.arange(int(20.5 * rate)) / rate
    s = t - t[0]
    pos = np.repeat(standing_v2_pose()[None], t.size, axis=0)
    hr, er, hl = (KINECT_V2.index(j) for j in ('HandRight', 'ElbowRight', 'HandLeft'))
    for a, b in ((4.0, 16.5),) if hold_up else ((4.0, 9.0), (11.5, 16.5)):
        on = (s >= a) & (s < b)
        up = np.clip(np.minimum(s - a, b - s) / 0.4, 0, 1) * on
        pos[:, hr, 1] += 0.75 * up
        pos[:, er, 1] += 0.3 * up
        wave = on & ((s < 9.0) | (s >= 11.5))
        pos[:, hr, 0] += 0.25 * np.sin(2 * np.pi * 1.0 * (s - a)) * up * wave
    pos[:, hl, 2] -= 0.15 * np.clip(s - 9.0, 0, 2.5)  # the left hand drifts forward between the waves
    pos += 0.003 * rng.standard_normal(pos.shape)
    return t, pos, np.full(pos.shape[:2], 2, np.uint8), t[0] + 10.25


def test_two_waves_with_slow_shuffling_between_are_two_actions_cut_in_the_shuffle():
    t, pos, conf, middle = _wave_shuffle_wave()
    cfg = profile_config('actions')
    spans = detect_stream(KINECT_V2, pos, conf, None, t, cfg).spans
    assert len(spans) == 2, spans
    (s0, e0), (s1, e1) = spans
    assert e0 == s1 and abs(e0 - middle) <= 1.25
    assert abs(s0 - (t[0] + 4.0)) <= 0.5 and abs(e1 - (t[0] + 16.5)) <= 0.8
    # Without the near pause (the detector before it) the two waves and the shuffle are one movement.
    merged = detect_stream(KINECT_V2, pos, conf, None, t, profile_config('actions', {'near_pause_ratio': 0.0}))
    assert len(merged.spans) == 1


def test_two_waves_with_the_arm_held_up_between_are_one_action():
    t, pos, conf, _middle = _wave_shuffle_wave(hold_up=True)
    assert len(detect_stream(KINECT_V2, pos, conf, None, t, profile_config('actions')).spans) == 1
    # The near pause on the activity alone (before the arms' rest counted) cut the held arm's stillness.
    before = detect_stream(KINECT_V2, pos, conf, None, t, profile_config('actions', {'near_pause_rest': 0.0}))
    assert len(before.spans) == 2


def test_near_pause_cuts_are_the_same_per_frame_vectorised_and_in_the_node_s_bodies():
    t, pos, conf, _middle = _wave_shuffle_wave()
    pos[200:204] = np.nan  # untracked frames in the first wave
    conf[200:204] = 0
    assert_same_per_frame_vectorised_and_in_the_node_s_bodies(t, pos, conf, profile_config('actions'), 2)
    t, pos, conf, _middle = _wave_shuffle_wave(hold_up=True)
    cfg = profile_config('actions', {'near_pause_rest': 2.0})  # every posture near rest: the held arm's pause cuts
    assert_same_per_frame_vectorised_and_in_the_node_s_bodies(t, pos, conf, cfg, 2)


def test_a_run_time_change_of_the_near_pause_reaches_the_node_s_splitter():
    seg = ActionSegmenter(profile_config('actions'))
    seg.cfg = profile_config('actions', {'near_pause_ratio': 0.3, 'near_pause_s': 2.0, 'near_pause_active_s': 0.8,
                                         'near_pause_rest': 0.7, 'near_pause_rest_s': 0.9})
    cuts = seg.splitter.cuts
    assert (cuts.near_ratio, cuts.near_hold_s, cuts.near_active_s) == (0.3, 2.0, 0.8)
    assert (cuts.near_rest, cuts.near_rest_s) == (0.7, 0.9)
