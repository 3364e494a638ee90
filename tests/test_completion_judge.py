"""The completion judge (motion_detector/completion.py) with the graph's default HMM: the end-state probability
is low inside a letter and high at its end, and the detector's end decided on it comes sooner on LASA letters the
default models never saw, written by a synthesised person who lowers the arm at once, with the same segments."""

import numpy as np
import pytest

from motion_detector.batch import NodeLoop
from motion_detector.completion import LetterCompletion
from motion_detector.detection import DetectorConfig
from motion_detector.skeleton_input import hand_and_torso
from movement_common.datasets import load_lasa
from movement_ros.model_paths import default_model_path
from movement_synthesis.synth import synthesize
from movrec.registry import load_recognizer
from movrec.tagging.editor.recording import recording_of_frames

#: Ten shapes of LASA's test demonstrations (demo 5), the default models' unseen letters.
SHAPES = ('Angle', 'BendedLine', 'CShape', 'GShape', 'JShape', 'Khamesh', 'Leaf_1', 'Sine', 'Snake', 'Worm')


@pytest.fixture(scope='module')
def hmm():
    return load_recognizer(default_model_path('hmm'))


def test_the_hmm_can_judge_and_the_dmp_cannot(hmm):
    assert LetterCompletion.supported(hmm)
    assert not LetterCompletion.supported(load_recognizer(default_model_path('dmp')))


def test_the_end_state_probability_is_low_inside_a_letter_and_high_at_its_end(hmm):
    """Each letter fed point by point (metres, 30 Hz, 5 mm jitter): at 60 % of the letter it is not complete, at its
    end it is (tolerating one letter of ten each way)."""
    rng = np.random.default_rng(3)
    inside, at_end = [], []
    for sample in load_lasa(demos=[5], shapes=SHAPES):
        t = np.arange(0, sample.t[-1] - sample.t[0], 1 / 30)
        x = np.column_stack([np.interp(t, sample.t - sample.t[0], sample.x[:, k]) for k in range(2)])
        x = x / np.ptp(x, axis=0).max() * 0.4 + rng.normal(0, 0.005, x.shape)
        judge = LetterCompletion(hmm)
        judge.start()
        for k, (ti, xi) in enumerate(zip(t, x, strict=True)):
            judge.add(ti, xi)
            if k == int(0.6 * len(t)):
                inside.append(judge.probability() or 0.0)
        for k in range(1, 6):  # the hand held still a moment (the HMM's features lag 3 frames at 20 Hz)
            judge.add(t[-1] + k / 30, x[-1])
        at_end.append(judge.probability() or 0.0)
    cfg = DetectorConfig()
    assert sum(p >= cfg.complete_at for p in inside) <= 1, np.round(inside, 2)
    assert sum(p >= cfg.complete_at for p in at_end) >= len(SHAPES) - 1, np.round(at_end, 2)


def _publications(rec, judge):
    hand, torso, ok = hand_and_torso(rec.layout, rec.positions, rec.confidence, None)
    loop = NodeLoop(DetectorConfig(), 1.0, LetterCompletion(judge) if judge is not None else None)
    firsts, lasts = [], []
    original = loop._events

    def events(evs):
        for ev in evs:
            if ev.kind == 'end':
                (firsts.append if ev.revision == 0 else lambda s: None)(ev.segment)
        original(evs)

    loop._events = events
    for k in range(len(rec.t_s)):
        loop.step(float(rec.t_s[k]), hand[k], torso[k], bool(ok[k]))
    loop.finish()
    lasts = loop.segments
    return firsts, lasts


@pytest.mark.slow
def test_letters_ended_by_the_arm_lowered_at_once_are_published_sooner_with_the_same_segments(hmm):
    """Without a judge the end waits for the pen to lift (0.27-0.43 s after the letter's last point); with it,
    the first publication comes at least 0.1 s sooner for the median letter and the movements' last revisions are
    the same segments (ends within 0.1 s)."""
    synth = synthesize(load_lasa(demos=[5], shapes=SHAPES), seed=11)
    rec = recording_of_frames(synth.frames)
    plain_first, plain = _publications(rec, None)
    judged_first, judged = _publications(rec, hmm)
    assert len(plain) == len(judged) == len(synth.tags) == len(SHAPES)
    ends = np.array([tag.end_s for tag in sorted(synth.tags, key=lambda tag: tag.start_s)])
    assert np.all(np.abs(np.array([s.end for s in judged]) - [s.end for s in plain]) <= 0.1)
    waited = np.array([s.decided for s in plain_first]) - ends
    sooner = np.array([s.decided for s in judged_first]) - ends
    assert np.median(sooner) <= np.median(waited) - 0.1, (np.round(waited, 3), np.round(sooner, 3))
