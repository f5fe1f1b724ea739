"""Shared FMI 2.0 plumbing for the project's pythonfmu co-simulation slaves.

Everything in this package runs inside the FMUs, so it imports the Python
standard library and pythonfmu only (no numpy).  A model class declares its
variables once (name, causality, unit, description, valid range); this package
derives from that the model description, parameter checking, value access,
state save/restore and error reporting.
"""
