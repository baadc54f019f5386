# Modal model of a robot wrist at its tool centre point with a close pair of bending modes: X
# bending at 20.0 Hz and Y bending at 20.1 Hz (0.5 % apart, orthogonal shapes), beside a 12 Hz
# and a 47 Hz mode; zeta 1.5 % for all four. Shapes are unit-modal-mass (1/sqrt(kg)) at the TCP
# tri-axial accelerometer. Made by hand for issue 23 (tests/data/README.md); simulate it hit
# along +X and along +Y with `modaltool simulate ... --hit tcp:+Y`.
modaltool_report: 1
reference: {point: tcp, direction: [1.0, 0.0, 0.0]}
channels: [tcp:+X, tcp:+Y, tcp:+Z]
modes:
  - frequency_hz: 12.0     # base rotation
    damping_ratio: 0.015
    shape: {tcp:+X: [0.15, 0.0], tcp:+Y: [0.12, 0.0], tcp:+Z: [0.05, 0.0]}
  - frequency_hz: 20.0     # wrist bending along X
    damping_ratio: 0.015
    shape: {tcp:+X: [0.30, 0.0], tcp:+Y: [0.0, 0.0], tcp:+Z: [0.0, 0.0]}
  - frequency_hz: 20.1     # wrist bending along Y
    damping_ratio: 0.015
    shape: {tcp:+X: [0.0, 0.0], tcp:+Y: [0.30, 0.0], tcp:+Z: [0.0, 0.0]}
  - frequency_hz: 47.0     # forearm torsion
    damping_ratio: 0.015
    shape: {tcp:+X: [0.10, 0.0], tcp:+Y: [-0.15, 0.0], tcp:+Z: [0.20, 0.0]}
