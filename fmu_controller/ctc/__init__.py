"""Computed-torque control: the textbook baseline."""
