"""Early recognition offline on a bag's own hand trajectories: what the graph's partials would be, without ROS.

``movrec evaluate --early`` plays clean LASA letters; the graph sees something else: the synthetic
Kinect's 30 Hz right hand in the person frame (tracker jitter, body sway), from the instant the motion
detector goes active (about 0.2 s before the letter), and publishes a partial at ``partial_rate_hz`` of
movement time. :func:`bag_early_curves` replays a bag through the detector's own per-frame loop
(:mod:`motion_detector.batch`, the node's logic), feeds every movement's hand points into an
:class:`~movement_common.online.OnlineMovement` exactly as the recognizer node does, and scores the partials
with the replay report's curve (:func:`movrec.lab.replay_analysis.early_curve`: the newest partial with at most a
fraction f of the tag seen). Two variants tell where a difference to the clean letters comes from:

- ``tag span``: the hand points of exactly the tag's span (the sensor stream alone), a read-out at every point;
- ``graph``: the detector's movement with the node's start trimming and partial rate (``rate_hz``; 0 = a
  read-out at every point).

``movrec evaluate --early --data BAG`` prints both (and needs no ROS); the graph itself is measured by
``movrec replay-eval BAG --rate 1``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from movement_common.intervals import overlap
from movement_common.online import OnlineMovement
from movement_common.recognizer import Recognizer
from movement_common.tags import Tag, read_tags

from ..launch.graph import default_params_file
from .replay_analysis import EARLY_FRACTIONS, Letter, early_curve

#: The recognizer nodes' partial parameters in ``movrec_bringup/config/recognition.yaml`` (read from there).
NODE_PARTIAL_DEFAULTS = {'partial_rate_hz': 10.0, 'partial_trim_s': 0.3, 'min_points': 8, 'min_duration_s': 0.25}


@dataclass
class BagMovement:
    """The hand points one detected movement gave the recognizer nodes (``motion/samples`` while active)."""

    t: np.ndarray
    x: np.ndarray


def graph_parameters() -> tuple[dict, dict]:
    """The detector's and the recognizer nodes' parameters of the replay graph (recognition.yaml), so that the
    offline replay runs what ``movrec demo`` / ``replay-eval`` run."""
    import yaml

    from motion_detector.detection import DetectorConfig

    path = default_params_file()
    doc = yaml.safe_load(path.read_text()) if path else {}

    def section(name: str) -> dict:
        return dict((doc or {}).get(f'/**/{name}', {}).get('ros__parameters', {}))

    fields = set(DetectorConfig.__dataclass_fields__)
    detector = {k: v for k, v in section('motion_detector').items() if k in fields}
    node = {k: section('hmm_recognizer').get(k, v) for k, v in NODE_PARTIAL_DEFAULTS.items()}
    return detector, node


def bag_movements(bag: str | Path, detector: dict | None = None, frame_tau_s: float = 1.0) -> list[BagMovement]:
    """Every movement of every body in ``bag``: the person-frame hand points of the frames during which the
    detector's state was in a movement (what the node publishes as ACTIVE samples; a movement that goes on after
    it was published continues its buffer, as in the recognizer nodes), in order."""
    from motion_detector.batch import NodeLoop
    from motion_detector.detection import HOLDING, DetectorConfig
    from motion_detector.skeleton_input import detector_joints, hand_and_torso
    from movement_common.bags import read_body_streams

    out: list[BagMovement] = []
    for stream in read_body_streams(bag, joints=detector_joints):
        hand, torso, ok = hand_and_torso(stream.layout, stream.common(), stream.confidence, stream.joints)
        order = np.argsort(stream.t_ns, kind='stable')
        loop = NodeLoop(DetectorConfig(**(detector or {})), frame_tau_s)
        cur_t: list[float] = []
        cur_x: list[np.ndarray] = []
        for k in order:
            tk = float(stream.t_ns[k] * 1e-9)
            h = loop.step(tk, hand[k], torso[k], bool(ok[k]))
            if loop.segmenter.in_movement:
                if h is not None and (not cur_t or tk > cur_t[-1]):  # the node skips untracked or repeated stamps
                    cur_t.append(tk)
                    cur_x.append(np.asarray(h, dtype=float))
            elif cur_t and loop.segmenter.state != HOLDING:  # a published movement may go on: same buffer
                out.append(BagMovement(np.asarray(cur_t), np.asarray(cur_x)))
                cur_t, cur_x = [], []
        if cur_t:
            out.append(BagMovement(np.asarray(cur_t), np.asarray(cur_x)))
    return out


def _partials(recognizer: Recognizer, t: np.ndarray, x: np.ndarray, trim_s: float, rate_hz: float,
              min_points: int, min_duration_s: float) -> list[tuple[float, str]]:
    """(time of the newest point, label) of each partial read-out, as the recognizer node makes them."""
    session = OnlineMovement(recognizer, trim_s, min_points, min_duration_s)
    last = -np.inf
    out = []
    for ti, xi in zip(t, x, strict=True):
        session.add(float(ti), xi)
        if rate_hz > 0 and ti - last < 1.0 / rate_hz:
            continue
        rec = session.partial()
        if rec is None:
            continue
        last = ti
        out.append((float(ti), rec.label))
    return out


def _letter(tag: Tag, name: str, partials: list[tuple[float, str]]) -> Letter:
    """A replay-report letter from partials: fractions from the tag's start, none after its end (as the report)."""
    early = [(float(np.clip((t - tag.start_s) / tag.duration_s, 0.0, 1.0)), label == tag.label)
             for t, label in partials if t <= tag.end_s + 0.05]
    return Letter(tag, pred={name: 'final'}, early={name: early})


def bag_early_curves(recognizer: Recognizer, bag: str | Path, tags: Sequence[Tag] | None = None,
                     rate_hz: float | None = None, fractions: Sequence[float] = EARLY_FRACTIONS) -> dict:
    """The early-recognition curves (see the module docstring) of ``recognizer`` on ``bag``'s tagged letters.

    ``rate_hz`` None: the graph's partial rate (recognition.yaml). Returns ``{'tag span': curve, 'graph': curve,
    'letters': n, 'unmatched': tags with no detected movement (wrong in the graph curve)}``.
    """
    bag = Path(bag)
    tags = list(tags) if tags is not None else read_tags(_tag_file(bag))
    detector, node = graph_parameters()
    rate = float(node['partial_rate_hz'] if rate_hz is None else rate_hz)
    movements = bag_movements(bag, detector)
    dims = int(recognizer.n_dims or 2)
    points_t = np.concatenate([m.t for m in movements]) if movements else np.zeros(0)
    points_x = np.concatenate([m.x for m in movements]) if movements else np.zeros((0, 3))
    span_letters, graph_letters, unmatched = [], [], 0
    for tag in tags:
        inside = (points_t >= tag.start_s) & (points_t <= tag.end_s)
        span = _partials(recognizer, points_t[inside], points_x[inside][:, :dims], 0.0, 0.0, 3, 0.0) \
            if inside.sum() >= 3 else []
        span_letters.append(_letter(tag, 'r', span))
        best = max(movements, key=lambda m: overlap(m.t[0], m.t[-1], tag.start_s, tag.end_s), default=None)
        if best is None or overlap(best.t[0], best.t[-1], tag.start_s, tag.end_s) <= 0:
            unmatched += 1
            graph_letters.append(_letter(tag, 'r', []))
            continue
        graph = _partials(recognizer, best.t, best.x, float(node['partial_trim_s']), rate, int(node['min_points']),
                          float(node['min_duration_s']))
        graph_letters.append(_letter(tag, 'r', graph))
    return {'tag span': early_curve(span_letters, 'r', fractions), 'graph': early_curve(graph_letters, 'r', fractions),
            'letters': len(tags), 'unmatched': unmatched, 'partial_rate_hz': rate}


def _tag_file(bag: Path) -> Path:
    for name in ('tags.xml', 'tags.csv'):
        if (bag / name).is_file():
            return bag / name
    raise FileNotFoundError(f'{bag}: no tags.xml or tags.csv (the letters to score)')


def plot_early_curves(panels: dict[str, dict[str, dict[str, float]]], path: str | Path, title: str = '') -> Path:
    """One panel per recognizer, one line per curve (``{label: {'0.5': accuracy, ...}}``, accuracy in [0, 1]);
    labels ending in ``before`` are drawn faint and dashed. Written through the project's one writer."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from movement_common.outputs import write_with

    fig, axes = plt.subplots(1, len(panels), figsize=(5.5 * len(panels), 4.2), sharey=True, squeeze=False)
    for ax, (name, curves) in zip(axes[0], panels.items(), strict=True):
        for i, (label, curve) in enumerate(curves.items()):
            xs = [float(f) for f in curve]
            ys = [100 * float(v) for v in curve.values()]
            before = label.endswith('before')
            ax.plot(xs, ys, marker='os^Dv'[i % 5], ls='--' if before else '-', alpha=0.45 if before else 1.0,
                    label=label)
        ax.axvline(0.5, color='0.5', lw=0.8, ls=':')
        ax.set_title(f'{name}{": " + title if title else ""}', fontsize=10)
        ax.set_xlabel('fraction of the letter seen')
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel('newest partial right, %')
    axes[0][-1].legend(fontsize=7, loc='lower right')
    path = Path(path)
    try:
        fig.tight_layout()
        write_with(path, lambda fh: fig.savefig(fh, dpi=90, format='png'), what='plot')
    finally:
        plt.close(fig)
    return path
