"""Recorder, replay, experiment runner, comparison reports, launch files and graph configurations."""
