"""The free-domain picker (movement_ros/domains.py): locked, free, released when its holder dies, never shared."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys

import pytest

from movement_ros import domains


@pytest.fixture
def lock_dir(tmp_path, monkeypatch):
    monkeypatch.setenv(domains.LOCK_DIR_ENV, str(tmp_path / 'locks'))
    return tmp_path / 'locks'


def test_pool_ranges_and_lists_parse_and_bad_ones_say_why():
    assert domains.parse_pool('30-33') == [30, 31, 32, 33]
    assert domains.parse_pool('40, 30-31,40') == [40, 30, 31]
    assert len(domains.parse_pool(domains.DEFAULT_POOL)) == 72 and min(domains.parse_pool(domains.DEFAULT_POOL)) == 30
    for bad, why in (('x', 'not a domain id'), ('40-30', 'low to high'), ('233', '0-232'), (' , ', 'names no')):
        with pytest.raises(ValueError, match=why):
            domains.parse_pool(bad)


def test_two_claims_get_two_domains_and_a_released_one_comes_back(lock_dir):
    a = domains.claim_domain('50-52', busy_ports=set())
    b = domains.claim_domain('50-52', busy_ports=set())
    assert (a.domain, b.domain) == (50, 51)
    a.release()
    assert not a.held
    with domains.claim_domain('50-52', busy_ports=set()) as c:
        assert c.domain == 50
    b.release()


def test_a_domain_locked_by_another_process_is_skipped_and_freed_when_that_process_dies(lock_dir):
    holder = subprocess.Popen(
        [sys.executable, '-c', 'import sys, time\nfrom movement_ros import domains\n'
         'lock = domains.claim_domain("60-61", busy_ports=set())\nprint(lock.domain, flush=True)\ntime.sleep(600)'],
        stdout=subprocess.PIPE, text=True, env=dict(os.environ, **{domains.LOCK_DIR_ENV: str(lock_dir)}))
    try:
        assert holder.stdout.readline().strip() == '60'
        with domains.claim_domain('60-61', busy_ports=set()) as mine:
            assert mine.domain == 61
        with pytest.raises(domains.DomainError, match='no free ROS domain'):
            domains.claim_domain('60', busy_ports=set())
    finally:
        holder.send_signal(signal.SIGKILL)   # dies without releasing anything: the kernel drops its flock
        holder.wait(timeout=30)
    with domains.claim_domain('60', busy_ports=set()) as again:
        assert again.domain == 60


def test_a_domain_whose_rtps_ports_are_bound_is_skipped(lock_dir):
    """A graph that set the id by hand, without a lock: its discovery socket is on the domain's ports."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        try:
            s.bind(('127.0.0.1', domains.domain_ports(70).start + 11))
        except OSError:
            pytest.skip('that port is taken on this machine')
        assert domains.domain_ports(70).start + 11 in domains.udp_ports_in_use()
        with domains.claim_domain('70-71') as lock:
            assert lock.domain == 71
    finally:
        s.close()


def test_ensure_domain_keeps_the_callers_choice_and_otherwise_holds_one_for_the_process(lock_dir, monkeypatch):
    monkeypatch.setattr(domains, '_PROCESS_LOCK', None)
    monkeypatch.setenv(domains.POOL_ENV, '80-81')
    env = {'ROS_DOMAIN_ID': '12'}
    assert domains.ensure_domain(env) is None and env['ROS_DOMAIN_ID'] == '12'
    env = {'ROS_DOMAIN_ID': ''}
    picked = domains.ensure_domain(env)
    try:
        assert picked in (80, 81) and env['ROS_DOMAIN_ID'] == str(picked)
        assert domains.ensure_domain({}) == picked   # one domain per process
    finally:
        domains._PROCESS_LOCK.release()


def test_a_bad_pool_is_a_domain_error():
    with pytest.raises(domains.DomainError, match=domains.POOL_ENV):
        domains.claim_domain('thirty')
