# How much inertia cancellation can a certified design reach as the plant damping changes?
# The dVRK PSM insertion joint (davinci_psm.yaml) at 1 kHz, with the master and slave viscous
# damping swept around their identified values (1.0 and 1.2 N·s/m): light damping leaves little
# room for feed-forward (condition 3a needs b_m >= k·tau, 3c needs b_m·b_s against k·m_s_ff).
# 5 × 5 = 25 full solves with certificates; about a minute with the optimizer on 2 cores.
#   python cli.py sweep problems/sweep_damping.yaml            # → results/sweep_damping/
name: sweep_damping
description: dVRK PSM insertion joint, master × slave viscous damping
base: davinci_psm.yaml
method: optimize
simulate: false
grid:
  robot.master.damping: [0.5, 1.0, 2.0, 4.0, 8.0]
  robot.slave.damping: [0.6, 1.2, 2.4, 4.8, 9.6]
