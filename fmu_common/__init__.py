"""Shared FMI 2.0 plumbing for the project's pythonfmu co-simulation slaves.

It runs inside the FMUs, so it imports the standard library and pythonfmu only.  A model declares
its variables once; the rest (model description, checks, state, errors) follows.  See docs/design.md.
"""
