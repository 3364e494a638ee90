# One recognized movement as the house (or a robot) should act on it: reported once, even when several
# cameras saw it, with the evidence of every camera and recognizer that contributed.
# header.stamp: sensor time of the movement's end; header.frame_id: the frame of the camera whose view won.

std_msgs/Header header
# Recognized class; never "unknown" (rejected movements are not events).
string label
# Fused confidence of `label`, in [0, 1].
float64 confidence
# The body that wrote it (REP-155 style id of the winning camera's view) and its camera.
string body_id
string camera
# Sensor time of the first and last sample of the movement.
builtin_interfaces/Time movement_start
builtin_interfaces/Time movement_end
# The final Recognitions (every camera, every recognizer) fused into this event.
Recognition[] evidence
