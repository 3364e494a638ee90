# One body seen by a depth camera (Kinect v1/v2, Azure Kinect), in the camera frame.
# header.stamp is the sensor time of the frame, header.frame_id the camera frame.

uint8 NOT_TRACKED = 0
uint8 INFERRED = 1
uint8 TRACKED = 2

std_msgs/Header header
# Body (tracking) id as the sensor assigns it.
uint32 body_id
# Name of the skeleton layout (kinect_v1, kinect_v2, azure_kinect); defines order and meaning of joints.
string layout
# Joint names in layout order; same length as positions and confidence.
string[] joint_names
# Joint positions in metres, in the camera frame of header.frame_id.
geometry_msgs/Point[] positions
# Per joint: NOT_TRACKED, INFERRED or TRACKED.
uint8[] confidence
