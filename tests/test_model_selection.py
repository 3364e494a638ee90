"""Model selection (`movrec train` with config auto) and data that is not LASA: 1-D, 6-D, bad training sets."""

import json
import shutil

import numpy as np
import pytest

from dmp_recognizer.recognizer import DmpRecognizer
from hmm_recognizer.recognizer import HmmRecognizer
from movement_common.datasets import load_data, load_labelled_dir, load_lasa, write_labelled_dir, write_split
from movement_common.model_io import load_model
from movement_common.selection import SelectionError, check_training_set, stratified_folds
from movement_common.trajectory import Sample, TrajectoryError, normalize_positions
from movrec.cli import main

pytestmark = pytest.mark.slow  # minutes of training: the full run, not --quick


def _family(n_classes: int, per_class: int, dims: int, seed: int, level: bool = False) -> list[Sample]:
    """Seeded movements: class c oscillates c + 1 times in its own channel mix; with ``level`` the classes
    come in pairs that differ only in a constant offset of the first channel (gravity in an accelerometer)."""
    rng = np.random.default_rng(seed)
    mix = rng.normal(size=(n_classes, dims))
    out = []
    for c in range(n_classes):
        cycles = (c // 2 if level else c) + 1
        for _ in range(per_class):
            duration = rng.uniform(0.5, 3.0)
            t = np.sort(rng.uniform(0, duration, int(rng.uniform(30, 120))))
            t = np.concatenate([[0.0], t, [duration]])
            u = t / duration
            u = u + 0.05 * np.sin(np.pi * u) * rng.normal()
            x = np.outer(np.sin(2 * np.pi * cycles * u + rng.normal(0, 0.2)), mix[c if not level else c // 2])
            if level:
                x[:, 0] += 9.81 * (c % 2)
            out.append(Sample(f'c{c}', t, x + rng.normal(0, 0.02, x.shape) + (0 if level else rng.normal(0, 1, dims))))
    return out


def _write_set(samples: list[Sample], root, n_train: int):
    files = write_labelled_dir(samples, root)
    seen: dict[str, int] = {}
    train, test = [], []
    for f, s in zip(files, samples, strict=True):
        seen[s.label] = seen.get(s.label, 0) + 1
        (train if seen[s.label] <= n_train else test).append(f)
    write_split(root, train, test)
    return root


@pytest.mark.parametrize('kind', ['dmp', 'hmm'])
def test_selection_never_looks_at_the_test_split(tmp_path, kind):
    """Poisoning every test label (test files moved to another class) leaves the choice and the CV figures alone."""
    root = _write_set(_family(4, 6, 2, seed=1), tmp_path / 'set', n_train=3)
    model_a, model_b = tmp_path / 'a.npz', tmp_path / 'b.npz'
    assert main(['train', '--recognizer', kind, '--data', str(root), '--out', str(model_a)]) == 0
    split = json.loads((root / 'split.json').read_text())
    labels = sorted(p.name for p in root.iterdir() if p.is_dir())
    moved = []
    for rel in split['test']:
        label, name = rel.split('/')
        wrong = labels[(labels.index(label) + 1) % len(labels)]
        shutil.move(root / rel, root / wrong / f'poisoned_{name}')
        moved.append(f'{wrong}/poisoned_{name}')
    (root / 'split.json').write_text(json.dumps({'train': split['train'], 'test': moved}))
    assert {s.label for s in load_data(str(root), 'test')} == set(labels)  # the test labels are all wrong now
    assert main(['train', '--recognizer', kind, '--data', str(root), '--out', str(model_b)]) == 0
    a, b = load_model(model_a).summary['selection'], load_model(model_b).summary['selection']
    assert a['choice'] == b['choice']
    assert [c['cv_correct'] for c in a['candidates']] == [c['cv_correct'] for c in b['candidates']]
    assert a['n_train'] == 12 and a['folds'] == 3 and a['scheme'] == 'leave-one-out'


def test_train_prints_candidates_choice_and_time_and_stores_them(tmp_path, capsys):
    root = _write_set(_family(3, 5, 2, seed=2), tmp_path / 'set', n_train=3)
    model = tmp_path / 'dmp.npz'
    assert main(['train', '--recognizer', 'dmp', '--data', str(root), '--out', str(model)]) == 0
    out = capsys.readouterr().out
    assert 'CV' in out and 'chosen:' in out and 'selection took' in out
    meta = load_model(model)
    sel = meta.summary['selection']
    assert meta.config['config_name'] == 'auto'
    assert len(sel['candidates']) >= 10 and all(0 <= c['cv_accuracy'] <= 1 for c in sel['candidates'])
    assert set(sel['choice']) <= set(meta.config)
    assert all(meta.config[k] == v for k, v in sel['choice'].items())
    # LASA keeps the LASA-tuned default unless asked, and --config default never selects.
    assert main(['train', '--recognizer', 'dmp', '--config', 'default', '--data', str(root), '--out', str(model)]) == 0
    assert 'selection' not in load_model(model).summary


@pytest.mark.parametrize('cls', [DmpRecognizer, HmmRecognizer])
@pytest.mark.parametrize('dims', [1, 6])
def test_one_and_six_dimensional_data_train_and_recognize(cls, dims, tmp_path):
    samples = _family(4, 6, dims, seed=3 + dims)
    train = [s for i, s in enumerate(samples) if i % 6 < 3]
    test = [s for i, s in enumerate(samples) if i % 6 >= 3]
    rec = cls('auto').fit_samples(train)
    right = sum(rec.recognize(s.t, s.x).label == s.label for s in test)
    assert right >= 9, f"{right} of 12"  # chance is 3
    rec.save(tmp_path / 'm.npz')
    again = cls.load(tmp_path / 'm.npz')
    assert again.preprocessing == rec.preprocessing and again.n_dims == dims
    s = test[0]
    np.testing.assert_allclose(again.recognize(s.t, s.x).scores, rec.recognize(s.t, s.x).scores, atol=1e-9)


def test_selection_keeps_the_absolute_level_when_it_tells_classes_apart():
    """Pairs of classes that differ only by a constant offset (gravity): the thesis start translation cannot
    tell them apart, selection keeps the level and does."""
    samples = _family(4, 6, 3, seed=7, level=True)
    train = [s for i, s in enumerate(samples) if i % 6 < 3]
    test = [s for i, s in enumerate(samples) if i % 6 >= 3]
    default = DmpRecognizer('default').fit_samples(train)
    auto = DmpRecognizer('auto').fit_samples(train)
    acc = {name: np.mean([r.recognize(s.t, s.x).label == s.label for s in test])
           for name, r in (('default', default), ('auto', auto))}
    assert auto.config['translate'] == 'none'
    assert acc['auto'] >= 0.9 and acc['default'] <= 0.75, acc


def test_one_class_is_a_clear_error(tmp_path, capsys):
    samples = [s for s in _family(2, 4, 2, seed=4) if s.label == 'c0']
    with pytest.raises(SelectionError, match='only one class'):
        check_training_set(samples)
    write_labelled_dir(samples, tmp_path / 'one')
    for config in ('auto', 'default'):
        assert main(['train', '--recognizer', 'hmm', '--config', config, '--data', str(tmp_path / 'one'),
                     '--split', 'all', '--out', str(tmp_path / 'm.npz')]) == 2
        assert 'only one class' in capsys.readouterr().err
    assert not (tmp_path / 'm.npz').exists()


@pytest.mark.parametrize('cls', [DmpRecognizer, HmmRecognizer])
def test_one_example_per_class_falls_back_to_default(cls):
    samples = _family(3, 1, 2, seed=5)
    assert stratified_folds([s.label for s in samples])[1] == 0
    rec = cls('auto').fit_samples(samples)
    assert 'single example' in rec.summary['selection']['skipped']
    assert rec.config == cls('default').config
    s = samples[1]
    assert rec.recognize(s.t, s.x).label == s.label


@pytest.mark.parametrize('cls', [DmpRecognizer, HmmRecognizer])
def test_a_channel_constant_everywhere_trains_and_recognizes(cls):
    samples = _family(3, 5, 2, seed=6)
    for s in samples:
        s.x = np.column_stack([s.x, np.full(len(s.t), 4.2)])
    rec = cls('auto').fit_samples(samples[::2] + samples[1::2][:3])
    s = samples[1]
    r = rec.recognize(s.t, s.x)
    assert np.all(np.isfinite(r.scores)) and abs(r.scores.sum() - 1) < 1e-6


def test_nan_is_a_clear_error(tmp_path, capsys):
    samples = _family(2, 4, 2, seed=8)
    bad = Sample(samples[0].label, samples[0].t, samples[0].x.copy())
    bad.x[3, 1] = np.nan
    with pytest.raises(TrajectoryError, match='non-finite'):
        DmpRecognizer('auto').fit_samples([*samples, bad])
    files = write_labelled_dir(samples, tmp_path / 'set')
    text = files[0].read_text().splitlines()
    cells = text[4].split(',')
    cells[2] = 'nan'
    text[4] = ','.join(cells)
    files[0].write_text('\n'.join(text) + '\n')
    assert main(['train', '--recognizer', 'dmp', '--data', str(tmp_path / 'set'), '--out',
                 str(tmp_path / 'm.npz')]) == 2
    err = capsys.readouterr().err
    assert f'{files[0]}:5' in err and 'NaN' in err
    with pytest.raises(ValueError):
        load_labelled_dir(tmp_path / 'set')


def test_normalization_variants_keep_what_the_thesis_throws_away():
    t = np.linspace(0, 1, 50)
    x = np.column_stack([np.sin(2 * np.pi * t), 0.01 * np.cos(2 * np.pi * t), np.full(50, 9.81)])
    thesis = normalize_positions(x)
    assert np.ptp(thesis[:, 1]) == pytest.approx(1.0)            # the 1 % channel blown up to full size
    floor = normalize_positions(x, scale='floor')
    assert np.ptp(floor[:, 1]) == pytest.approx(0.1, rel=0.02)           # magnified at most as a 10 % channel
    joint = normalize_positions(x, scale='joint')
    assert np.ptp(joint[:, 1]) == pytest.approx(0.01, rel=0.02) and np.ptp(joint[:, 0]) == pytest.approx(1)
    level = normalize_positions(x, translate='none', scale='joint')
    assert level[0, 2] == pytest.approx(9.81 / np.ptp(x[:, 0]), rel=1e-9)  # the gravity level survives
    assert np.all(thesis[:, 2] == 0) and np.all(floor[:, 2] == 0)
    with pytest.raises(ValueError, match='translate'):
        normalize_positions(x, translate='centre')


def test_development_sets_are_seeded_and_carry_their_split(tmp_path):
    from movrec.lab.devsets import make_set

    a = make_set('imu6d', tmp_path / 'a', seed=3)
    b = make_set('imu6d', tmp_path / 'b', seed=3)
    split = json.loads((a / 'split.json').read_text())
    assert split == json.loads((b / 'split.json').read_text())
    assert not set(split['train']) & set(split['test']) and len(split['train']) == len(split['test']) == 48
    first = split['train'][0]
    assert (a / first).read_text() == (b / first).read_text()
    train, test = load_data(str(a), 'train'), load_data(str(a), 'test')
    assert len(train) == 48 and len({s.label for s in train}) == 8 and train[0].dims == 6
    assert {s.source for s in train}.isdisjoint({s.source for s in test})
    assert 'split.json' in (a / 'README.md').read_text()


def _fast_oscillations(seed: int) -> list[Sample]:
    """Three classes of 4, 5 and 6 oscillations of x against y in 0.5-0.8 s at 100 Hz: 5 to 12 Hz, which a
    Gaussian smoothing of 0.05 s (the defaults' raw smoothing) all but erases (it keeps under 4 % of 8 Hz)."""
    rng = np.random.default_rng(seed)
    out = []
    for cycles in (4, 5, 6):
        for _ in range(6):
            duration = rng.uniform(0.5, 0.8)
            t = np.arange(0.0, duration, 0.01)
            u = t / t[-1]
            x = np.column_stack([np.sin(np.pi * u), np.sin(2 * np.pi * cycles * u + rng.normal(0, 0.2))])
            out.append(Sample(f'osc{cycles}', t, x * rng.uniform(0.1, 0.3) + rng.normal(0, 0.003, x.shape)))
    return out


def test_hmm_selection_turns_the_raw_smoothing_off_for_quick_oscillations():
    samples = _fast_oscillations(seed=11)
    train = [s for i, s in enumerate(samples) if i % 6 < 3]
    test = [s for i, s in enumerate(samples) if i % 6 >= 3]
    auto = HmmRecognizer('auto', prefix_fractions=[], online=None).fit_samples(train)
    assert auto.config['smooth_s'] == 0.0, auto.summary['selection']['choice']
    assert np.mean([auto.recognize(s.t, s.x).label == s.label for s in test]) >= 0.85


def test_the_writers_set_transforms_only_its_test_people(tmp_path):
    """lasa-writers: its training letters are LASA's as written (same duration); every test letter is
    another person's: turned by 15-35 degrees against the same demonstration."""
    from movement_common.trajectory import preprocess
    from movrec.lab.devsets import make_set

    root = make_set('lasa-writers', tmp_path / 'w', seed=0)
    train, test = load_data(str(root), 'train'), load_data(str(root), 'test')
    assert len(train) == 90 and len(test) == 120
    lasa = {(s.label, round(s.t[-1] - s.t[0], 6)): s for s in load_lasa()}

    def heading(x):  # direction from start to the point farthest from it
        d = x - x[0]
        far = d[np.argmax(np.linalg.norm(d, axis=1))]
        return np.degrees(np.arctan2(far[1], far[0]))

    matched = [lasa.get((s.label, round(s.t[-1] - s.t[0], 6))) for s in train]
    assert all(m is not None for m in matched)  # same demonstrations, same timing
    turns = []
    for s in test:
        candidates = [o for o in lasa.values() if o.label == s.label]
        x = preprocess(s.t, s.x, scale='joint')[1]
        turns.append(min(abs((heading(x) - heading(preprocess(o.t, o.x, scale='joint')[1]) + 180) % 360 - 180)
                         for o in candidates))
    assert np.median(turns) > 10


def _other_writers(samples: list[Sample], seed: int) -> list[Sample]:
    """The same letters written by other people: turned by 20-30 degrees either way, one axis stretched."""
    rng = np.random.default_rng(seed)
    out = []
    for s in samples:
        a = np.deg2rad(rng.uniform(20, 30) * rng.choice([-1, 1]))
        turn = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        out.append(Sample(s.label, s.t, (s.x @ turn.T) * rng.uniform(0.8, 1.25, 2), s.source))
    return out


@pytest.mark.parametrize('kind', ['dmp', 'hmm'])
def test_writer_variations_recognize_other_writers(kind):
    """Training copies turned and re-proportioned as other people write (``augment_writers``) recognize letters
    written turned and stretched far better than the same model without them; ``auto`` adds them, since the
    held-out training letters (the same writers) are not clearly better without."""
    from movement_common.metrics import evaluate
    from movrec.registry import recognizer_class

    shapes = ['Angle', 'CShape', 'GShape', 'JShape', 'Sshape', 'WShape', 'Zshape', 'Leaf_1']
    train = load_lasa(demos=(1, 2, 3), shapes=shapes)
    test = _other_writers(load_lasa(demos=(4, 5, 6, 7), shapes=shapes), seed=4)
    cls = recognizer_class(kind)
    copies = cls.auto_prefer['augment_writers']
    plain = evaluate(cls('default').fit_samples(train), test).accuracy
    varied = evaluate(cls('default', augment_writers=copies).fit_samples(train), test).accuracy
    assert varied >= plain + 0.1, (plain, varied)
    if kind == 'dmp':  # the HMM's selection is the same code, at a minute's cost
        auto = cls('auto').fit_samples(train)
        assert auto.config['augment_writers'] == copies
        assert auto.summary['selection']['candidates'][-1]['stage'] == 'writers'


def test_dmp_cross_validation_in_one_go_scores_writer_probes_as_fits_per_fold():
    """The writer probes (copies of held-out examples as other people write them) are scored by the model of
    their origin's fold: the DMP's one-distance-matrix cross-validation decides as fitting per fold does, for
    the examples and for the probes."""
    from movement_common.recognizer import Recognizer
    from movement_common.selection import writer_probes
    from movement_common.trajectory import preprocess_sample

    samples = load_lasa(demos=(1, 2, 3), shapes=['Angle', 'CShape', 'GShape', 'Sshape'])
    xs = [preprocess_sample(s) for s in samples]
    labels = [s.label for s in samples]
    folds, k = stratified_folds(labels)
    probes = writer_probes(xs, 2, 30.0, 'start', 'range')
    assert len(probes) == 2 * len(xs) and {i for i, _ in probes} == set(range(len(xs)))
    lean = {'augment': 0, 'prefix_fractions': [], 'prefix_copies': 0}
    fast = DmpRecognizer.cross_validated_logits('default', lean, xs, labels, folds, k, probes=probes)
    per_fold = Recognizer.cross_validated_logits.__func__(DmpRecognizer, 'default', lean, xs, labels, folds, k,
                                                          probes=probes)
    assert fast.shape == (3 * len(xs), 4)
    np.testing.assert_array_equal(fast.argmax(axis=1), per_fold.argmax(axis=1))
    np.testing.assert_array_equal(np.argsort(fast, axis=1), np.argsort(per_fold, axis=1))
    # a probe is its origin turned and re-proportioned, not a copy of it
    assert min(np.abs(x - xs[i]).max() for i, x in probes) > 0.01


@pytest.mark.timeout(900)  # 10 s of CPU, minutes of wall time on the loaded machine
def test_the_writer_variations_are_judged_on_held_out_letters_as_other_people_write_them():
    """LASA's canonical training letters: each shape's three come from one writer, so the held-out ones are no
    better recognized with the writer variations (fewer right, wider NLL: the selection dropped them), but
    written as other people would write them they are; ``auto`` keeps the variations, and the report says on
    how many probes the decision was taken."""
    from movement_common.datasets import load_lasa_split

    auto = DmpRecognizer('auto').fit_samples(load_lasa_split('train'))
    cands = auto.summary['selection']['candidates']
    without, with_writers = cands[-2], cands[-1]
    assert (without['stage'], with_writers['stage']) == ('as writers', 'writers')
    assert without['writer_probes'] == with_writers['writer_probes'] == 2 * 90
    assert with_writers['cv_correct'] <= without['cv_correct']
    assert with_writers['writer_probes_correct'] >= without['writer_probes_correct'] + 10
    assert auto.config['augment_writers'] == DmpRecognizer.auto_prefer['augment_writers']


def _results(n: int, wrong: list[int], probes: int, probes_wrong: list[int]) -> tuple[np.ndarray, np.ndarray]:
    right = np.ones(n + probes, dtype=bool)
    right[wrong] = False
    right[[n + i for i in probes_wrong]] = False
    return right, np.where(right, 0.1, 2.0)


def test_a_loss_on_the_training_peoples_letters_is_not_outvoted_by_a_few_probes():
    """The writers decision weighs each held-out example as much as its two probes together: five more of 90
    training letters wrong for eleven more of 180 probes right (lasa-1d's HMM) keeps the plain model; four more
    wrong for 48 more right (lasa-writers' HMM) takes the variations."""
    from movement_common.selection import clearly_better, weigh_writers

    without, with_writers = _results(90, list(range(8)), 180, list(range(60))), \
        _results(90, list(range(13)), 180, list(range(49)))
    assert not clearly_better(weigh_writers(with_writers, 90), weigh_writers(without, 90))
    without, with_writers = _results(90, list(range(4)), 180, list(range(78))), \
        _results(90, list(range(8)), 180, list(range(30)))
    assert clearly_better(weigh_writers(with_writers, 90), weigh_writers(without, 90))
    assert weigh_writers(without, 90)[0].shape == (2 * 90 + 180,)
