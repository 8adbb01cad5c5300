"""The old home of the survey mission's studies, now :mod:`pgr.studies.reproduction.ch1_mission`: its names
importable here for the callers not yet moved (``tests/studies/test_mission.py``)."""

from pgr.studies.reproduction.ch1_mission import LASERS, _groups, _seeds_table

__all__ = ["LASERS", "_groups", "_seeds_table"]
