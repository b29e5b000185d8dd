"""The walking task: config, commands, reference path, state, observation, reward table, starts, gymnasium front ends.

Imports ``biped.core``, ``biped.model``, ``biped.sim`` and ``reference``; never ``learning``.
"""
