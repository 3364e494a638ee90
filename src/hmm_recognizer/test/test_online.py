"""Incremental early recognition of the HMM: causal features, exact forward variables, same finals as offline."""

from __future__ import annotations

import numpy as np
import pytest

from hmm_recognizer import online
from hmm_recognizer.recognizer import HmmRecognizer, _forward_log, _gaussian_logpdf, _with_background
from movement_common.datasets import load_lasa
from movement_common.model_io import load_model, save_model
from movement_common.online import BufferedStream, OnlineMovement
from movement_common.trajectory import Sample

SHAPES = ['Angle', 'CShape', 'GShape', 'Sshape', 'WShape']


@pytest.fixture(scope='module')
def data():
    return load_lasa((1, 2, 3), SHAPES), load_lasa((4, 5, 6, 7), SHAPES)


@pytest.fixture(scope='module')
def fitted(data):
    return HmmRecognizer('default').fit_samples(data[0])


def test_a_frame_never_changes_once_computed(data):
    """Causal: the frames of a prefix are the first frames of the whole letter (what makes a forward pass per point
    possible), and the streaming class yields what the batch function does."""
    s = data[1][0]
    whole = online.causal_features(s.t, s.x)
    for n in (50, 333, 700):
        head = online.causal_features(s.t[:n], s.x[:n])
        assert 0 < len(head) < len(whole)
        np.testing.assert_array_equal(head, whole[:len(head)])
    stream = online.CausalFeatures(2)
    counts = [stream.add(t, x) for t, x in zip(s.t, s.x, strict=True)]
    np.testing.assert_array_equal(np.asarray(stream.frames), whole)
    assert max(counts) <= 2 and sum(counts) == len(whole)  # O(new points): a LASA point (~250 Hz) adds 0 or 1 frame


def test_the_features_do_not_depend_on_size_or_position(data):
    s = data[1][1]
    np.testing.assert_allclose(online.causal_features(s.t, 0.01 * s.x + 3.0), online.causal_features(s.t, s.x),
                               atol=1e-9)


def test_the_forward_variables_advanced_frame_by_frame_equal_the_log_domain_forward_pass(fitted, data):
    models, bg, _ = fitted.state.online
    eps = fitted.config.outlier_prob
    f = online.causal_features(data[1][2].t, data[1][2].x)
    state = online.ForwardState(models, bg, eps)
    for row in f:
        state.advance(row)
    start, trans, means, variances = models
    c, k, d = means.shape
    covs = np.einsum('ckd,de->ckde', variances, np.eye(d)).reshape(-1, d, d)
    log_b = _gaussian_logpdf(f, means.reshape(-1, d), covs).reshape(c, k, -1).transpose(0, 2, 1)
    log_bg = _gaussian_logpdf(f, bg[0][None], np.diag(bg[1])[None])[0]
    exact = _forward_log(start, trans, _with_background(np.ascontiguousarray(log_b), log_bg, eps))
    np.testing.assert_allclose(state.loglik, exact, rtol=1e-9, atol=1e-6)


def test_a_session_gives_the_offline_final_and_reads_partials_from_the_stream(fitted, data):
    for s in data[1][:8]:
        session = OnlineMovement(fitted)
        for t, x in zip(s.t, s.x, strict=True):
            session.add(t, x)
        assert isinstance(session.stream, online.HmmStream)
        assert session.stream.forward.n == len(session.stream.features.frames) > 0
        final = session.final()
        offline = fitted.recognize(s.t, s.x)
        assert final.label == offline.label
        np.testing.assert_array_equal(final.scores, offline.scores)
        partial = session.partial()
        assert partial is not None and abs(partial.scores.sum() - 1.0) < 1e-9


def test_half_letters_are_recognized_online(fitted, data):
    right = 0
    for s in data[1]:
        session = OnlineMovement(fitted)
        for t, x in zip(s.t, s.x, strict=True):
            if t - s.t[0] > 0.5 * (s.t[-1] - s.t[0]):
                break
            session.add(t, x)
        right += session.partial().label == s.label
    assert right >= 0.75 * len(data[1])


def test_online_models_survive_the_model_file_and_older_files_fall_back(fitted, data, tmp_path):
    path = tmp_path / 'hmm.npz'
    fitted.save(path)
    loaded = HmmRecognizer.load(path)
    s = data[1][3]
    a, b = OnlineMovement(fitted), OnlineMovement(loaded)
    for t, x in zip(s.t[:500], s.x[:500], strict=True):
        a.add(t, x)
        b.add(t, x)
    np.testing.assert_array_equal(a.partial().scores, b.partial().scores)
    model = load_model(path)
    old = {k: v for k, v in model.arrays.items() if not k.startswith('online_')}
    save_model(tmp_path / 'old.npz', type(model)(model.kind, model.config, model.class_names, old, model.summary))
    older = HmmRecognizer.load(tmp_path / 'old.npz')
    session = OnlineMovement(older)
    assert isinstance(session.stream, BufferedStream)
    for t, x in zip(s.t[:500], s.x[:500], strict=True):
        session.add(t, x)
    np.testing.assert_array_equal(session.partial().scores, older.recognize(s.t[:500], s.x[:500], partial=True).scores)


@pytest.mark.slow
def test_a_one_dimensional_movement_streams_too(data):
    train = [type(s)(s.label, s.t, s.x[:, :1], s.source) for s in data[0]]
    rec = HmmRecognizer('default').fit_samples(train)
    s = data[1][0]
    session = OnlineMovement(rec)
    for t, x in zip(s.t[:400], s.x[:400, :1], strict=True):
        session.add(t, x)
    assert session.partial() is not None and session.stream.features.n_features == 3  # direction, speed, position


def _short_strokes(seed: int, per_class: int = 6) -> list[Sample]:
    """Three classes of 2-D strokes of 7-29 points at 100 Hz (0.06-0.28 s), shorter than the 20 Hz online
    features need (lag 3 plus a few frames) for the shortest: what a digit-pen or gesture set gives."""
    rng = np.random.default_rng(seed)
    out = []
    for label, angle in (('1', 0.0), ('7', 2.0), ('8', 4.0)):
        for _ in range(per_class):
            n = int(rng.integers(7, 30)) if label != '8' else int(rng.integers(7, 14))
            u = np.linspace(0.0, 1.0, n)
            x = np.column_stack([np.cos(angle * u) * u, np.sin(angle * u) * u + 0.1 * u ** 2])
            out.append(Sample(label, np.arange(n) / 100.0, x + rng.normal(0, 0.005, x.shape), f'{label}:{len(out)}'))
    return out


def test_examples_too_short_for_the_online_features_still_train_the_hmm():
    """Short examples: the offline model is trained, the online features run at a rate that gives every class
    frames (a warning says so), and a movement in progress reads partials from the stream."""
    train, test = _short_strokes(0), _short_strokes(1, per_class=3)
    with pytest.warns(RuntimeWarning, match='online features at'):
        rec = HmmRecognizer('default').fit_samples(train)
    assert rec.config.online.rate_hz > online.FEATURE_DEFAULTS['rate_hz']
    assert sum(rec.recognize(s.t, s.x).label == s.label for s in test) >= 8
    session = OnlineMovement(rec)
    for t, x in zip(test[0].t, test[0].x, strict=True):
        session.add(t, x)
    assert isinstance(session.stream, online.HmmStream) and session.partial() is not None


def test_examples_too_short_at_their_own_rate_fall_back_to_rescored_partials():
    """A class whose every example is a few points: no online models at all (a warning), partials rescore."""
    train = [s if s.label != '8' else Sample(s.label, s.t[:4], s.x[:4], s.source) for s in _short_strokes(2)]
    with pytest.warns(RuntimeWarning, match='rescore the movement so far'):
        rec = HmmRecognizer('default').fit_samples(train)
    assert rec.summary['online'].get('skipped')
    session = OnlineMovement(rec)
    for t, x in zip(train[0].t, train[0].x, strict=True):
        session.add(t, x)
    assert isinstance(session.stream, BufferedStream) and session.partial() is not None
