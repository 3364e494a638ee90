"""QoS profiles of the graph's topics, chosen on purpose and in one place so publishers and subscribers agree.

Inputs from sensors (``skeleton``, ``body_tracking_data``) take one of two profiles, chosen by the
motion detector's ``input_qos`` parameter:

- ``SENSOR`` (live, the default): best effort, keep last 5, as ``rclpy.qos.qos_profile_sensor_data``.
  A best-effort subscription matches reliable and best-effort publishers alike (a driver with sensor-data
  QoS, ``ros2 bag play``), and a live stream never queues stale frames: the newest 5 at most.
- ``SKELETON_REPLAY`` (replay only): reliable, keep last 600. A 30 Hz camera replayed at rate 10 sends
  300 frames/s; 600 covers a two-second stall of the Python subscriber without loss.

Inside the graph:

- ``CLOCK``: best effort, keep last 1, as ``rclcpp::ClockQoS`` / ``ros2 bag play --clock``.
- ``SAMPLES``: reliable, keep last 600: ``motion/samples`` (MotionSample: hand and detector state of one
  frame of one body in one stamped message, so no consumer depends on two topics arriving in step); every
  sample feeds early recognition, and 600 covers the stall above.
- ``SEGMENT`` / ``RECOGNITION``: reliable, keep last 50: every movement and every result counts.
- ``LETTER``: reliable, volatile, keep last 10: ``recognized_letter``, the robot-facing output. Volatile on
  purpose: a behaviour that starts late must not receive old letters and act on a stale command.
- ``LATCHED``: reliable, transient local, depth 1: a node's ``~/ready`` and the detector's
  ``~/frames_received`` (the replay's flow control): a late subscriber gets the current value at once.
- ``STATE``: reliable, transient local, depth 20: the source's ``~/stats`` (the replay's record for
  ``movrec replay-eval``; operations read ``/diagnostics``).
- ``DIAGNOSTICS``: reliable, keep last 10, as ``diagnostic_updater``.
- ``MARKERS``: reliable, keep last 5 (RViz and Foxglove subscribe reliable by default).
- ``TF`` / ``TF_STATIC``: as tf2's broadcasters: ``/tf`` reliable volatile keep last 100, ``/tf_static``
  reliable transient local keep last 1 (one message with every static transform, so a late listener has them).
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def _reliable(depth: int, latched: bool = False) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


SKELETON_REPLAY = _reliable(600)
#: What ``skeleton_source`` publishes with (a replay must not lose frames).
SKELETON = SKELETON_REPLAY
SENSOR = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5, reliability=ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.VOLATILE)
CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                   durability=DurabilityPolicy.VOLATILE)
SAMPLES = _reliable(600)
LETTER = _reliable(10)
LATCHED = _reliable(1, latched=True)
STATE = _reliable(20, latched=True)
SEGMENT = _reliable(50)
RECOGNITION = _reliable(50)
DIAGNOSTICS = _reliable(10)
MARKERS = _reliable(5)
TF = _reliable(100)
TF_STATIC = _reliable(1, latched=True)
INPUT_PROFILES = {'sensor': SENSOR, 'replay': SKELETON_REPLAY}


def input_profile(name: str) -> QoSProfile:
    """The sensor-input profile named by a node's ``input_qos`` parameter (``sensor`` or ``replay``)."""
    return INPUT_PROFILES[name]
