"""The actions profile's three ways to the same movements, for the tests of what splits a movement."""

import numpy as np

from motion_detector.actions import ActionSegmenter, detect_stream
from motion_detector.bodies import BodyTracks
from motion_detector.detection import DetectorConfig
from motion_detector.skeleton_input import read_frame
from movement_common.layouts import KINECT_V2


def assert_same_per_frame_vectorised_and_in_the_node_s_bodies(t: np.ndarray, pos: np.ndarray, conf: np.ndarray,
                                                              cfg: DetectorConfig, n_spans: int) -> None:
    """Offline vectorised, offline frame by frame and the node's per-body loop give the same ``n_spans`` pieces:
    a split or cut must not depend on how the frames arrive."""
    fast = detect_stream(KINECT_V2, pos, conf, None, t, cfg)
    slow = detect_stream(KINECT_V2, pos, conf, None, t, cfg, per_frame=True)
    assert len(fast.spans) == n_spans and np.allclose(fast.spans, slow.spans, atol=1e-9)
    for a, b in zip(fast.segments, slow.segments, strict=True):
        assert np.allclose(a.x, b.x, atol=1e-9)
    tracks = BodyTracks(lambda: ActionSegmenter(cfg), 1.0, 10.0, 4)
    for k in range(t.size):
        state, _ = tracks.get('cam', 1, 0.0)
        state.step(float(t[k]), read_frame(np.nan_to_num(pos[k]), conf[k], list(KINECT_V2.joints), KINECT_V2.name))
    for e in state.segmenter.finish():
        if e.kind == 'end':
            state._record(e)
    assert np.allclose(state.detected, fast.spans, atol=1e-6)
