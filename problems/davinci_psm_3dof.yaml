# Three dVRK PSM joints, each designed on its own (the paper ignores coupling between degrees
# of freedom, §7.1).  The two rotary joints are expressed at the tool tip as equivalent linear
# joints (illustrative values; moving mass and damping at the tip, from the same RA-L 2019
# identification scaled to a 0.15 m lever): outer yaw, outer pitch, insertion.
name: davinci_psm_3dof
description: dVRK PSM yaw, pitch and insertion at 1 kHz, one design per joint
environments:
  - {name: soft tissue, stiffness: 100.0, damping: 0.5}
  - {name: firm tissue, stiffness: 600.0, damping: 1.5}
objective: {band_hz: [0.1, 5.0], points: 40}
joints:
  - name: outer_yaw
    robot:
      master: {mass: 0.25, damping: 1.5}
      slave: {mass: 1.1, damping: 2.5}
    controller:
      rate_hz: 1000
      gains: {k: 800.0, w0: 62.83}
      free: [k, w0, m_s_ff]
      bounds: {k: [200, 2500], w0: [12.566, 377.0], m_s_ff: [0.0, 1.1]}
  - name: outer_pitch
    robot:
      master: {mass: 0.25, damping: 1.5}
      slave: {mass: 1.4, damping: 3.0}
    controller:
      rate_hz: 1000
      gains: {k: 800.0, w0: 62.83}
      free: [k, w0, m_s_ff]
      bounds: {k: [200, 2500], w0: [12.566, 377.0], m_s_ff: [0.0, 1.4]}
  - name: insertion
    robot:
      master: {mass: 0.2, damping: 1.0}
      slave: {mass: 0.71, damping: 1.2}
    controller:
      rate_hz: 1000
      gains: {k: 1000.0, w0: 75.4}
      free: [k, w0, m_s_ff]
      bounds: {k: [200, 1800], w0: [12.566, 377.0], m_s_ff: [0.0, 0.71]}
