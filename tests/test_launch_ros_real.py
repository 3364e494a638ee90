"""The Jazzy launch file under the REAL ros2/launch and ros2/launch_ros (not the stand-in), on a colcon install
tree: a SIGKILLed recognizer is respawned and recognizes the next letter, /diagnostics carries every node, and
a recognizer that cannot start ends the launch.

launch/launch_ros are not on PyPI and are never committed: this test runs only when ``MOVREC_LAUNCH_ROS_PATH``
names them (``bash tests/graph_helpers/prepare_launch_ros.sh`` exports their jazzy branch from git mirrors of
github:ros2/launch, ros2/launch_ros and ros2/rcl_interfaces, builds composition_interfaces, and prints the line
to set). About 3 minutes: the colcon build (~70 s under load) and a replay of bags/lasa_short at rate 1.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
VENV = Path(sys.prefix)
LAUNCH_ROS = os.environ.get('MOVREC_LAUNCH_ROS_PATH', '')
RUNNER = ROOT / 'tests' / 'graph_helpers' / 'run_real_launch.py'
BAG = ROOT / 'bags' / 'lasa_short'

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(1200), pytest.mark.skipif(
    not LAUNCH_ROS, reason='MOVREC_LAUNCH_ROS_PATH is not set: the real ros2/launch and launch_ros are not '
                           'installable here; see tests/graph_helpers/prepare_launch_ros.sh')]
NODES = ('skeleton_source', 'motion_detector', 'dmp_recognizer', 'hmm_recognizer', 'house_fusion')


@pytest.fixture(scope='module')
def install(tmp_path_factory, procs_module) -> Path:
    """colcon build --symlink-install of the ament_python packages (movement_interfaces is in the venv)."""
    base = tmp_path_factory.mktemp('colcon')
    env = dict(os.environ, VIRTUAL_ENV=str(VENV), AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV),
               PATH=f'{VENV / "bin"}{os.pathsep}{os.environ.get("PATH", "")}')
    done = procs_module.run([VENV / 'bin' / 'colcon', '--log-base', base / 'log', 'build', '--base-paths',
                             ROOT / 'src', '--build-base', base / 'build', '--install-base', base / 'install',
                             '--symlink-install', '--packages-ignore', 'movement_interfaces', '--event-handlers',
                             'console_cohesion-'], timeout=900, env=env, cwd=base)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return base / 'install'


class Launch:
    """``ros2 launch movrec_bringup recognition.launch.py ARGS`` from the install tree in the test's domain, in a
    process group that dies with the test (``procs``), output collected."""

    def __init__(self, install: Path, tmp: Path, args: list[str], procs, ros_env: dict[str, str]):
        launch_file = install / 'movrec_bringup' / 'share' / 'movrec_bringup' / 'launch' / 'recognition.launch.py'
        script = (f'source {install}/setup.bash && export PYTHONPATH={LAUNCH_ROS}:$PYTHONPATH && '
                  f'exec {VENV / "bin" / "python"} {RUNNER} {launch_file} {" ".join(args)}')
        env = dict(ros_env, AMENT_PREFIX_PATH=str(VENV))
        env.pop('MOVREC_MODELS_DIR', None)
        self.procs = procs
        self.proc = procs.popen(['bash', '-c', script], env=env, cwd=tmp, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
        self.lines: list[str] = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip('\n'))

    @property
    def text(self) -> str:
        return '\n'.join(self.lines)

    def wait_for(self, pattern: str, timeout: float, start: int = 0) -> re.Match:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for line in self.lines[start:]:
                m = re.search(pattern, line)
                if m:
                    return m
            if self.proc.poll() is not None and self.reader.is_alive() is False:
                break
            time.sleep(0.05)
        raise AssertionError(f'{pattern!r} not seen:\n' + self.text[-5000:])

    def stop(self) -> int:
        code = self.procs.stop(self.proc, timeout=30)
        self.reader.join(timeout=5)
        return code


def _diagnostics_names(ros_env: dict[str, str], seconds: float, want: set[str]) -> set[str]:
    """Status names seen on /diagnostics in the test's domain, until ``want`` are all seen or ``seconds`` passed."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor

    from movement_ros import qos

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    try:
        node = rclpy.create_node('diagnostics_names', context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        seen: set[str] = set()
        node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: seen.update(s.name for s in m.status),
                                 qos.DIAGNOSTICS)
        end = time.monotonic() + seconds
        while time.monotonic() < end and not want <= seen:
            executor.spin_once(timeout_sec=0.1)
        executor.shutdown()
        node.destroy_node()
        return seen
    finally:
        rclpy.shutdown(context=ctx)


def test_a_killed_recognizer_is_respawned_and_recognizes_the_next_letter(install, tmp_path, procs, ros_env):
    launch = Launch(install, tmp_path, [f'bag:={BAG}', 'rate:=1.0'], procs, ros_env)
    try:
        pid = int(launch.wait_for(r'\[dmp_recognizer_node-\d+\]: process started with pid \[(\d+)\]', 60).group(1))
        names = _diagnostics_names(ros_env, 40.0, set(NODES))
        assert set(NODES) <= names, names                         # every node on /diagnostics
        launch.wait_for(r'\[dmp_recognizer\]: movement .* of body', 120)
        launch.wait_for(r'\[dmp_recognizer\]: movement .* of body', 60,
                        start=1 + max(i for i, ln in enumerate(launch.lines) if '[dmp_recognizer]: movement' in ln))
        before = sum('[dmp_recognizer]: movement' in ln for ln in launch.lines)
        killed_at, mark = time.monotonic(), len(launch.lines)
        os.kill(pid, signal.SIGKILL)
        launch.wait_for(rf'process has died \[pid {pid}, exit code -9', 10, start=mark)
        new_pid = int(launch.wait_for(r'\[dmp_recognizer_node-\d+\]: process started with pid \[(\d+)\]', 30,
                                      start=mark).group(1))
        launch.wait_for(r'\[dmp_recognizer\]: .*; ready', 60, start=mark)
        back_s = time.monotonic() - killed_at
        # The next letter is recognized by the new process (its own log lines follow its start).
        launch.wait_for(r'\[dmp_recognizer\]: movement .* of body', 60,
                        start=next(i for i, ln in enumerate(launch.lines) if f'pid [{new_pid}]' in ln))
        assert new_pid != pid
        code = launch.proc.wait(timeout=200)                     # the replay's end ends the launch
    finally:
        launch.stop()
    text = launch.text
    print(f'dmp_recognizer back (ready) {back_s:.1f} s after SIGKILL; {before} letters before the kill')
    assert code == 0, text[-4000:]
    # The replay started once and was never restarted.
    assert len(re.findall(r'\[skeleton_source_node-\d+\]: process started', text)) == 1, text[-4000:]
    after = sum('[dmp_recognizer]: movement' in ln for ln in launch.lines) - before
    assert after >= 3, text[-4000:]


def test_a_recognizer_that_cannot_start_ends_the_launch(install, tmp_path, procs, ros_env):
    params = tmp_path / 'broken.yaml'
    config = (install / 'movrec_bringup' / 'share' / 'movrec_bringup' / 'config' / 'recognition.yaml').read_text()
    params.write_text(config + '\n/**/hmm_recognizer:\n  ros__parameters:\n    model_path: /nonexistent/hmm.npz\n')
    launch = Launch(install, tmp_path, [f'bag:={BAG}', f'params_file:={params}'], procs, ros_env)
    try:
        code = launch.proc.wait(timeout=110)
    finally:
        launch.stop()
    text = launch.text
    assert 'cannot start' in text and '/nonexistent/hmm.npz' in text, text[-4000:]
    assert re.search(r'hmm_recognizer_node-\d+ cannot start \(exit status 78', text), text[-4000:]
    assert 'hmm_recognizer_node-4' not in text and text.count('process started with pid') <= 5
    assert code is not None
