"""The commands, the top layer (DESIGN.md "Layout": algorithms <- systems <- diagrams <- apps).

The training job (``beobot train``), the exports of a run, the experiment
runner (``beobot evaluate``, ``sweep``), calibration and the road tool live
here; ``cli.py`` and ``simulate_job.py`` belong to this layer too (they stay
at the package's top level for now). The apps may import every layer below;
nothing below imports the apps (``scripts/import_graph.py`` checks it).
"""
