# One movement of one body as the motion detector closed it: the right hand's path from start to end.
# header.stamp: sensor time at which the end was decided; header.frame_id: the frame of `positions`.

std_msgs/Header header
# Camera and body as in MotionSample.
string camera
string body_id
# The movement_id of the MotionSamples of this movement.
uint32 movement_id
# Sensor time of the first and the last sample of the movement.
builtin_interfaces/Time start
builtin_interfaces/Time end
# Right-hand positions in metres, one per tracked frame, and their times in seconds since `start`.
geometry_msgs/Point[] positions
float64[] times
# 0 for the first closing of a movement; +1 each time the detector publishes the same movement (camera,
# body_id, movement_id) again because it went on (a later end). A higher revision replaces a lower one.
uint32 revision
# The body's torso (spine base and spine top mid) averaged over the movement, metres, in the camera's
# skeleton frame (the frame of its Skeleton messages, which the house file places in the house); NaN when
# the torso was never tracked.
geometry_msgs/Point body_position
