"""The classroom app: a viser server showing the robots, their DH frames, matrices and derivations.

The only package that imports viser.  Start it with ``python -m app``.
"""
