"""What the paper reports, for the report's "paper" column (§4, Table I, Figs. 18-27).

Numbers are the paper's own (Siagian, Chang, Itti 2014); where it gives no
number for a condition the reference names the figure to read it from.
"""

from __future__ import annotations

# Table I: route length (m), and per crowd: total speed (m/s), total time (s),
# obstacle-avoidance time (s) of the documented autonomous traversals.
TABLE1_LENGTH_M = {"LIBR": 511.25, "PROF": 615.48, "ATHL": 401.16}
TABLE1 = {
    ("LIBR", "low"): {"speed_mps": 0.61, "time_s": 838.35, "avoidance_s": 29.99},
    ("LIBR", "high"): {"speed_mps": 0.44, "time_s": 1165.88, "avoidance_s": 73.13},
    ("PROF", "low"): {"speed_mps": 0.73, "time_s": 840.79, "avoidance_s": 0.00},
    ("PROF", "high"): {"speed_mps": 0.89, "time_s": 692.37, "avoidance_s": 46.10},
    ("ATHL", "low"): {"speed_mps": 0.77, "time_s": 522.21, "avoidance_s": 13.67},
    ("ATHL", "high"): {"speed_mps": 0.68, "time_s": 583.24, "avoidance_s": 27.10},
}

# Fig. 21: Wilcoxon rank-sum p of each lateral offset (m) against 0 m.
FIG21_RANKSUM_P = {1.33: 1.093e-7, 2.33: 0.015, 3.33: 2.476e-5}

# (metric, title, unit, paper's figure, section): the per-condition tables.
METRICS = (
    ("loc_error_median_m", "Localization error, median", "m",
     "overall 0.97 (autonomous 0.96, manual 1.00); conditions 0.75-1.5", "§4.1, Fig. 18"),
    ("loc_error_p75_m", "Localization error, 75th percentile", "m",
     "box tops in Fig. 18", "§4.1, Fig. 18"),
    ("loc_error_max_m", "Localization error, max", "m",
     "7.15 (farthest disparity, all runs)", "§4.1"),
    ("lateral_dev_median_m", "Lateral deviation from the road centre, median", "m",
     "overall 1.37; low crowd 1.23, high 1.55 (autonomous)", "§4.2, Fig. 24"),
    ("avg_speed_mps", "Average speed", "m/s",
     "Table I per route and crowd; 0.66 average autonomous", "§4, Table I"),
    ("collisions", "At-fault collisions (our interventions)", "",
     "a few interventions: obstacles the LRF missed", "§4.2, last part"),
    ("collisions_fast", "At-fault collisions above 0.2 m/s", "",
     "not reported", "§4.2"),
    ("finished", "Finished (reached the goal)", "fraction",
     "every documented traversal reached its goal", "§4"),
)

# The crowd-navigation metrics social-navigation benchmarks report (not in the paper).
CROWD_METRICS = (
    ("crowd_min_clearance_m", "Closest approach to a person (gap)", "m"),
    ("crowd_time_within_0p5m_s", "Time within 0.5 m of a person", "s"),
    ("path_length_ratio", "Path length / route length driven", ""),
)

# The goals for every run (issue 12, closing note).
GOALS = (
    ("collisions", "<=", 0.0, "0 at-fault collisions"),
    ("loc_error_median_m", "<=", 0.5, "localization median <= 0.5 m"),
    ("loc_error_max_m", "<=", 3.0, "localization max <= 3 m"),
    ("lateral_dev_median_m", "<=", 0.5, "lateral median <= 0.5 m"),
    ("avg_speed_mps", ">=", 0.8, "average speed >= 0.8 m/s"),
    ("finished", "==", True, "finished"),
)
