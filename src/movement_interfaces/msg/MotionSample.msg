# One frame of one body's right hand together with the motion detector's state for that frame.
# Hand position and activity travel in one stamped message, so no consumer depends on two topics
# arriving in step (executor order, a C++ consumer or a bridge can no longer split them).
# header.stamp: sensor time of the frame; header.frame_id: the frame of `position` (the body's person frame).

uint8 IDLE = 0
uint8 ACTIVE = 1

std_msgs/Header header
# Camera that saw the body: a name unique in the house (for example "living_room"); "" for a lone camera.
string camera
# The body as REP-155 (ROS4HRI) names transient bodies: unique per camera and per appearance; a body that
# the tracker loses and finds again gets a new id. Built by the detector from the sensor's body id.
string body_id
# Number of this body's current (ACTIVE) or last (IDLE) movement; increments at each start, 0 before the first.
uint32 movement_id
# IDLE or ACTIVE, as the detector judged this frame.
uint8 state
# Right-hand position in metres, in header.frame_id.
geometry_msgs/Point position
