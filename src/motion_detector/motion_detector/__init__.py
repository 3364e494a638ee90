"""Autotag-style motion detection on skeleton joints: segments movements and hands on the right-hand trajectory."""
