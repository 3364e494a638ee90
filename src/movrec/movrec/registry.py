"""Recognizer kinds by name, imported lazily so that one missing package does not break the others."""

from __future__ import annotations

import importlib

from movement_common.model_io import ModelFileError, load_model
from movement_common.recognizer import Recognizer

RECOGNIZERS = {
    'dmp': 'dmp_recognizer.recognizer:DmpRecognizer',
    'hmm': 'hmm_recognizer.recognizer:HmmRecognizer',
    'dtw': 'movement_common.baselines:DtwNearestNeighbour',
}


def recognizer_class(kind: str) -> type[Recognizer]:
    try:
        module, name = RECOGNIZERS[kind].split(':')
    except KeyError:
        raise ValueError(f'unknown recognizer {kind!r}; use one of {", ".join(RECOGNIZERS)}') from None
    return getattr(importlib.import_module(module), name)


def load_recognizer(path) -> Recognizer:
    """Load any model file, whatever recognizer wrote it."""
    model = load_model(path)
    if model.kind not in RECOGNIZERS:
        raise ModelFileError(f'{path}: unknown recognizer kind {model.kind!r}')
    return recognizer_class(model.kind).from_model_file(model, source=str(path))
