"""QoS profiles of the graph's topics, chosen on purpose and in one place so publishers and subscribers agree.

- ``SKELETON``: reliable, keep last 600. A 30 Hz camera replayed at rate 10 sends
  300 frames/s; 600 covers a two-second stall of the Python subscriber without loss.
- ``CLOCK``: best effort, keep last 1, as ``rclcpp::ClockQoS`` / ``ros2 bag play --clock``
  (rclpy's time source subscribes best effort, depth 1: only the newest time matters).
- ``HAND``: reliable, keep last 600: every hand point feeds early recognition.
- ``ACTIVE``: reliable, keep last 600, like ``HAND``: ``motion/active`` is published with every
  hand point, right after it. A subscriber that lags behind the 300 msg/s hand stream of a
  rate-10 replay takes one message from each of its queues per executor round, so hand points
  and states stay in step and each hand point is judged with the state of its own frame. (A
  state sent only on change overtook the hand backlog: start and end could both be taken
  before the movement's first hand point, and the movement got no early recognition.)
- ``STATE``: reliable, transient local, depth 20: ``/recognized_letter``; a late joiner (a GUI,
  ``ros2 topic echo``) gets the recent ones at once.
- ``SEGMENT`` / ``RECOGNITION``: reliable, keep last 50: every movement and every result counts.
- ``MARKERS``: reliable, keep last 5 (RViz and Foxglove subscribe reliable by default).
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def _reliable(depth: int, latched: bool = False) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


SKELETON = _reliable(600)
CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                   durability=DurabilityPolicy.VOLATILE)
HAND = _reliable(600)
ACTIVE = _reliable(600)
STATE = _reliable(20, latched=True)
SEGMENT = _reliable(50)
RECOGNITION = _reliable(50)
MARKERS = _reliable(5)
