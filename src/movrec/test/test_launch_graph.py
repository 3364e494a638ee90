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
