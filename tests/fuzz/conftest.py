"""Hypothesis profiles of the fuzz suite, shared by every file in it.

- ``ci`` (default): derandomized (a fixed seed, the same cases in every run), no example database, a few
  hundred cases per property, so the whole suite stays within about 3 minutes;
- ``long``: 1 000 cases a run, seeded by ``--hypothesis-seed`` (not derandomized): ``tests/fuzz/long_run.sh``
  runs every property in 5 chunks of seeds 1-5, 5 000 cases per property and at least 20 000 per target
  (4 or 5 properties each), and prints cases, time and failures per target; not run by CI.

Choose with ``pytest --hypothesis-profile=long`` or ``HYPOTHESIS_PROFILE=long``. Test files use plain
``@given`` (and ``@settings`` only for per-test extras): the loaded profile sets the rest.

:func:`case_limits` bounds one case (issue 20): a time limit (a hang is a failure naming the case, not a stuck
run) and the process's peak RSS (at most :data:`MAX_RSS_MIB`). The peak RSS of a whole pytest run is printed
last (``fuzz peak RSS: N MiB``), which ``long_run.py`` records per chunk.
"""

import contextlib
import os
import resource
import signal
from collections.abc import Iterator

from hypothesis import HealthCheck, settings

#: Longest a single case may take (s): every case of the suite takes milliseconds; a hang is what this catches.
CASE_TIME_LIMIT_S = float(os.environ.get('FUZZ_CASE_TIME_LIMIT_S', '30'))
#: Largest peak RSS of a fuzz process (MiB).
MAX_RSS_MIB = 1024


class CaseTimeout(Exception):
    """A fuzz case ran past :data:`CASE_TIME_LIMIT_S`."""


def ci_cases(n: int) -> settings:
    """``n`` cases under the ``ci`` profile (a property whose cases cost tens of milliseconds keeps CI's cost at a
    few seconds), the loaded profile's count under any other (the long run)."""
    return settings(max_examples=n) if settings.default.max_examples <= 150 else settings()


def peak_rss_mib() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024


@contextlib.contextmanager
def case_limits(limit_s: float | None = None) -> Iterator[None]:
    """One case under a time limit (SIGALRM: it interrupts a blocking ``open`` of a FIFO too) and the RSS bound."""
    limit = CASE_TIME_LIMIT_S if limit_s is None else limit_s

    def expire(_signum: int, _frame: object) -> None:
        raise CaseTimeout(f'the case ran longer than {limit:.0f} s')

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, limit)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    assert peak_rss_mib() <= MAX_RSS_MIB, f'peak RSS {peak_rss_mib()} MiB, more than {MAX_RSS_MIB}'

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


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    terminalreporter.write_line(f'fuzz peak RSS: {peak_rss_mib()} MiB')
