"""A stop signal that lands inside rclpy's C++ (taking a message) comes out of the spin as a RuntimeError, not a
KeyboardInterrupt: the runner must still take it for the stop (exit 0), and any other exception for a failure.
Seen once in the suite beside two CPU hogs: hmm_recognizer ended with exit status 1 on the launcher's SIGINT."""

from __future__ import annotations

import pytest

from movement_ros import runner


@pytest.fixture(autouse=True)
def _no_stop_yet():
    runner._Stop.requested = False
    yield
    runner._Stop.requested = False


def test_an_error_without_a_stop_signal_is_a_failure():
    assert not runner.stopping(RuntimeError('Unable to convert call argument'))
    assert runner.stopping(KeyboardInterrupt())


def test_after_the_stop_signal_the_error_it_caused_inside_rclpy_is_the_stop():
    with pytest.raises(KeyboardInterrupt):
        runner._interrupt(2, None)  # the handler of SIGINT and SIGTERM
    assert runner.stopping(RuntimeError('Unable to convert call argument'))
