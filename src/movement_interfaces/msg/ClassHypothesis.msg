# One class and its score, as vision_msgs/ObjectHypothesis.
string class_id
# In [0, 1]; the scores of one Recognition sum to 1.
float64 score
