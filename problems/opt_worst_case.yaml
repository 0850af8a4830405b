# Worst-case transparency: the largest |ln(z_t/z_e)| over the band and the environments,
# continuous controller, master inertia feed-forward free as well as the slave's.
name: opt_worst_case
description: Worst-case metric, inertia feed-forward on both sides, continuous controller
robot:
  master: {mass: 0.2, damping: 5.0}
  slave: {mass: 0.7, damping: 25.0}
controller:
  gains: {k: 1000.0, w0: 75.4}
  free: [k, w0, m_m_ff, m_s_ff]
  bounds: {k: [200, 3000], w0: [12.566, 314.16], m_m_ff: [0.0, 0.2], m_s_ff: [0.0, 1.0]}
environments:
  - {name: soft tissue, stiffness: 100.0, damping: 1.0}
  - {name: rubber band, stiffness: 1000.0, damping: 2.0}
objective: {band_hz: [0.1, 5.0], points: 40, metric: worst_case}
