# Domain randomisation sized from what calibration left (docs/sim2real.md): half the widths of
# randomization.yaml, readout noise unchanged. Measured with
#   python -m rl.transfer spread --system system1 --spec beamlines/randomization_narrow.yaml
# on the 300-sample calibrated system1 twin (seed 0, 400 random configurations): a draw moves the spot
# by a median WMAE of 0.028 mm from the twin's, about twice the twin's median residual on its 300
# calibration samples (0.013 mm; mean 0.018); randomization.yaml moves it by 0.054 mm, more than the
# tightest epsilon (0.05 mm).
# One-sigma widths: mm, degrees, fractions (see randomization.yaml for what each field perturbs).
poses: {translation: 0.01, tilt: 0.001}
detector: {translation: 0.01, tilt: 0.0025}
surfaces: {relative: 0.0015}
source: {translation: 0.005, tilt: 0.0005, relative: 0.01}
motion: {scale: 0.01, cross: 0.005, lever: 0.05, wobble: 0.0005}
readout: {scale: 0.025, offset: 0.0025, noise: [0.002, 0.002, 0.001, 0.001]}
