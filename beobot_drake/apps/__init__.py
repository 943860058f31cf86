"""The commands, the top layer (DESIGN.md "Layout": algorithms <- systems <- diagrams <- apps).

The simulate job (``beobot simulate``), the training job (``beobot train``),
the exports of a run, the experiment runner (``beobot evaluate``, ``sweep``),
deploy, record/replay and the sim driver, calibration and the road tool live
here; ``cli.py`` (the ``beobot`` entry point) belongs to this layer too. The
apps may import every layer below; nothing below imports the apps
(``scripts/import_graph.py`` checks it).
"""
