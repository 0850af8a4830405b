# Robust design over a box of plants: the slave's payload mass and both dampings are only known
# to within a range (a tool change, temperature-dependent friction).  The design must be
# certified at every corner of the box; the objective is the worst corner's.  Both slave
# feed-forward gains are free, and the loop is continuous (as in the paper's analysis).
name: opt_robust_box
description: Robust design over a mass and damping box, slave inertia and damping feed-forward free
robot:
  master: {mass: 0.25, damping: [3.0, 5.0]}
  slave: {mass: [0.5, 0.9], damping: [15.0, 25.0]}
controller:
  gains: {k: 800.0, w0: 60.0}
  free: [k, w0, m_s_ff, b_s_ff]
  bounds: {k: [200, 3000], w0: [12.566, 314.16], m_s_ff: [0.0, 1.2], b_s_ff: [-10.0, 10.0]}
environments:
  - {name: soft tissue, stiffness: 100.0, damping: 1.0}
  - {name: firm tissue, stiffness: 600.0, damping: 2.0, weight: 2.0}
objective: {band_hz: [0.1, 5.0], points: 40, metric: log, robust: worst}
