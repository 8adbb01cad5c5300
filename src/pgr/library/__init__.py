"""The library tier: the numerics of PGR, importable without a display, a file or a plotting library.

Foundation (``errors``, ``params``, ``resources``, ``native``, ``_backend``), geometry and the models,
the laws, the analysis of Chapters 5-6, the hybrid core with the :class:`~pgr.library.hybrid.regulator.Regulator`,
estimation, the dataset readers and the simulation engines. Nothing here imports the studies or the app
(``docs/architecture.md`` has the layers; ``tests/test_layers.py`` holds them).
"""

__version__ = "0.3.0"
