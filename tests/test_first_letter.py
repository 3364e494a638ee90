"""movrec.lab.first_letter: the first LETTER a robot is told, offline, with and without the completion judge."""

from pathlib import Path

import pytest

from movement_common.tags import read_tags
from movrec.lab.first_letter import bag_events, summarize
from movrec.lab.house_analysis import load_default_models

BAG = Path(__file__).resolve().parents[1] / 'bags' / 'lasa_short'


@pytest.mark.slow
def test_the_judge_brings_the_first_letter_sooner_and_it_stands():
    models = load_default_models()
    tags = read_tags(BAG / 'tags.xml')
    plain = summarize(bag_events(BAG, models, None), tags)
    judged = summarize(bag_events(BAG, models, models['hmm']), tags)
    for s in (plain, judged):
        assert s['letters'] == 10 and s['false_letters'] == 0 and s['corrected'] == 0 and s['retracted'] == 0
    assert judged['first_right'] == plain['first_right'] >= 8
    assert judged['final_right'] == plain['final_right']
    assert judged['first_letter_ms_p50'] <= plain['first_letter_ms_p50'] - 50, (plain, judged)
    assert plain['first_letter_ms_p50'] >= 250  # without it: the pen's lift, 0.27-0.43 s after the letter
