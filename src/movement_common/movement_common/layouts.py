"""Skeleton layouts of the depth cameras this project reads: joints, their order and axis conventions.

Every layout converts its own camera coordinates into one common convention,
Kinect skeleton space (metres):

- x towards the sensor's left, which is the right of a person facing the sensor,
- y up,
- z from the sensor towards the person.

Kinect v1 and v2 publish skeleton space as is. The Azure Kinect ROS driver
publishes the body-tracking SDK's depth-camera coordinates (x right and y down
as the camera looks, z forward) converted from millimetres to metres, in
``depth_camera_link``; converting it flips x and y. So a letter written by a
person comes out the same way round from every layout: in the common frame,
for a person facing the camera, x runs to the writer's right and y up, as the
writer sees the letter.

Frames (REP-103/105; see docs/graph.md): skeleton-space axes are not REP-103 body
axes (x forward, y left, z up), so their frames are not ``_link`` frames. The
Kinect v1/v2 layouts name theirs ``<camera>_skeleton_frame`` (x the sensor's left,
y up, z towards the person); the Azure Kinect driver's ``depth_camera_link`` keeps
the driver's own name (its axes are the optical ones: x right, y down, z forward).
A body's person frame is ``body_<id>_skeleton_frame`` (REP-155's ``body_<id>``
with skeleton-space axes: x the person's right, y up, z out of the back);
:data:`SKELETON_TO_REP103` turns skeleton-space vectors into the REP-103 axes of
``<camera>_link`` / ``body_<id>``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np


@dataclass(frozen=True)
class Layout:
    name: str
    joints: tuple[str, ...]
    right_hand: str
    left_shoulder: str
    right_shoulder: str
    spine_base: str
    spine_top: str
    frame_id: str
    #: Multiplies each camera axis to obtain the common (Kinect skeleton space) axes.
    axis_signs: tuple[float, float, float]
    description: str

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    def index(self, joint: str) -> int:
        try:
            return self.joints.index(joint)
        except ValueError:
            raise KeyError(f'layout {self.name} has no joint {joint!r}') from None

    def bones(self) -> list[tuple[int, int]]:
        """Joint index pairs to draw as bones (the :data:`BONES` this layout has both joints of)."""
        return list(_bones(self))

    def to_common(self, points: np.ndarray) -> np.ndarray:
        """Camera coordinates of this layout (..., 3) to the common Kinect skeleton-space axes."""
        return np.asarray(points, dtype=float) * np.asarray(self.axis_signs)

    def from_common(self, points: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_common` (the signs are their own inverse)."""
        return self.to_common(points)


#: Bones by joint-name pairs, for all layouts at once; a layout uses the pairs whose joints it has.
BONES: tuple[tuple[str, str], ...] = (
    ('HipCenter', 'Spine'), ('Spine', 'ShoulderCenter'), ('ShoulderCenter', 'Head'),
    ('SpineBase', 'SpineMid'), ('SpineMid', 'SpineShoulder'), ('SpineShoulder', 'Neck'), ('Neck', 'Head'),
    ('ShoulderCenter', 'ShoulderLeft'), ('ShoulderCenter', 'ShoulderRight'),
    ('SpineShoulder', 'ShoulderLeft'), ('SpineShoulder', 'ShoulderRight'),
    ('ShoulderLeft', 'ElbowLeft'), ('ElbowLeft', 'WristLeft'), ('WristLeft', 'HandLeft'),
    ('ShoulderRight', 'ElbowRight'), ('ElbowRight', 'WristRight'), ('WristRight', 'HandRight'),
    ('HipCenter', 'HipLeft'), ('HipCenter', 'HipRight'), ('SpineBase', 'HipLeft'), ('SpineBase', 'HipRight'),
    ('HipLeft', 'KneeLeft'), ('KneeLeft', 'AnkleLeft'), ('AnkleLeft', 'FootLeft'),
    ('HipRight', 'KneeRight'), ('KneeRight', 'AnkleRight'), ('AnkleRight', 'FootRight'),
    ('PELVIS', 'SPINE_NAVEL'), ('SPINE_NAVEL', 'SPINE_CHEST'), ('SPINE_CHEST', 'NECK'), ('NECK', 'HEAD'),
    ('SPINE_CHEST', 'CLAVICLE_LEFT'), ('CLAVICLE_LEFT', 'SHOULDER_LEFT'), ('SHOULDER_LEFT', 'ELBOW_LEFT'),
    ('ELBOW_LEFT', 'WRIST_LEFT'), ('WRIST_LEFT', 'HAND_LEFT'),
    ('SPINE_CHEST', 'CLAVICLE_RIGHT'), ('CLAVICLE_RIGHT', 'SHOULDER_RIGHT'), ('SHOULDER_RIGHT', 'ELBOW_RIGHT'),
    ('ELBOW_RIGHT', 'WRIST_RIGHT'), ('WRIST_RIGHT', 'HAND_RIGHT'),
    ('PELVIS', 'HIP_LEFT'), ('HIP_LEFT', 'KNEE_LEFT'), ('KNEE_LEFT', 'ANKLE_LEFT'), ('ANKLE_LEFT', 'FOOT_LEFT'),
    ('PELVIS', 'HIP_RIGHT'), ('HIP_RIGHT', 'KNEE_RIGHT'), ('KNEE_RIGHT', 'ANKLE_RIGHT'),
    ('ANKLE_RIGHT', 'FOOT_RIGHT'),
)

@cache
def _bones(layout: Layout) -> tuple[tuple[int, int], ...]:
    """Once per layout: the RViz markers ask for every skeleton message, 30 times a second."""
    names = set(layout.joints)
    return tuple((layout.index(a), layout.index(b)) for a, b in BONES if a in names and b in names)


KINECT_V1 = Layout(
    name='kinect_v1',
    joints=('HipCenter', 'Spine', 'ShoulderCenter', 'Head',
            'ShoulderLeft', 'ElbowLeft', 'WristLeft', 'HandLeft',
            'ShoulderRight', 'ElbowRight', 'WristRight', 'HandRight',
            'HipLeft', 'KneeLeft', 'AnkleLeft', 'FootLeft',
            'HipRight', 'KneeRight', 'AnkleRight', 'FootRight'),
    right_hand='HandRight', left_shoulder='ShoulderLeft', right_shoulder='ShoulderRight',
    spine_base='HipCenter', spine_top='ShoulderCenter',
    frame_id='kinect_v1_skeleton_frame', axis_signs=(1.0, 1.0, 1.0),
    description='Kinect for Windows v1 SDK (NUI_SKELETON_POSITION_*), skeleton space: '
                'x to the sensor\'s left, y up, z towards the person, metres')

KINECT_V2 = Layout(
    name='kinect_v2',
    joints=('SpineBase', 'SpineMid', 'Neck', 'Head',
            'ShoulderLeft', 'ElbowLeft', 'WristLeft', 'HandLeft',
            'ShoulderRight', 'ElbowRight', 'WristRight', 'HandRight',
            'HipLeft', 'KneeLeft', 'AnkleLeft', 'FootLeft',
            'HipRight', 'KneeRight', 'AnkleRight', 'FootRight',
            'SpineShoulder', 'HandTipLeft', 'ThumbLeft', 'HandTipRight', 'ThumbRight'),
    right_hand='HandRight', left_shoulder='ShoulderLeft', right_shoulder='ShoulderRight',
    spine_base='SpineBase', spine_top='SpineShoulder',
    frame_id='kinect_v2_skeleton_frame', axis_signs=(1.0, 1.0, 1.0),
    description='Kinect for Windows v2 SDK (JointType_*), camera space: '
                'x to the sensor\'s left, y up, z towards the person, metres')

AZURE_KINECT = Layout(
    name='azure_kinect',
    joints=('PELVIS', 'SPINE_NAVEL', 'SPINE_CHEST', 'NECK',
            'CLAVICLE_LEFT', 'SHOULDER_LEFT', 'ELBOW_LEFT', 'WRIST_LEFT',
            'HAND_LEFT', 'HANDTIP_LEFT', 'THUMB_LEFT',
            'CLAVICLE_RIGHT', 'SHOULDER_RIGHT', 'ELBOW_RIGHT', 'WRIST_RIGHT',
            'HAND_RIGHT', 'HANDTIP_RIGHT', 'THUMB_RIGHT',
            'HIP_LEFT', 'KNEE_LEFT', 'ANKLE_LEFT', 'FOOT_LEFT',
            'HIP_RIGHT', 'KNEE_RIGHT', 'ANKLE_RIGHT', 'FOOT_RIGHT',
            'HEAD', 'NOSE', 'EYE_LEFT', 'EAR_LEFT', 'EYE_RIGHT', 'EAR_RIGHT'),
    right_hand='HAND_RIGHT', left_shoulder='SHOULDER_LEFT', right_shoulder='SHOULDER_RIGHT',
    spine_base='PELVIS', spine_top='SPINE_CHEST',
    frame_id='depth_camera_link', axis_signs=(-1.0, -1.0, 1.0),
    description='Azure Kinect Body Tracking SDK (K4ABT_JOINT_*), depth camera coordinates as the ROS driver '
                'publishes them: x right and y down as the camera looks, z forward, metres')

LAYOUTS: dict[str, Layout] = {lay.name: lay for lay in (KINECT_V1, KINECT_V2, AZURE_KINECT)}


def get_layout(name: str) -> Layout:
    try:
        return LAYOUTS[name]
    except KeyError:
        raise KeyError(f'unknown skeleton layout {name!r}; known: {", ".join(LAYOUTS)}') from None


def layout_for_joint_count(n: int) -> Layout | None:
    """The layout with ``n`` joints, or ``None`` when no layout has that many."""
    return next((lay for lay in LAYOUTS.values() if lay.n_joints == n), None)


#: Rows: REP-103 axes (x forward, y left, z up) in skeleton-space coordinates (x the sensor's left = a facing
#: person's right, y up, z from the sensor towards the person). For a camera, "forward" is its viewing direction
#: (+z of skeleton space) and "left" its own left (+x); for a body frame, forward is out of the chest (-z of the
#: person frame) and left the person's left (-x).
SKELETON_TO_REP103 = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
#: The same for a person frame (x the person's right, y up, z out of the back).
PERSON_TO_REP103 = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def skeleton_to_rep103(points: np.ndarray, person: bool = False) -> np.ndarray:
    """Skeleton-space points (..., 3) of a camera frame (or a person frame) in REP-103 axes."""
    r = PERSON_TO_REP103 if person else SKELETON_TO_REP103
    return np.asarray(points, dtype=float) @ r.T


def camera_frame_id(camera: str, layout: Layout) -> str:
    """The frame of a camera's skeleton coordinates: ``<camera>_skeleton_frame`` (the layout's default frame
    name without a camera name; the Azure driver's frame keeps its driver name prefixed by the camera)."""
    if not camera:
        return layout.frame_id
    return f'{camera}_{layout.frame_id}' if layout.name == 'azure_kinect' else f'{camera}_skeleton_frame'


def body_frame_id(body_id: str, camera: str = '') -> str:
    """A body's person frame, REP-155 style: ``[<camera>_]body_<id>_skeleton_frame``."""
    return f'{camera + "_" if camera else ""}body_{body_id}_skeleton_frame'
