"""The suite's own environment (root conftest.py): a domain per run and per graph test, groups that die."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from movement_ros import domains


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().split(')')[-1].split()[0] != 'Z'   # a zombie is dead, just not reaped
    except OSError:
        return False


def test_each_graph_test_has_a_locked_domain_of_its_own_and_its_own_log_dir(ros_env, tmp_path):
    run_domain = os.environ['ROS_DOMAIN_ID']
    assert ros_env['ROS_DOMAIN_ID'] != run_domain   # the run's domain stays this process's; the test has another
    assert ros_env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert ros_env['ROS_LOG_DIR'] == str(tmp_path / 'ros_log')
    for domain in (int(run_domain), int(ros_env['ROS_DOMAIN_ID'])):
        try:
            lock = domains.claim_domain(pool=[domain])   # anyone else (another clone's suite) is refused it
        except domains.DomainError:
            continue
        lock.release()
        raise AssertionError(f'domain {domain} is not locked')


def test_teardown_ends_the_whole_group_even_a_child_that_ignores_sigint(procs):
    # A wrapper whose child ignores SIGINT, then waits: SIGINT to the group, SIGKILL to what is left.
    script = ("import signal, subprocess, sys, time\n"
              "child = subprocess.Popen([sys.executable, '-c', 'import signal, time; "
              "signal.signal(signal.SIGINT, signal.SIG_IGN); print(flush=True); time.sleep(600)'], "
              "stdout=subprocess.PIPE)\n"
              "child.stdout.readline()\nprint(child.pid, flush=True)\nchild.wait()\n")
    wrapper = procs.popen([sys.executable, '-c', script], stdout=subprocess.PIPE, text=True)
    child = int(wrapper.stdout.readline())
    assert _alive(child)
    procs.close(grace_s=1.0)
    deadline = time.monotonic() + 30.0
    while _alive(child) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(child) and wrapper.poll() is not None


def test_a_child_gets_sigint_at_its_default_whatever_the_worker_inherited(procs):
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)   # as in a pytest-xdist worker
    try:
        proc = procs.popen([sys.executable, '-c', 'import time; print(flush=True); time.sleep(600)'],
                           stdout=subprocess.PIPE)
    finally:
        signal.signal(signal.SIGINT, previous)
    proc.stdout.readline()
    os.killpg(proc.pid, signal.SIGINT)
    assert proc.wait(timeout=60) != -signal.SIGKILL and proc.returncode != 0   # KeyboardInterrupt, not ignored
