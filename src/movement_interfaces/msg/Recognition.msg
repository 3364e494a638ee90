# The class of one movement as one recognizer sees it.

std_msgs/Header header
# Which recognizer produced this (for example "dmp" or "hmm").
string recognizer
# Whose movement this was, as in MotionSample: camera, body (REP-155 style id) and the body's movement number.
string camera
string body_id
uint32 movement_id
# Recognized class, or "unknown" when the confidence is below the reject threshold.
string label
# Score of the best class, in [0, 1].
float64 confidence
# Every class with its score (vision_msgs/Classification shape); scores sum to 1.
ClassHypothesis[] results
# Sensor time of the first and last sample of the movement (seen so far, if partial).
builtin_interfaces/Time movement_start
builtin_interfaces/Time movement_end
# True for an early recognition of a movement still in progress; false for the final one.
bool partial
# Wall-clock time the recognizer spent on this movement.
builtin_interfaces/Duration processing_time
# The MovementSegment revision this answer is for (0 for the first closing; finals are published per revision).
uint32 revision
