"""Evaluation: traces of rollouts and replays, ZMP from contacts / centroidal dynamics / placo, metrics, scenarios.

Imports ``biped.core``, ``biped.model``, ``biped.task`` and ``reference``; never ``viz``, ``apps`` or ``learning``.
"""
