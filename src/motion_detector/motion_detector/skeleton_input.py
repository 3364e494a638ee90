"""Check one incoming skeleton and pick out the hand and torso, saying what is wrong instead of failing.

ROS-free: the node hands in plain arrays. Every problem has a short *kind*
(used as the fault counter's key) so a broken stream is logged once per kind.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from movement_common.layouts import LAYOUTS, Layout, get_layout, layout_for_joint_count

NOT_TRACKED = 0


@dataclass
class FrameInput:
    """What one skeleton gives the detector (common axes), and the problems found in it."""

    hand: np.ndarray | None
    torso: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None
    layout: Layout | None
    faults: list[tuple[str, str]]
    joints: np.ndarray | None = None
    """Every joint (J, 3) in common axes, NaN where not tracked or not finite (the ``actions`` profile's input)."""


def resolve_layout(wanted: str, msg_layout: str, n: int) -> tuple[Layout | None, str]:
    """The layout to read a skeleton with, or None and why."""
    if wanted != 'auto':
        layout = get_layout(wanted)
    elif msg_layout in LAYOUTS:
        layout = LAYOUTS[msg_layout]
    else:
        layout = layout_for_joint_count(n)
        if layout is None:
            return None, f'{n} joints and layout {msg_layout!r}: no known layout'
    if n != layout.n_joints:
        return None, f'{n} joints, layout {layout.name} has {layout.n_joints}'
    return layout, ''


def read_frame(positions: np.ndarray, confidence: np.ndarray, joint_names: list[str], msg_layout: str,
               wanted_layout: str = 'auto', joint: str = '') -> FrameInput:
    """Hand (the ``joint``, default the layout's right hand) and torso joints in common axes, with faults."""
    faults: list[tuple[str, str]] = []
    n = len(positions)
    if n == 0:
        return FrameInput(None, None, None, [('empty skeleton', 'a skeleton without joints')])
    layout, why = resolve_layout(wanted_layout, msg_layout, n)
    if layout is None:
        return FrameInput(None, None, None, [('joint count mismatch', why)])
    if len(confidence) != n:
        faults.append(('confidence count mismatch', f'{len(confidence)} confidences for {n} joints'))
        confidence = np.full(n, 2, dtype=np.uint8)
    names = list(joint_names) if len(joint_names) == n else list(layout.joints)

    def index(name: str) -> int | None:
        try:
            return names.index(name)
        except ValueError:
            return None

    pos = layout.to_common(np.asarray(positions, dtype=float).reshape(n, 3))
    hand = None
    k = index(joint or layout.right_hand)
    if k is None:
        faults.append(('missing hand joint', f'no joint {joint or layout.right_hand!r} in the skeleton'))
    elif confidence[k] == NOT_TRACKED:
        faults.append(('hand not tracked', f'{names[k]} is NOT_TRACKED'))
    elif not np.all(np.isfinite(pos[k])):
        faults.append(('non-finite coordinates', f'{names[k]} is {positions[k].tolist()}'))
    else:
        hand = pos[k]
    torso = None
    ids = [index(j) for j in (layout.left_shoulder, layout.right_shoulder, layout.spine_base, layout.spine_top)]
    if all(i is not None for i in ids):
        pts = [pos[i] for i in ids]
        if all(np.all(np.isfinite(p)) for p in pts) and all(confidence[i] != NOT_TRACKED for i in ids):
            torso = (pts[0], pts[1], pts[2], pts[3])
        elif hand is not None and not all(np.all(np.isfinite(p)) for p in pts):
            faults.append(('non-finite coordinates', 'a torso joint is NaN or infinite'))
    joints = pos.copy()
    joints[(np.asarray(confidence) == NOT_TRACKED) | ~np.all(np.isfinite(joints), axis=1)] = np.nan
    return FrameInput(hand, torso, layout, faults, joints)


def detector_joints(layout: Layout) -> list[str]:
    """Joints the detector reads from a skeleton of ``layout``: the right hand, then the person frame's torso."""
    return [layout.right_hand, layout.left_shoulder, layout.right_shoulder, layout.spine_base, layout.spine_top]


def hand_and_torso(layout: Layout, positions: np.ndarray, confidence: np.ndarray,
                   joints: tuple[str, ...] | list[str] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What :func:`read_frame` picks, for every frame of a recording at once.

    ``positions`` (N, J, 3) in common axes, ``confidence`` (N, J); ``joints`` names the J columns
    when they are not all of the layout's (e.g. :func:`detector_joints`). Returns the right hand (N, 3),
    NaN rows where it is unusable; the torso joints (N, 4, 3) (left shoulder, right shoulder,
    spine base, spine top); and whether each frame's torso is usable (N,).
    """
    if joints is not None:
        layout = replace(layout, joints=tuple(joints))  # the same joints, fewer columns
    k = layout.index(layout.right_hand)
    hand = np.array(positions[:, k], dtype=float)
    ok = (confidence[:, k] != NOT_TRACKED) & np.all(np.isfinite(hand), axis=1)
    hand[~ok] = np.nan
    ids = [layout.index(j) for j in (layout.left_shoulder, layout.right_shoulder, layout.spine_base, layout.spine_top)]
    torso = np.asarray(positions[:, ids], dtype=float)
    torso_ok = np.all(np.isfinite(torso), axis=(1, 2)) & np.all(confidence[:, ids] != NOT_TRACKED, axis=1)
    return hand, torso, torso_ok
