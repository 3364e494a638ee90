"""Reference recognizers that the DMP and HMM recognizers are measured against.

:class:`DtwNearestNeighbour` is dynamic time warping 1-nearest-neighbour over
every training example (dtaidistance's C implementation, Sakoe-Chiba band),
on the same preprocessed trajectories as the other recognizers.
"""

from __future__ import annotations

import numpy as np

from .recognizer import Recognizer, softmax
from .selection import PREPROCESSING_CHOICES


class DtwNearestNeighbour(Recognizer):
    """DTW-1NN; ``auto`` chooses only the preprocessing (thesis or one that keeps levels and relative sizes)."""

    kind = 'dtw'
    config_names = ('default', 'auto')

    @classmethod
    def make_config(cls, name: str, **overrides) -> dict:
        if name not in cls.config_names:
            raise ValueError(f'unknown dtw configuration {name!r}')
        return {'window': 15, 'temperature': None, 'translate': 'start', 'scale': 'range', **overrides}

    @classmethod
    def selection_grid(cls) -> list[tuple[str, list[dict]]]:
        return [('preprocessing', PREPROCESSING_CHOICES)]

    def _fit(self, trajectories, labels):
        self._templates = [np.ascontiguousarray(x, dtype=np.double) for x in trajectories]
        self._template_class = np.array([self.class_names.index(label) for label in labels])
        # Score temperature: the median distance to the nearest other-class template.
        if self.config['temperature'] is None:
            d = [sorted(self._distances(x))[1] if len(self._templates) > 1 else 1.0 for x in self._templates[:30]]
            self.config['temperature'] = float(np.median(d)) or 1.0
        return {'templates': len(self._templates)}

    def _distances(self, x: np.ndarray) -> np.ndarray:
        from dtaidistance import dtw_ndim

        x = np.ascontiguousarray(x, dtype=np.double)
        n = len(self._templates)
        # One C call for the query against every template (the first row of a block matrix).
        return np.asarray(dtw_ndim.distance_matrix_fast(
            [x, *self._templates], window=int(self.config['window']), block=((0, 1), (1, n + 1)),
            compact=True), dtype=float)

    def class_scores(self, x: np.ndarray) -> np.ndarray:
        d = self._distances(x)
        best = np.full(len(self.class_names), np.inf)
        np.minimum.at(best, self._template_class, d)
        return softmax(-best / float(self.config['temperature']))

    def get_arrays(self):
        return {'templates': np.stack(self._templates), 'template_class': self._template_class}

    def set_arrays(self, arrays):
        self._templates = [np.ascontiguousarray(t) for t in arrays['templates']]
        self._template_class = np.asarray(arrays['template_class'], dtype=int)

    def n_learned_parameters(self) -> int:
        return int(sum(t.size for t in self._templates) / max(1, len(self.class_names)))
