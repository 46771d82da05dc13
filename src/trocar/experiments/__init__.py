"""Experiments: the main job ``trocar run``, its run directory and the report drawn from it."""
