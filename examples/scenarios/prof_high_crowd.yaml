# PROF route at peak hours (Table I: 0.36 people/m, 12-2 p.m., sunny).
# Run: .venv/bin/beobot simulate --scenario examples/scenarios/prof_high_crowd.yaml
route: PROF
crowd: high
random_seed: 11
world:
  lighting: sunny
manual_driver:
  cruise_speed: 0.7
station:
  lrf:
    range_noise_std: 0.02
