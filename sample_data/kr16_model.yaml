# Modal model of a KR 16-class six-axis arm at its tool centre point, arm stretched out, no
# payload: the wrist mode at 15 Hz, zeta 0.05, and its neighbours. Shapes are unit-modal-mass
# (1/sqrt(kg)) at the TCP tri-axial accelerometer; the hammer hits the TCP along +X.
# bump.h5 and bump.csv were made from this file with the commands in README.md beside it.
modaltool_report: 1
reference: {point: tcp, direction: [1.0, 0.0, 0.0]}
channels: [tcp:+X, tcp:+Y, tcp:+Z]
modes:
  - frequency_hz: 8.6      # base rotation (axis 1) against the floor mount
    damping_ratio: 0.035
    modal_mass_kg: 44.44444444444444
    shape: {tcp:+X: [0.15, 0.0], tcp:+Y: [0.32, 0.0], tcp:+Z: [0.02, 0.0]}
  - frequency_hz: 15.0     # wrist mode (axes 4-6), the seed's
    damping_ratio: 0.05
    modal_mass_kg: 8.163265306122449
    shape: {tcp:+X: [0.35, 0.0], tcp:+Y: [-0.08, 0.0], tcp:+Z: [0.06, 0.0]}
  - frequency_hz: 27.5     # upper arm bending (axis 3)
    damping_ratio: 0.025
    modal_mass_kg: 69.44444444444444
    shape: {tcp:+X: [0.12, 0.0], tcp:+Y: [0.05, 0.0], tcp:+Z: [0.3, 0.0]}
  - frequency_hz: 52.0     # forearm torsion
    damping_ratio: 0.018
    modal_mass_kg: 30.864197530864196
    shape: {tcp:+X: [0.18, 0.0], tcp:+Y: [-0.22, 0.0], tcp:+Z: [-0.1, 0.0]}
