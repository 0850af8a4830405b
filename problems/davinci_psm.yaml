# da Vinci Research Kit, PSM insertion joint (prismatic), driven from a light master joint.
# Sources (illustrative, rounded):
#   slave: moving mass 0.71 kg, viscous 1.2 N·s/m, Coulomb 0.45 N — dVRK dynamic identification,
#          Wang et al., RA-L 2019 (docs/theory.md §3);
#   loop:  the dVRK runs teleoperation at 1 kHz (certified as the exact sampled-data loop);
#   master: a light MTM-like joint, 0.2 kg and 1.0 N·s/m (assumed: the MTM is designed light);
#   encoders: 2 µm (slave) and 5 µm (master) at the joint output (assumed);
#   tissue: soft-tissue stiffnesses 100–1000 N/m with light damping (typical surgical palpation).
# Light damping leaves little room for feed-forward: at 1 kHz condition 3a alone needs
# b_m >= k·T/2, i.e. k <= 2000 N/m for b_m = 1 N·s/m; over the default uncertainty box (dampings
# down to 80 %: 0.8 and 0.96 N·s/m) condition 3c allows k <= 873 N/m without feed-forward.
# The stated gains (k = 600 N/m, w0 = 12 Hz) are certified by `check` over that box with margin:
# they stay absolutely stable down to 0.44 N·s/m master and 0.48 N·s/m slave damping and up to
# k × 1.45.  `solve` starts from them and goes to the boundary.
name: davinci_psm
description: dVRK PSM insertion joint at 1 kHz against soft tissue
robot:
  master: {mass: 0.2, damping: 1.0, coulomb: 0.1, encoder_resolution: 5.0e-6}
  slave: {mass: 0.71, damping: 1.2, coulomb: 0.45, encoder_resolution: 2.0e-6}
controller:
  rate_hz: 1000
  delay_s: 0.0
  gains: {k: 600.0, w0: 75.39822368615503}
  free: [k, w0, m_s_ff]
  bounds: {k: [200, 1800], w0: [12.566, 377.0], m_s_ff: [0.0, 0.71]}
  friction_compensation: {model: dahl, level: 1.0}
environments:
  - {name: soft tissue, stiffness: 100.0, damping: 0.5}
  - {name: tissue, stiffness: 300.0, damping: 1.0}
  - {name: firm tissue, stiffness: 1000.0, damping: 2.0}
objective: {band_hz: [0.1, 5.0], points: 50}
scenarios:
  - name: rubber-band
    duration_s: 6
    operator: {motion: sine, amplitude: 0.02, frequency_hz: 0.5}
    hand: {mass: 0.1, damping: 5, stiffness: 500}
    environment: {stiffness: 300, damping: 2}
    nonideal: {friction: true, quantization: true, sampling: true}
  - name: free-space
    duration_s: 4
    operator: {motion: sine, amplitude: 0.03, frequency_hz: 1.0}
    hand: {mass: 0.1, damping: 5, stiffness: 500}
    environment: none
    nonideal: {friction: true, quantization: true, sampling: true}
