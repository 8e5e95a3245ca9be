"""Evaluation harness of the tracking core (evaluation side: it reads the simulator's ground
truth, which no controller-side code may do): sequences from the simulator core, synthetic
detections, scoring with py-motmetrics, the speed x spacing x FPS grid, plots. See
docs/tracking.md and scripts/bench_tracking.py."""
