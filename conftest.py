"""The one test environment of the suite: ROS domains, log directories, process groups and test layers.

- **A domain per run.** Each pytest process (each xdist worker) takes a free ROS domain at start, locked for its
  life (:mod:`movement_ros.domains`: ``flock`` under ``/tmp/movrec-domains``, pool ``MOVREC_DOMAIN_POOL``,
  default 30-101), and sets it in ``os.environ`` with loopback discovery and a log directory of its own. An
  exported ``ROS_DOMAIN_ID`` is ignored here on purpose: two suites (two clones, two workers) never share one.
- **A domain per graph test.** ``ros_env`` (per test) and ``ros_env_module`` (a module's shared graph) give an
  environment with a further domain of its own, locked until the test (module) ends, and ``ROS_LOG_DIR`` in
  its temporary directory, so nothing a test leaves behind reaches the next one.
- **Process groups that die with the test.** ``procs`` / ``procs_module`` start commands in a session of their
  own and, at teardown (passed, failed or timed out), send SIGINT to each group, then SIGKILL to what is left:
  the node itself, never only a wrapper.
- **Layers.** Every test gets one of ``unit`` (a package's ``test/``, no ROS), ``cli`` (``tests/``, commands
  and end-to-end without ROS) or ``ros`` (starts ROS 2); ``slow`` marks the long ones. ``bash ros2_ws/test.sh
  --quick`` runs ``not ros and not slow``. Every test has a time limit (pytest-timeout, ``pytest.ini``).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import tempfile
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import pytest

from movement_ros.domains import DomainLock, claim_domain

ROOT = Path(__file__).resolve().parent
_RUN: dict[str, object] = {}


def pytest_configure(config: pytest.Config) -> None:
    lock = claim_domain()
    log_dir = tempfile.mkdtemp(prefix='movrec-test-roslog.')
    _RUN.update(lock=lock, log_dir=log_dir)
    os.environ.update(ROS_DOMAIN_ID=str(lock.domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_LOG_DIR=log_dir,
                      RMW_IMPLEMENTATION=os.environ.get('RMW_IMPLEMENTATION') or 'rmw_fastrtps_cpp')


def pytest_unconfigure(config: pytest.Config) -> None:
    lock = _RUN.pop('lock', None)
    if isinstance(lock, DomainLock):
        lock.release()
    log_dir = _RUN.pop('log_dir', None)
    if isinstance(log_dir, str):
        shutil.rmtree(log_dir, ignore_errors=True)


def pytest_report_header(config: pytest.Config) -> str:
    lock = _RUN.get('lock')
    return f'ROS domain of this run: {lock.domain if isinstance(lock, DomainLock) else "?"} (locked; graph tests ' \
           'take one more each)'


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """The layer of each test from where it lives and whether it starts ROS; the fuzz suite (hypothesis, about
    3 minutes) is slow as a whole."""
    for item in items:
        rel = Path(str(item.fspath)).resolve().relative_to(ROOT).parts
        if rel[:2] == ('tests', 'fuzz'):
            item.add_marker(pytest.mark.slow)
        if item.get_closest_marker('ros'):
            continue
        item.add_marker(pytest.mark.unit if rel[0] == 'src' else pytest.mark.cli)


def ros_environment(log_dir: Path, domain: int) -> dict[str, str]:
    """The environment of a test's ROS processes: this run's, with ``domain``, loopback DDS and ``log_dir``."""
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_LOG_DIR=str(log_dir),
               PYTHONUNBUFFERED='1', RCUTILS_COLORIZED_OUTPUT='0')
    for var in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
        env.setdefault(var, '1')  # one process per node on two cores: BLAS pools only fight
    return env


@pytest.fixture
def ros_env(tmp_path: Path) -> Iterator[dict[str, str]]:
    """An environment with a ROS domain of this test's own (locked until it ends) and its own ROS_LOG_DIR."""
    with claim_domain() as lock:
        yield ros_environment(tmp_path / 'ros_log', lock.domain)


@pytest.fixture(scope='module')
def ros_env_module(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, str]]:
    """As ``ros_env``, shared by a module's tests (a graph run once, checked by several tests)."""
    with claim_domain() as lock:
        yield ros_environment(tmp_path_factory.mktemp('ros_log'), lock.domain)


def _default_signals() -> None:
    """In the child: SIGINT and SIGTERM at their defaults (an xdist worker ignores SIGINT, and children inherit
    that), so a SIGINT at teardown stops the process as Ctrl-C would."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


class ProcessGroups:
    """Processes of one test, each the leader of a session (process group) of its own, all ended at teardown."""

    def __init__(self, env: dict[str, str]):
        self.env = env
        self.procs: list[subprocess.Popen] = []

    def popen(self, cmd: Sequence[str], env: dict[str, str] | None = None, **kw) -> subprocess.Popen:
        kw.setdefault('stdin', subprocess.DEVNULL)
        proc = subprocess.Popen(list(map(str, cmd)), env=self.env if env is None else env, start_new_session=True,
                                preexec_fn=_default_signals, **kw)
        self.procs.append(proc)
        return proc

    def run(self, cmd: Sequence[str], timeout: float, env: dict[str, str] | None = None, check: bool = False,
            **kw) -> subprocess.CompletedProcess:
        """As ``subprocess.run(capture_output=True, text=True)``; after ``timeout`` s the group is stopped and
        :class:`subprocess.TimeoutExpired` raised with what it printed."""
        kw.setdefault('stdout', subprocess.PIPE)
        kw.setdefault('stderr', subprocess.PIPE)
        kw.setdefault('text', True)
        proc = self.popen(cmd, env, **kw)
        try:
            out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.stop(proc)
            out, err = proc.communicate()
            raise subprocess.TimeoutExpired(proc.args, timeout, out, err) from None
        done = subprocess.CompletedProcess(proc.args, proc.returncode, out, err)
        if check:
            done.check_returncode()
        return done

    def stop(self, proc: subprocess.Popen, timeout: float = 10.0) -> int:
        """SIGINT to the process's group (the node handles it as Ctrl-C), SIGKILL after ``timeout``; its status."""
        self._signal(proc, signal.SIGINT)
        try:
            return proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self._signal(proc, signal.SIGKILL)
            return proc.wait()

    @staticmethod
    def _signal(proc: subprocess.Popen, sig: int) -> None:
        try:
            os.killpg(proc.pid, sig)  # the group outlives its leader while a member lives
        except (ProcessLookupError, PermissionError):
            pass

    def close(self, grace_s: float = 5.0) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                self._signal(proc, signal.SIGINT)
        deadline = time.monotonic() + grace_s
        for proc in self.procs:
            try:
                proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        for proc in self.procs:
            self._signal(proc, signal.SIGKILL)  # what is left of the group, leader dead or not
            if proc.poll() is None:
                proc.wait()


@pytest.fixture
def procs(ros_env: dict[str, str]) -> Iterator[ProcessGroups]:
    """Start processes in ``ros_env`` that die with the test (see :class:`ProcessGroups`)."""
    groups = ProcessGroups(ros_env)
    try:
        yield groups
    finally:
        groups.close()


@pytest.fixture(scope='module')
def procs_module(ros_env_module: dict[str, str]) -> Iterator[ProcessGroups]:
    groups = ProcessGroups(ros_env_module)
    try:
        yield groups
    finally:
        groups.close()


@pytest.fixture
def ready_watch(ros_env: dict[str, str]):
    """Wait for nodes' latched ``~/ready`` in this test's domain: ``ready_watch.wait(['node'], timeout_s)``."""
    from movement_ros.connections import ReadyWatch

    watch = ReadyWatch(ros_env)
    try:
        yield watch
    finally:
        watch.close()
