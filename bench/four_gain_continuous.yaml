# The speed issue's continuous 4-gain problem: 4 free gains, 3 environments, no sampling;
# master 0.2 kg / 5 N·s/m, slave 1 kg / 25 N·s/m.  bench_profile.py and bench_solve.py time it;
# the tests load it too (tests/helpers.py FOUR_GAIN).  python cli.py solve bench/four_gain_continuous.yaml
name: four_gain_continuous
description: 4 free gains, 3 environments, continuous; master 0.2 kg / 5 N·s/m, slave 1 kg / 25 N·s/m
robot:
  master: {mass: 0.2, damping: 5.0}
  slave: {mass: 1.0, damping: 25.0}
controller:
  gains: {k: 1000.0, w0: 75.0}
  free: [k, w0, m_s_ff, b_s_ff]
  bounds: {k: [200, 3000], w0: [12.566, 314.16], m_s_ff: [0.0, 1.0], b_s_ff: [-10.0, 10.0]}
environments:
  - {name: soft tissue, stiffness: 100.0, damping: 1.0}
  - {name: firm tissue, stiffness: 300.0, damping: 2.0}
  - {name: rubber band, stiffness: 1000.0, damping: 2.0}
objective: {band_hz: [0.1, 5.0], points: 50}
