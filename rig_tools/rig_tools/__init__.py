"""Timing monitor, recorder, replay and the rig command line."""
