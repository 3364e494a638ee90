"""The test conditions on the joint stream: only tagged frames change, seeded, with the intended SNR and gaps."""

import itertools

import numpy as np
import pytest

from movement_common.bags import NOT_TRACKED, TRACKED, SkeletonFrame
from movement_common.layouts import get_layout
from movement_common.tags import Tag
from skeleton_source.condition import StreamCondition

LAYOUT = get_layout('kinect_v1')
T0 = 1_000_000_000  # s


def frames(seconds: float = 20.0, hz: float = 30.0) -> list[SkeletonFrame]:
    """A hand drawing circles (0.2 m radius) around (0.3, 1.2, 2.0); other joints still; hand untracked at 3 s."""
    out = []
    k_hand = LAYOUT.index(LAYOUT.right_hand)
    for i in range(int(seconds * hz)):
        t = i / hz
        pos = np.tile([0.0, 1.0, 2.0], (len(LAYOUT.joints), 1))
        pos[k_hand] = [0.3 + 0.2 * np.cos(t), 1.2 + 0.2 * np.sin(t), 2.0]
        conf = np.full(len(LAYOUT.joints), TRACKED, dtype=np.uint8)
        if abs(t - 3.0) < 0.01:
            conf[k_hand] = NOT_TRACKED
            pos[k_hand] = 0.0
        out.append(SkeletonFrame(stamp_ns=(T0 * 10**9) + round(t * 1e9), body_id=1, layout=LAYOUT, positions=pos,
                                 confidence=conf, raw=b'x'))
    return out


TAGS = [Tag('a', T0 + 2.0, T0 + 6.0), Tag('b', T0 + 10.0, T0 + 16.0)]


def run(cond: str, seed: int = 0, tags=TAGS):
    fs = frames()
    sc = StreamCondition(cond, tags, seed).plan(fs)
    return fs, [sc.apply(f) for f in fs], sc


def in_tag(f: SkeletonFrame, tags=TAGS) -> int | None:
    return next((k for k, t in enumerate(tags) if t.contains(f.stamp_s)), None)


def test_original_passes_every_frame_unchanged():
    fs, out, sc = run('original')
    assert sc.is_original and all(a is b for a, b in zip(fs, out))


def test_broken_pen_withholds_two_runs_of_5_percent_per_tag_and_nothing_else():
    fs, out, sc = run('broken-pen')
    for k in range(len(TAGS)):
        idx = [i for i, f in enumerate(fs) if in_tag(f) == k]
        gone = [i for i in idx if out[i] is None]
        run_len = round(0.05 * len(idx))
        assert len(gone) == 2 * run_len
        breaks = sum(1 for a, b in itertools.pairwise(gone) if b != a + 1)
        assert breaks <= 1  # two runs (they may touch)
    assert all(out[i] is fs[i] for i, f in enumerate(fs) if in_tag(f) is None)
    assert sc.n_dropped == sum(o is None for o in out)


def test_conditions_are_seeded_per_tag():
    _, a, _ = run('broken-pen', seed=1)
    _, b, _ = run('broken-pen', seed=1)
    _, c, _ = run('broken-pen', seed=2)
    assert [x is None for x in a] == [x is None for x in b] != [x is None for x in c]
    # Seeded per tag: the second tag is corrupted the same whether or not the first one was seen.
    fs = frames()
    late = fs[8 * 30:]
    sc = StreamCondition('broken-pen', TAGS, 1).plan(late)
    assert [sc.apply(f) is None for f in late] == [x is None for x in a[8 * 30:]]


@pytest.mark.parametrize('snr', [20.0, 30.0])
def test_white_noise_has_the_snr_of_the_hand_relative_to_its_start(snr):
    fs, out, _ = run(f'snr:{snr}')
    k_hand = LAYOUT.index(LAYOUT.right_hand)
    for k in range(len(TAGS)):
        idx = [i for i, f in enumerate(fs) if in_tag(f) == k and f.confidence[k_hand] != NOT_TRACKED]
        clean = np.array([fs[i].positions[k_hand] for i in idx])
        noisy = np.array([out[i].positions[k_hand] for i in idx])
        power = np.mean((clean - clean[0]) ** 2, axis=0)[:2]
        noise = np.mean((noisy - clean) ** 2, axis=0)[:2]
        measured = 10 * np.log10(power / noise)
        assert np.all(np.abs(measured - snr) < 1.5), measured
        other = np.array([out[i].positions[0] - fs[i].positions[0] for i in idx])  # every tracked joint
        assert np.std(other[:, 0]) > 0
    assert all(out[i] is fs[i] for i, f in enumerate(fs) if in_tag(f) is None)
    untracked = [i for i, f in enumerate(fs) if f.confidence[k_hand] == NOT_TRACKED]
    assert untracked and all(np.all(out[i].positions[k_hand] == 0.0) for i in untracked)
    assert all(out[i].raw is None for i, f in enumerate(fs) if in_tag(f) is not None)


def test_bad_use_is_refused():
    with pytest.raises(ValueError):
        StreamCondition('snr:loud', TAGS)
    with pytest.raises(RuntimeError):
        StreamCondition('broken-pen', TAGS).apply(frames(1.0)[0])
