"""The robot and the maths every layer shares: names, spec, geometry, frames, falls, kinematics, ZMP, gait, I/O.

Imports nothing of the project but ``models``.
"""
