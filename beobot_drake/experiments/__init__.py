"""The experiment layer (§4): protocols, sweeps, task keys, the run cache, statistics, reports.

Pure Python (numpy, scipy, matplotlib): nothing here imports Drake, the
systems, the diagrams or the apps. The apps layer (``beobot_drake/apps``)
turns these task lists into scenarios, runs them on an executor and hands the
summaries back here to be aggregated (DESIGN.md "Experiments").
"""
