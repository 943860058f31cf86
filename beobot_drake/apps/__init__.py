"""Applications on top of the diagrams: the experiment runner (``beobot evaluate``, ``sweep``).

Imports point down: the apps may use the config, the jobs, the analysis and
the experiments package; nothing below imports the apps.
"""
