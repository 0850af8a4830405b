# A 1 kHz loop whose encoders limit the gains: quantization noise, passed by the coupling
# (k·q·√(2/12)) and amplified by the acceleration estimator (up to m_s_ff·w0²·q/√12 at high
# frequency), must stay under 10 mN RMS in each actuator command (synth.noise).  Without the
# limit the optimizer takes k = 3000 N/m, w0 = 72 rad/s, m_s_ff = 0.37 kg (33 mN of noise);
# with it, the slave command's noise sits at the limit (k ≈ 860 N/m, w0 ≈ 55 rad/s).
name: opt_noise_limit
description: Encoder noise limits w0 (1 kHz, 20 um encoders, 10 mN RMS)
robot:
  master: {mass: 0.3, damping: 4.0, encoder_resolution: 2.0e-5}
  slave: {mass: 0.8, damping: 12.0, encoder_resolution: 2.0e-5}
controller:
  rate_hz: 1000
  gains: {k: 1000.0, w0: 60.0}
  free: [k, w0, m_s_ff]
  bounds: {k: [200, 3000], w0: [12.566, 600.0], m_s_ff: [0.0, 1.0]}
constraints: {force_noise_rms_max: 0.010}
environments:
  - {name: soft tissue, stiffness: 150.0, damping: 1.0}
  - {name: firm tissue, stiffness: 800.0, damping: 2.0}
objective: {band_hz: [0.1, 5.0], points: 40}
