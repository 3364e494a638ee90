"""The launcher's start order with stand-in node processes (no ROS): the replay waits until every node is ready.

The real launcher reads the nodes' latched ``~/ready`` (tests/test_graph_*.py run it so); here a stand-in is
ready when it made the file ``<name>.ready``, which :class:`FileReadiness` reads in place of the topics.
"""

import os
import sys
import time
from pathlib import Path

import pytest

from movrec.launch import graph as launch
from movrec.launch.graph import Graph, NodeSpec

#: A stand-in node: ready (argv[1]: the file to make) after argv[2] seconds, then idles until SIGINT.
LATE_READY = """
import sys, time
time.sleep(float(sys.argv[2]))
print('node ready now', flush=True)
open(sys.argv[1], 'w').close()
time.sleep(30)
"""
#: A stand-in replay: prints and exits 0, which ends the run.
SOURCE = "print('replay started', flush=True)"


class FileReadiness:
    """The launcher's readiness interface on files: ``<dir>/<node>.ready`` exists."""

    def __init__(self, directory: Path):
        self.dir, self.watched, self.closed = directory, [], False

    def watch(self, name: str) -> None:
        self.watched.append(name)

    def poll(self, timeout_s: float) -> None:
        time.sleep(timeout_s)

    def is_ready(self, name: str) -> bool:
        return (self.dir / f'{name}.ready').exists()

    def close(self) -> None:
        self.closed = True


def _programs(monkeypatch, programs: dict[str, str]) -> None:
    monkeypatch.setattr(launch, 'find_executable', lambda spec: [sys.executable, '-c', programs[spec.executable]])


def _flag(tmp: Path, name: str) -> str:
    return str(tmp / f'{name}.ready')


@pytest.fixture
def graph(monkeypatch, tmp_path):
    _programs(monkeypatch, {'late': LATE_READY, 'source': SOURCE})
    lines: list[tuple[float, str]] = []

    def make(delay_s: float, ready_timeout: float = 20.0) -> Graph:
        specs = [NodeSpec('recognizer', 'pkg', 'late', 'none', args=[_flag(tmp_path, 'recognizer'), str(delay_s)]),
                 NodeSpec('source', 'pkg', 'source', 'none', source=True)]
        for f in tmp_path.glob('*.ready'):
            f.unlink()
        g = Graph(specs, [], env={'PATH': '/usr/bin:/bin'}, out=lambda s: lines.append((time.monotonic(), s)),
                  stop_timeout=3.0, ready_timeout=ready_timeout, readiness=lambda env: FileReadiness(tmp_path))
        return g
    make.lines = lines
    return make


def _when(lines, text: str) -> float:
    return next(t for t, s in lines if text in s)


def test_the_replay_starts_after_every_node_is_ready(graph):
    g = graph(1.0)
    code = g.run(drain_s=0.1)
    lines = graph.lines
    assert code == 0, lines
    assert _when(lines, 'node ready now') < _when(lines, 'started source') < _when(lines, 'replay started'), lines
    assert any('[launch] ready: recognizer' in s for _, s in lines), lines


def test_a_node_never_ready_delays_the_replay_by_the_timeout_only(graph):
    code = graph(30.0, ready_timeout=1.0).run(drain_s=0.1)
    lines = graph.lines
    assert code == 0, lines
    assert any('not ready after 1 s: recognizer' in s for _, s in lines), lines
    assert any('replay started' in s for _, s in lines)


#: A stand-in group process: its first node (argv[1]) is ready at once, its second (argv[2]) after argv[3] s.
TWO_NODES = """
import sys, time
open(sys.argv[1], 'w').close()
time.sleep(float(sys.argv[3]))
print('second ready now', flush=True)
open(sys.argv[2], 'w').close()
time.sleep(30)
"""


def test_a_group_process_is_ready_once_every_node_in_it_is(monkeypatch, tmp_path):
    _programs(monkeypatch, {'group': TWO_NODES, 'source': SOURCE})
    lines: list[tuple[float, str]] = []
    specs = [NodeSpec('detectors', 'pkg', 'group', 'none', args=[_flag(tmp_path, 'a'), _flag(tmp_path, 'b'), '1.0'],
                      group=True, ready_nodes=['a', 'b']),
             NodeSpec('source', 'pkg', 'source', 'none', source=True)]
    watch = FileReadiness(tmp_path)
    g = Graph(specs, [], env={'PATH': '/usr/bin:/bin'}, out=lambda s: lines.append((time.monotonic(), s)),
              stop_timeout=3.0, ready_timeout=20.0, readiness=lambda env: watch)
    assert '__node:=detectors' not in ' '.join(g.command(specs[0]))
    assert g.run(drain_s=0.1) == 0, lines
    assert watch.watched == ['a', 'b'] and watch.closed
    assert _when(lines, 'second ready now') < _when(lines, 'started source') < _when(lines, 'replay started'), lines


#: A stand-in node that gets ready (argv[1]), then dies with status 3 after argv[2] seconds, its first three starts;
#: the fourth says so (``<argv[1]>.calm``) and idles.
READY_THEN_DIE = """
import os, sys, time
flag, d = sys.argv[1], float(sys.argv[2])
deaths = flag + '.deaths'
n = os.path.getsize(deaths) if os.path.exists(deaths) else 0
open(flag, 'w').close()
if n < 3:
    time.sleep(d)
    with open(deaths, 'a') as f:
        f.write('x')
    sys.exit(3)
open(flag + '.calm', 'w').close()
time.sleep(60)
"""
#: A stand-in node that dies before it is ready (a configuration error).
DIE_AT_START = "import sys; sys.exit(1)"
#: A stand-in replay that runs until the file argv[1] exists (at most 60 s), then ends the run.
SLOW_SOURCE = ("import os, sys, time; print('replay started', flush=True); end = time.monotonic() + 60\n"
               "while not os.path.exists(sys.argv[1]) and time.monotonic() < end: time.sleep(0.05)")
#: A stand-in node that never ends by itself and ignores SIGINT.
STUBBORN = ("import signal, sys, time; signal.signal(signal.SIGINT, signal.SIG_IGN); open(sys.argv[1], 'w').close(); "
            "time.sleep(600)")


@pytest.fixture
def respawn_graph(monkeypatch, tmp_path):
    _programs(monkeypatch, {'die': READY_THEN_DIE, 'bad': DIE_AT_START, 'slow': SLOW_SOURCE, 'stubborn': STUBBORN})
    lines: list[tuple[float, str]] = []

    def make(node: NodeSpec, policy: launch.RespawnPolicy, until: str = 'never', **kw) -> Graph:
        """The node and a replay that runs until the file ``until`` (in the test's directory) exists."""
        specs = [node, NodeSpec('source', 'pkg', 'slow', 'none', args=[str(tmp_path / until)], source=True)]
        return Graph(specs, [], env={'PATH': '/usr/bin:/bin'}, out=lambda s: lines.append((time.monotonic(), s)),
                     stop_timeout=3.0, ready_timeout=10.0, respawn=policy,
                     readiness=lambda env: FileReadiness(tmp_path), **kw)
    make.lines = lines
    make.flag = lambda name: _flag(tmp_path, name)
    return make


def test_a_node_that_dies_after_ready_is_respawned_with_back_off_and_the_run_goes_on(respawn_graph):
    node = NodeSpec('recognizer', 'pkg', 'die', 'none', args=[respawn_graph.flag('recognizer'), '0.3'])
    # The replay lasts until the fourth start of the node stays up (events, not seconds: load only delays them).
    graph = respawn_graph(node, launch.RespawnPolicy(enabled=True, delay_s=0.2, max_delay_s=0.4),
                          until='recognizer.ready.calm')
    code = graph.run(drain_s=0.1)
    lines = [s for _, s in respawn_graph.lines]
    assert code == 0, lines
    died = [s for s in lines if 'recognizer died (exit status 3)' in s and 'respawning in' in s]
    # Quick successive deaths double the delay up to the maximum: 0.2, 0.4, 0.4.
    delays = [float(s.split('respawning in ')[1].split(' s')[0]) for s in died]
    assert delays == [0.2, 0.4, 0.4], lines
    assert graph.restarts['recognizer'] == 3
    assert any('recognizer respawned (pid' in s for s in lines)


def test_without_respawn_a_dead_node_stops_the_graph(respawn_graph):
    node = NodeSpec('recognizer', 'pkg', 'die', 'none', args=[respawn_graph.flag('recognizer'), '0.3'])
    graph = respawn_graph(node, launch.RespawnPolicy(enabled=False))
    assert graph.run(drain_s=0.1) == 1   # before the replay (at most 60 s) ends
    assert any('recognizer died (exit status 3); stopping the graph' in s for _, s in respawn_graph.lines)


def test_a_node_that_dies_before_it_was_ready_is_not_respawned(respawn_graph):
    node = NodeSpec('recognizer', 'pkg', 'bad', 'none')
    graph = respawn_graph(node, launch.RespawnPolicy(enabled=True, delay_s=0.1))
    assert graph.run(drain_s=0.1) == 1
    lines = [s for _, s in respawn_graph.lines]
    assert not any('respawning' in s for s in lines), lines
    assert not any('replay started' in s for s in lines), lines


def test_the_node_timeout_kills_the_node_itself_and_it_is_not_respawned(respawn_graph):
    """No ``timeout`` wrapper: the launcher kills the node's own group, and a node it killed stays dead."""
    node = NodeSpec('recognizer', 'pkg', 'stubborn', 'none', args=[respawn_graph.flag('recognizer')])
    graph = respawn_graph(node, launch.RespawnPolicy(enabled=True, delay_s=0.1), node_timeout=2.0)
    assert 'timeout' not in graph.command(node)
    assert graph.run(drain_s=0.1) == 1
    lines = [s for _, s in respawn_graph.lines]
    assert any('recognizer still running after its node timeout of 2 s; killing it' in s for s in lines), lines
    assert any('recognizer died (exit status -9); stopping the graph' in s for s in lines), lines
    assert not any('respawning' in s for s in lines), lines


def test_an_unset_domain_is_picked_free_locked_and_said(monkeypatch, tmp_path, capsys):
    from movement_ros import domains

    monkeypatch.delenv('ROS_DOMAIN_ID', raising=False)
    monkeypatch.setenv(domains.LOCK_DIR_ENV, str(tmp_path / 'locks'))
    monkeypatch.setenv(domains.POOL_ENV, '90-92')
    monkeypatch.setattr(domains, '_PROCESS_LOCK', None)
    held = domains.claim_domain()   # someone else's run holds the first one
    try:
        env = launch.ros_environment(str(tmp_path / 'log'))
        picked = int(env['ROS_DOMAIN_ID'])
        assert picked != held.domain and 90 <= picked <= 92
        assert os.environ['ROS_DOMAIN_ID'] == str(picked)   # the whole command (its ready watch too) uses it
        assert f'ROS_DOMAIN_ID unset: using free domain {picked}' in capsys.readouterr().err
        assert launch.ros_environment(str(tmp_path / 'log'))['ROS_DOMAIN_ID'] == str(picked)   # one per process
        with pytest.raises(domains.DomainError):   # still locked by this process
            domains.claim_domain(pool=[picked])
    finally:
        held.release()
        if domains._PROCESS_LOCK is not None:
            domains._PROCESS_LOCK.release()
    monkeypatch.setenv('ROS_DOMAIN_ID', '7')
    assert launch.ros_environment(str(tmp_path / 'log'))['ROS_DOMAIN_ID'] == '7'   # the caller's choice wins


def test_the_discovery_range_is_the_callers_and_loopback_by_default(monkeypatch):
    monkeypatch.delenv('ROS_AUTOMATIC_DISCOVERY_RANGE', raising=False)
    assert launch.ros_environment('/tmp')['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')
    assert launch.ros_environment('/tmp')['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'
    assert launch.ros_environment('/tmp', 'LOCALHOST')['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'bogus')
    assert launch.ros_environment('/tmp')['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


def test_only_runs_the_named_nodes_and_refuses_unknown_ones(tmp_path):
    graph = launch.build_graph([], None, None, tmp_path, only=['motion_detector', 'dmp_recognizer'])
    assert [s.name for s in graph.specs] == ['motion_detector', 'dmp_recognizer']
    with pytest.raises(launch.CommandError, match='no such node: nope'):
        launch.build_graph([], None, None, tmp_path, only=['nope'])


def test_the_drain_after_the_replay_lasts_until_the_nodes_caught_up_and_no_longer_than_its_limit(graph):
    """``drained``: the scale benchmark waits until every detector has counted its bag's frames."""
    calls: list[float] = []

    def caught_up_after(n: int):
        def drained() -> bool:
            calls.append(time.monotonic())
            return len(calls) >= n
        return drained

    g = graph(0.0)
    assert g.run(drain_s=0.1, drained=caught_up_after(20), drain_max_s=60.0) == 0
    assert len(calls) == 20   # asked until it said yes, then stopped (long before the 60 s limit)
    calls.clear()
    g = graph(0.0)
    assert g.run(drain_s=0.1, drained=caught_up_after(10 ** 9), drain_max_s=1.0) == 0   # the limit ends the drain
    stopped = max(t for t, s in graph.lines if 'replay started' in s)   # this run's replay
    assert calls[-1] - stopped >= 1.0   # it waited the whole limit (load can only make that longer)
