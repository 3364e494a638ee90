"""Early recognition offline on a bag's own hand trajectories (movrec/lab/early_bag.py), as the graph would see them."""

import json
from pathlib import Path

import numpy as np
import pytest

from movement_common.tags import Tag, read_tags
from movement_ros.model_paths import default_model_path
from movrec.cli import main
from movrec.lab.early_bag import bag_early_curves, bag_movements, graph_parameters
from movrec.registry import load_recognizer

BAG = Path(__file__).resolve().parents[1] / 'bags' / 'lasa_short'


@pytest.fixture(scope='module')
def hmm():
    return load_recognizer(default_model_path('hmm'))


def test_the_detector_gives_one_movement_per_letter_starting_before_it():
    """The node's samples: one movement per tag, at the Kinect's 30 Hz, from the instant the detector went active
    (before the letter: the end of the arm's approach) to after its end."""
    detector, node = graph_parameters()
    assert detector['merge_gap_s'] == 1.0 and node['partial_trim_s'] == 0.3  # read from recognition.yaml
    tags = read_tags(BAG / 'tags.xml')
    moves = bag_movements(BAG, detector)
    assert len(moves) == len(tags) == 10
    for m, tag in zip(moves, sorted(tags, key=lambda t: t.start_s), strict=True):
        assert np.all(np.diff(m.t) > 0) and m.x.shape == (len(m.t), 3)
        assert tag.start_s - 0.6 < m.t[0] < tag.start_s + 0.1 and m.t[-1] > tag.end_s - 0.1
        assert 25 < 1 / np.median(np.diff(m.t)) < 35


@pytest.mark.slow
def test_bag_curves_rise_to_the_final_and_a_missed_letter_counts_wrong(hmm):
    tags = read_tags(BAG / 'tags.xml')
    curves = bag_early_curves(hmm, BAG, tags)
    assert curves['letters'] == 10 and curves['unmatched'] == 0 and curves['partial_rate_hz'] == 10.0
    for name in ('tag span', 'graph'):
        c = curves[name]
        assert list(c) == [f'{f / 10:.1f}' for f in range(1, 11)]
        assert c['1.0'] >= 0.9 and c['0.1'] < c['1.0'], (name, c)
    # A tag where nobody moved: no movement, no partial, wrong at every fraction.
    quiet = Tag(tags[0].label, tags[-1].end_s + 30.0, tags[-1].end_s + 35.0)
    with_quiet = bag_early_curves(hmm, BAG, [*tags, quiet])
    assert with_quiet['unmatched'] == 1
    assert with_quiet['graph']['1.0'] == pytest.approx(curves['graph']['1.0'] * 10 / 11, abs=1e-4)  # rounded


def test_evaluate_prints_and_stores_the_bag_curves(tmp_path, capsys):
    out = tmp_path / 'e.json'
    assert main(['evaluate', '--model', str(default_model_path('dmp')), '--data', 'lasa', '--split', 'test',
                 '--early-bag', str(BAG), '--json', str(out)]) == 0
    text = capsys.readouterr().out
    assert f'early recognition on {BAG} (tag span)' in text and '(graph)' in text
    stored = json.loads(out.read_text())['early_bag']
    assert stored['bag'] == str(BAG) and stored['graph']['1.0'] >= 0.8


def test_the_figure_is_a_png_with_one_panel_per_recognizer(tmp_path):
    from movrec.lab.early_bag import plot_early_curves

    curve = {'0.5': 0.8, '1.0': 0.9}
    path = plot_early_curves({'DMP': {'offline': curve}, 'HMM': {'offline': curve, 'graph before': curve}},
                             tmp_path / 'early.png')
    data = path.read_bytes()
    assert data[:8] == b'\x89PNG\r\n\x1a\n'
    width = int.from_bytes(data[16:20], 'big')
    assert width > 900  # two panels of 5.5 inches at 90 dpi
