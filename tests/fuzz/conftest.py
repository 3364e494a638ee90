"""Hypothesis profiles of the fuzz suite, shared by every file in it.

- ``ci`` (default): derandomized (a fixed seed, the same cases in every run), no example database, a few
  hundred cases per property, so the whole suite stays within about 3 minutes;
- ``long``: 1 000 cases a run, seeded by ``--hypothesis-seed`` (not derandomized): ``tests/fuzz/long_run.sh``
  runs every property in 5 chunks of seeds 1-5, 5 000 cases per property and at least 20 000 per target
  (4 or 5 properties each), and prints cases, time and failures per target; not run by CI.

Choose with ``pytest --hypothesis-profile=long`` or ``HYPOTHESIS_PROFILE=long``. Test files use plain
``@given`` (and ``@settings`` only for per-test extras): the loaded profile sets the rest.
"""

import os

from hypothesis import HealthCheck, settings

_COMMON = {
    'derandomize': True,
    'database': None,
    'deadline': None,
    'print_blob': True,
    'suppress_health_check': (HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large),
}
settings.register_profile('ci', max_examples=150, **_COMMON)
settings.register_profile('long', max_examples=1_000, **{**_COMMON, 'derandomize': False})
settings.load_profile(os.environ.get('HYPOTHESIS_PROFILE', 'ci'))


def pytest_configure(config):
    """``--hypothesis-profile`` wins over the default, even when this file is read after the option was handled."""
    name = config.getoption('hypothesis_profile', None) or os.environ.get('HYPOTHESIS_PROFILE') or 'ci'
    settings.load_profile(name)
