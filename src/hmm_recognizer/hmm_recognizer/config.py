"""The HMM recognizer's configuration, typed and validated (:mod:`movement_common.hyperparameters`).

:class:`HmmConfig` is every setting of :class:`~hmm_recognizer.recognizer.HmmRecognizer` with its type,
default (``default``'s, whose choices the recognizer's module docstring explains), range and a one-line doc;
:data:`PRESETS` are the named configurations. Settings are given as keywords of the recognizer
(``HmmRecognizer('default', n_states=20)``), written to and read from model files in their JSON form
(:meth:`~movement_common.hyperparameters.Hyperparameters.get_params`), and varied by the selection grid;
every way in is checked here, so a wrong name, type or range is one :class:`ConfigError` naming the setting.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from movement_common.hyperparameters import ConfigError, Hyperparameters, param
from movement_common.trajectory import RESAMPLINGS, SCALINGS, TRANSLATIONS

from .online import FEATURE_DEFAULTS

__all__ = ['PRESETS', 'ConfigError', 'HmmConfig', 'OnlineConfig', 'preset']


@dataclass(frozen=True)
class OnlineConfig(Hyperparameters):
    """Incremental early recognition (:mod:`hmm_recognizer.online`): causal features and their class HMMs."""

    kind: ClassVar[str] = 'hmm online'

    rate_hz: float = param(FEATURE_DEFAULTS['rate_hz'], 'rate the hand is resampled to before the features, Hz '
                           '(raised at training when a class has no example that long)', above=0.0)
    lag: int = param(FEATURE_DEFAULTS['lag'], 'frames of the smoothing derivative on either side: a frame is '
                     'final this many frames after it', low=1)
    speed_floor: float = param(FEATURE_DEFAULTS['speed_floor'], 'slow-stroke direction damping, as a fraction '
                               'of the running RMS speed', low=0.0)
    log_speed: bool = param(FEATURE_DEFAULTS['log_speed'], 'add the log of the speed relative to its running '
                            'RMS (a loop from a line)')
    position: float = param(FEATURE_DEFAULTS['position'], 'weight of the position within what has been written '
                            '(0: no position features)', low=0.0)
    n_states: int = param(20, 'hidden states of each online class model', low=1)
    jitter_copies: int = param(2, 'sensor-jittered copies of each training letter the online models also learn',
                               low=0)
    jitter: float = param(0.02, 'size of that jitter, as a fraction of the letter', low=0.0)

    def features(self) -> dict[str, Any]:
        """Keyword arguments of :class:`~hmm_recognizer.online.CausalFeatures`."""
        return {name: getattr(self, name) for name in FEATURE_DEFAULTS}


_ONLINE_DEFAULT = OnlineConfig()


@dataclass(frozen=True)
class HmmConfig(Hyperparameters):
    """Every setting of the HMM recognizer; the defaults are the ``default`` configuration's."""

    kind: ClassVar[str] = 'hmm'

    # model
    n_states: int = param(12, 'hidden states of every class model (all classes share it)', low=1)
    topology: str = param('left-right', 'ergodic (thesis: random start, any transition) or left-right (Bakis: '
                          'stay, next or skip one; start in the first state)', choices=('ergodic', 'left-right'))
    covariance_type: str = param('diag', 'emission covariances, full or diagonal', choices=('full', 'diag'))
    # observations
    smooth: float = param(5.0, 'Gaussian smoothing of the preprocessed positions before the features, in '
                          'samples (0: none)', low=0.0)
    velocity_scale: float = param(0.2, 'weight of the smoothed velocity features (0: positions only)', low=0.0)
    noise_compensation: bool = param(True, "add the query's estimated white-noise variance, through the feature "
                                     'filters, to every emission variance')
    outlier_prob: float = param(1e-3, 'weight of a broad background density mixed into every emission (bounds '
                                'emission ratios; 0: none)', low=0.0, below=1.0)
    # EM
    covar_floor: float = param(1e-4, 'lowest eigenvalue of every covariance, in every M-step and after',
                               above=0.0)
    covars_prior: float = param(1e-2, "hmmlearn's covariance prior (MAP estimation, as the thesis's pmtk3)",
                                low=0.0)
    n_iter: int = param(20, 'most EM iterations per fit', low=1)
    tol: float = param(1e-2, 'EM stops when the log-likelihood gains less than this', low=0.0)
    n_restarts: int = param(1, 'EM fits kept per class model (the most likely one wins)', low=1)
    max_attempts: int = param(3, 'most EM fits tried per class model when fits fail or leave states unvisited',
                              low=1)
    em_implementation: str = param('scaling', "hmmlearn's forward-backward implementation in EM",
                                   choices=('scaling', 'log'))
    seed: int = param(0, 'seed of the initialisation, augmentation and online jitter', low=0)
    # scoring
    forward: str = param('scaled', 'forward pass at recognition: scaled (fast, exact with a background) or '
                         'log (exact log domain)', choices=('scaled', 'log'))
    end_states: int = param(0, 'a movement must end in the last this many states (0: anywhere)', low=0)
    temperature: float | None = param(None, 'score temperature; null: fitted on training letters left out one '
                                      'at a time', above=0.0)
    # early recognition
    prefix_fractions: tuple[float, ...] = param((0.3, 0.45, 0.6, 0.75, 0.9), 'beginnings (fractions of a '
                                                'letter) that get a model of their own per class', above=0.0,
                                                high=1.0)
    online: OnlineConfig | None = param(  # noqa: RUF009 - a frozen dataclass: immutable, shared safely
        _ONLINE_DEFAULT, 'incremental early recognition (null: partials rescore the movement so far)')
    # preprocessing (movement_common.trajectory.preprocess)
    smooth_s: float = param(0.05, 'Gaussian smoothing of the raw trajectory before preprocessing, seconds',
                            low=0.0)
    translate: str = param('start', 'how preprocessing moves a trajectory', choices=TRANSLATIONS)
    scale: str = param('range', 'how preprocessing scales a trajectory', choices=SCALINGS)
    resample: str = param('time', 'how preprocessing spaces the points: equal times, or equal path lengths (arc)',
                          choices=RESAMPLINGS)
    # training copies
    augment_copies: int = param(0, 'noisy / broken-pen training copies of each letter', low=0)
    augment_snr_db: tuple[float, float] = param((10.0, 40.0), 'range of their signal-to-noise ratio, dB')
    augment_writers: int = param(0, 'training copies of each letter as other people would write it', low=0)
    writer_degrees: float = param(30.0, 'how far those copies turn, degrees', low=0.0)

    def check(self) -> None:
        lo, hi = self.augment_snr_db
        if lo > hi:
            raise ConfigError(f'augment_snr_db must be a range [low, high], not {list(self.augment_snr_db)}',
                              'augment_snr_db')
        if self.end_states > self.n_states:
            raise ConfigError(f'end_states ({self.end_states}) cannot exceed n_states ({self.n_states})',
                              'end_states')

    def restored(self, stored: Mapping[str, Any]) -> HmmConfig:
        """A model file's configuration. Online settings written before the position features
        (``position`` absent) meant none: their models were trained without them."""
        online = stored.get('online')
        if isinstance(online, Mapping) and 'position' not in online:
            stored = {**stored, 'online': {**online, 'position': 0.0}}
        return super().restored(stored)


PRESETS: dict[str, HmmConfig] = {
    #: The thesis (4.2.1-4.3): 5 states, full covariances, random ergodic start, positions only, exact log forward.
    'thesis': HmmConfig(
        n_states=5, topology='ergodic', covariance_type='full', smooth=0.0, velocity_scale=0.0, n_iter=100,
        tol=1e-3, max_attempts=5, noise_compensation=False, outlier_prob=0.0, forward='log', prefix_fractions=(),
        smooth_s=0.0, online=None),
    'default': HmmConfig(),
}


def preset(name: str, **overrides: Any) -> HmmConfig:
    """Named configuration ``name`` with ``overrides`` (validated)."""
    if name not in PRESETS:
        raise ConfigError(f'unknown hmm configuration {name!r}; use one of {", ".join(PRESETS)}')
    return PRESETS[name].replace(**overrides) if overrides else PRESETS[name]
