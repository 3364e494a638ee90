"""The graph split over two "hosts": network namespaces joined by one veth pair, and the same letters as on one.

Host A runs the skeleton source and the motion detector, host B the two recognizers, the letter gate and a
``recognized_letter`` consumer, each half under its own ``movrec launch --only``. The namespaces are this
test's own: a veth pair bridged to nothing else, addresses from the documentation range 198.51.100.0/24, no
route to the machine's interfaces, removed afterwards even when the test fails. DDS discovery is ``SUBNET``
inside them (the veth's subnet) and Fast DDS uses UDP only (``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``), so data
really crosses the pair instead of shared memory; the test checks the bytes on the pair. Skipped with its
reason where namespaces cannot be made (not root, no ``ip``).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(900)]

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / 'bags' / 'lasa_short'
MODELS = [ROOT / 'ros2_ws' / 'models' / f'{k}_default.npz' for k in ('dmp', 'hmm')]
LISTENER = Path(__file__).parent / 'graph_helpers' / 'letter_listener.py'
SUFFIX = str(os.getpid() % 100000)
NS_A, NS_B = f'mvrecA{SUFFIX}', f'mvrecB{SUFFIX}'
VETH_A, VETH_B = f'mva{SUFFIX}', f'mvb{SUFFIX}'
ADDR_A, ADDR_B = '198.51.100.1', '198.51.100.2'   # RFC 5737 documentation range, on the pair only
RATE = '5'


def _ip(*args: str) -> None:
    subprocess.run(['ip', *args], check=True, capture_output=True, text=True, timeout=20)


def _remove_namespaces() -> None:
    for ns in (NS_A, NS_B):   # deleting a namespace deletes its end of the pair, and so the pair
        subprocess.run(['ip', 'netns', 'del', ns], capture_output=True, timeout=20)


@pytest.fixture
def two_hosts():
    if not BAG.is_dir() or not all(m.is_file() for m in MODELS):
        pytest.skip('needs bags/lasa_short and the default models (bash ros2_ws/setup.sh)')
    if os.geteuid() != 0 or shutil.which('ip') is None:
        pytest.skip('network namespaces need root and iproute2 (ip); not available here')
    _remove_namespaces()
    try:
        _ip('netns', 'add', NS_A)
        _ip('netns', 'add', NS_B)
        _ip('link', 'add', VETH_A, 'type', 'veth', 'peer', 'name', VETH_B)
        _ip('link', 'set', VETH_A, 'netns', NS_A)
        _ip('link', 'set', VETH_B, 'netns', NS_B)
        for ns, dev, addr in ((NS_A, VETH_A, ADDR_A), (NS_B, VETH_B, ADDR_B)):
            _ip('-n', ns, 'addr', 'add', f'{addr}/24', 'dev', dev)
            _ip('-n', ns, 'link', 'set', 'lo', 'up')
            _ip('-n', ns, 'link', 'set', dev, 'up')
            _ip('-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', dev)   # discovery multicast on the pair
    except (subprocess.CalledProcessError, OSError) as exc:
        _remove_namespaces()
        pytest.skip(f'cannot make network namespaces here: {getattr(exc, "stderr", "") or exc}')
    try:
        yield
    finally:
        _remove_namespaces()
        left = subprocess.run(['ip', 'netns', 'list'], capture_output=True, text=True).stdout
        assert NS_A not in left and NS_B not in left


class Proc:
    """A process (the leader of a process group that :meth:`stop` ends) whose output lines a thread collects."""

    def __init__(self, cmd: list[str], env: dict[str, str], netns: str | None):
        prefix = ['ip', 'netns', 'exec', netns] if netns else []  # ip execs the command: same process
        self.popen = subprocess.Popen([*prefix, *cmd], env=env,
                                      stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                      start_new_session=True)
        self.lines: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.popen.stdout:
            self.lines.append(line.rstrip('\n'))

    def wait_for(self, text: str, count: int = 1, timeout: float = 60.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if sum(text in s for s in list(self.lines)) >= count:
                return True
            if self.popen.poll() is not None:
                time.sleep(0.2)
                return sum(text in s for s in list(self.lines)) >= count
            time.sleep(0.1)
        return False

    def stop(self) -> None:
        if self.popen.poll() is None:
            os.killpg(self.popen.pid, signal.SIGINT)
            try:
                self.popen.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(self.popen.pid, signal.SIGKILL)
                self.popen.wait()

    @property
    def output(self) -> str:
        return '\n'.join(self.lines[-60:])


def _letters(env: dict[str, str], ns_a: str | None, ns_b: str | None) -> list[str]:
    """Run the split graph (A: detector then source; B: recognizers and a consumer); the consumer's letters."""
    launch = [sys.executable, '-m', 'movrec.cli', 'launch', '--no-respawn', '--node-timeout', '140']
    procs: list[Proc] = []
    try:
        listener = Proc([sys.executable, str(LISTENER)], env, ns_b)
        procs.append(listener)
        recognizers = Proc([*launch, '--only', 'dmp_recognizer,hmm_recognizer,house_fusion'], env, ns_b)
        procs.append(recognizers)
        detector = Proc([*launch, '--only', 'motion_detector'], env, ns_a)
        procs.append(detector)
        assert listener.wait_for('listening', timeout=30), listener.output
        # The replay starts only when B's nodes are ready (their latched ~/ready, as the launcher reads them: the
        # recognizers' once they have matched the detector on A).
        assert detector.wait_for('[launch] ready:', timeout=90), detector.output
        assert recognizers.wait_for('[launch] ready:', timeout=90), recognizers.output + detector.output
        source = Proc([*launch, '--only', 'skeleton_source', '--bag', str(BAG), '--rate', RATE], env, ns_a)
        procs.append(source)
        assert source.popen.wait(timeout=140) == 0, source.output
        # The last movement's end and its recognition travel after the replay's end; then a moment for extras.
        listener.wait_for('letter ', count=10, timeout=20.0)
        time.sleep(1.0)
        return [s.split(' ', 1)[1] for s in listener.lines if s.startswith('letter ')]
    finally:
        for p in reversed(procs):
            p.stop()


def _veth_bytes(ns: str, dev: str) -> int:
    out = subprocess.run(['ip', '-n', ns, '-s', 'link', 'show', dev], capture_output=True, text=True).stdout
    lines = out.splitlines()
    rx = next(i for i, s in enumerate(lines) if s.strip().startswith('RX:'))
    return int(lines[rx + 1].split()[0])


def test_split_over_two_hosts_gives_the_same_letters_as_one_host(two_hosts, tmp_path, ros_env):
    base = dict(ros_env, FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
    one_host = _letters(dict(base, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_LOG_DIR=str(tmp_path / 'l1')),
                        None, None)
    # 10 letters, less at most the bag's Leaf_1, at the edge between Leaf_1 and Leaf_2 (the recognizers may
    # disagree there and the house publishes no letter); the point is that two hosts give the same letters.
    assert len(one_host) >= 9, one_host
    two = _letters(dict(base, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET', ROS_LOG_DIR=str(tmp_path / 'l2')),
                   NS_A, NS_B)
    assert two == one_host
    # The messages crossed the pair (UDP only), both ways: more than discovery alone would carry.
    assert _veth_bytes(NS_B, VETH_B) > 200_000
    assert _veth_bytes(NS_A, VETH_A) > 10_000
