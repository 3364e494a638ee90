# One real movement as the house (or a robot) should act on it: reported once, even when several cameras saw
# it, with the evidence of every camera and recognizer that contributed.
# header.stamp: sensor time of the movement's end; header.frame_id: the house frame of `position` ("house").
#
# Kinds, all sharing the movement's event_id: MOVEMENT_ENDED as soon as the detector closed the movement (no
# label yet: a robot may turn to the writer); LETTER when it is judged a letter; CORRECTION when a LETTER
# already sent changes its label (a later revision of the movement, another camera's view); RETRACTION when
# a LETTER already sent turns out to be no letter. recognized_letter carries only LETTER and CORRECTION labels.
uint8 LETTER=0
uint8 CORRECTION=1
uint8 RETRACTION=2
uint8 MOVEMENT_ENDED=3
uint8 kind
# Unique per real movement, kept by its corrections and retractions.
string event_id

std_msgs/Header header
# Recognized class (LETTER, CORRECTION; the retracted label for RETRACTION; empty for MOVEMENT_ENDED).
string label
# Fused confidence of `label`, in [0, 1].
float64 confidence
# The body that wrote it (REP-155 style id of the winning camera's view) and that camera's name, as the
# detector's `camera` parameter (empty for a lone camera; never a frame id).
string body_id
string camera
# The room of that camera (the house file's; without one, the camera's name).
string room
# Where the writer stood: the torso in the house frame, metres (NaN when no house file places the camera).
geometry_msgs/Point position
# The movement's highest detector revision fused into this event.
uint32 revision
# Sensor time of the first and last sample of the movement.
builtin_interfaces/Time movement_start
builtin_interfaces/Time movement_end
# The final Recognitions (every camera, every recognizer) fused into this event.
Recognition[] evidence
