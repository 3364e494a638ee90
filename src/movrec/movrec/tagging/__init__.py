"""Tagging recordings: Autotag (the motion detector over a house's bags), the tag editor, and the export of
tags as trajectories."""
