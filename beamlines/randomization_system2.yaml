# Domain randomisation sized for system2 from what its calibration left (docs/sim2real.md): 0.45 times
# the widths of randomization_narrow.yaml (readout noise unchanged). system2's longer lever arms make the
# same errors move its spot about twice as far as system1's: randomization_narrow.yaml moves the
# 300-sample calibrated system2 twin's spot by a median WMAE of 0.066 mm, four times the twin's median
# residual on its calibration samples (0.015 mm). With these widths a draw moves it by a median of
# 0.030 mm (mean 0.032, p90 0.051; seed 0, 400 random configurations), twice that residual, the margin
# randomization_narrow.yaml gives system1. Measured with
#   python -m rl.transfer spread --system system2 --spec beamlines/randomization_system2.yaml
# One-sigma widths: mm, degrees, fractions (see randomization.yaml for what each field perturbs).
poses: {translation: 0.0045, tilt: 0.00045}
detector: {translation: 0.0045, tilt: 0.001125}
surfaces: {relative: 0.000675}
source: {translation: 0.00225, tilt: 0.000225, relative: 0.0045}
motion: {scale: 0.0045, cross: 0.00225, lever: 0.0225, wobble: 0.000225}
readout: {scale: 0.01125, offset: 0.001125, noise: [0.002, 0.002, 0.001, 0.001]}
