"""Bring-up of the helix graph: the graph spec, the supervisor, `helix`, the main job."""
