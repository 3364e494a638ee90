"""The launcher's start order with stand-in node processes (no ROS): the replay waits for ready and connected."""

import sys
import time

import pytest

from movrec import graph as launch
from movrec.graph import Graph, NodeSpec

#: A stand-in node: says it is ready, says its inputs are connected after a delay, then idles until SIGINT.
LATE_INPUTS = """
import sys, time
print('node; ready', flush=True)
time.sleep(float(sys.argv[1]))
print('inputs connected: /motion/segment', flush=True)
time.sleep(30)
"""
#: A stand-in replay: prints and exits 0, which ends the run.
SOURCE = "print('replay started', flush=True)"


@pytest.fixture
def graph(monkeypatch):
    programs = {'late': LATE_INPUTS, 'source': SOURCE}
    monkeypatch.setattr(launch, 'find_executable', lambda spec: [sys.executable, '-c', programs[spec.executable]])
    lines: list[tuple[float, str]] = []

    def make(delay_s: float, ready_timeout: float = 20.0) -> Graph:
        specs = [NodeSpec('recognizer', 'pkg', 'late', 'none', args=[str(delay_s)], awaits_inputs=True),
                 NodeSpec('source', 'pkg', 'source', 'none', source=True)]
        return Graph(specs, [], env={'PATH': '/usr/bin:/bin'}, out=lambda s: lines.append((time.monotonic(), s)),
                     stop_timeout=3.0, ready_timeout=ready_timeout)
    make.lines = lines
    return make


def _when(lines, text: str) -> float:
    return next(t for t, s in lines if text in s)


def test_the_replay_starts_after_the_inputs_are_connected(graph):
    code = graph(1.0).run(drain_s=0.1)
    lines = graph.lines
    assert code == 0, lines
    assert _when(lines, 'inputs connected') < _when(lines, 'replay started'), lines


def test_a_node_never_connected_delays_the_replay_by_the_timeout_only(graph):
    code = graph(30.0, ready_timeout=1.0).run(drain_s=0.1)
    lines = graph.lines
    assert code == 0, lines
    assert any('not connected after 1 s: recognizer' in s for _, s in lines), lines
    assert any('replay started' in s for _, s in lines)


#: A stand-in group process: its first node is ready at once, its second after argv[1] seconds.
TWO_NODES = """
import sys, time
print('[a]: first; ready', flush=True)
time.sleep(float(sys.argv[1]))
print('[b]: second; ready', flush=True)
time.sleep(30)
"""


def test_a_group_process_is_ready_once_every_node_in_it_said_so(monkeypatch):
    programs = {'group': TWO_NODES, 'source': SOURCE}
    monkeypatch.setattr(launch, 'find_executable', lambda spec: [sys.executable, '-c', programs[spec.executable]])
    lines: list[tuple[float, str]] = []
    specs = [NodeSpec('detectors', 'pkg', 'group', 'none', args=['1.0'], group=True, nodes=2),
             NodeSpec('source', 'pkg', 'source', 'none', source=True)]
    g = Graph(specs, [], env={'PATH': '/usr/bin:/bin'}, out=lambda s: lines.append((time.monotonic(), s)),
              stop_timeout=3.0, ready_timeout=20.0)
    assert '__node:=detectors' not in ' '.join(g.command(specs[0]))
    assert g.run(drain_s=0.1) == 0, lines
    assert _when(lines, 'second; ready') < _when(lines, 'started source') < _when(lines, 'replay started'), lines


#: A stand-in node that gets ready, then dies with status 3 after argv[1] seconds (if argv[1] >= 0), else idles.
READY_THEN_DIE = """
import sys, time
print('node; ready', flush=True)
print('inputs connected: x', flush=True)
d = float(sys.argv[1])
time.sleep(abs(d) if d >= 0 else 30)
sys.exit(3 if d >= 0 else 0)
"""
#: A stand-in node that dies before it is ready (a configuration error).
DIE_AT_START = "import sys; sys.exit(1)"
#: A stand-in replay that runs for argv[1] seconds, then ends the run.
SLOW_SOURCE = "import sys, time; print('replay started', flush=True); time.sleep(float(sys.argv[1]))"


@pytest.fixture
def respawn_graph(monkeypatch):
    programs = {'die': READY_THEN_DIE, 'bad': DIE_AT_START, 'slow': SLOW_SOURCE}
    monkeypatch.setattr(launch, 'find_executable', lambda spec: [sys.executable, '-c', programs[spec.executable]])
    lines: list[tuple[float, str]] = []

    def make(node: NodeSpec, source_s: float, policy: launch.RespawnPolicy) -> Graph:
        specs = [node, NodeSpec('source', 'pkg', 'slow', 'none', args=[str(source_s)], source=True)]
        return Graph(specs, [], env={'PATH': '/usr/bin:/bin'}, out=lambda s: lines.append((time.monotonic(), s)),
                     stop_timeout=3.0, ready_timeout=10.0, respawn=policy)
    make.lines = lines
    return make


def test_a_node_that_dies_after_ready_is_respawned_with_back_off_and_the_run_goes_on(respawn_graph):
    node = NodeSpec('recognizer', 'pkg', 'die', 'none', args=['0.3'], awaits_inputs=True)
    # 8 s of replay: under load a stand-in takes a second or more to start, and the test needs two deaths.
    graph = respawn_graph(node, 8.0, launch.RespawnPolicy(enabled=True, delay_s=0.2, max_delay_s=0.8))
    code = graph.run(drain_s=0.1)
    lines = [s for _, s in respawn_graph.lines]
    assert code == 0, lines
    died = [s for s in lines if 'recognizer died (exit status 3)' in s and 'respawning in' in s]
    assert len(died) >= 2, lines
    # Quick successive deaths double the delay up to the maximum: 0.2, 0.4, 0.8, 0.8 ...
    delays = [float(s.split('respawning in ')[1].split(' s')[0]) for s in died]
    assert delays[:3] == [0.2, 0.4, 0.8][:len(delays[:3])], delays
    assert max(delays) <= 0.8
    assert graph.restarts['recognizer'] >= 2
    assert any('recognizer respawned (pid' in s for s in lines)


def test_without_respawn_a_dead_node_stops_the_graph(respawn_graph):
    node = NodeSpec('recognizer', 'pkg', 'die', 'none', args=['0.3'])
    graph = respawn_graph(node, 10.0, launch.RespawnPolicy(enabled=False))
    started = time.monotonic()
    assert graph.run(drain_s=0.1) == 1
    assert time.monotonic() - started < 8.0
    assert any('recognizer died (exit status 3); stopping the graph' in s for _, s in respawn_graph.lines)


def test_a_node_that_dies_before_it_was_ready_is_not_respawned(respawn_graph):
    node = NodeSpec('recognizer', 'pkg', 'bad', 'none')
    graph = respawn_graph(node, 10.0, launch.RespawnPolicy(enabled=True, delay_s=0.1))
    assert graph.run(drain_s=0.1) == 1
    lines = [s for _, s in respawn_graph.lines]
    assert not any('respawning' in s for s in lines), lines
    assert not any('replay started' in s for s in lines), lines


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
    started = time.monotonic()
    assert g.run(drain_s=0.1, drained=caught_up_after(20), drain_max_s=20.0) == 0
    assert len(calls) == 20   # asked until it said yes, then stopped
    assert time.monotonic() - started < 15.0
    calls.clear()
    g = graph(0.0)
    begun = time.monotonic()
    assert g.run(drain_s=0.1, drained=caught_up_after(10 ** 9), drain_max_s=1.0) == 0
    stopped = max(t for t, s in graph.lines if 'replay started' in s)   # this run's replay
    assert 1.0 <= calls[-1] - stopped < 3.0   # never caught up: the limit ends the drain
    assert time.monotonic() - begun < 20.0
