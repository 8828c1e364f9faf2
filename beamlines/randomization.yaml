# Domain randomisation for training agents that must work on a machine they never saw (docs/sim2real.md).
# One-sigma widths (mm, degrees, fractions) of what the machine may still hide after calibration: sized so
# that the spot of a randomised system1 moves by a few hundredths of a mm from the calibrated twin's, the
# size of the calibrated twin's own held-out error (docs/calibration.md), with a margin.
poses: {translation: 0.02, tilt: 0.002}      # each element's pose against its (calibrated) file
detector: {translation: 0.02, tilt: 0.005}   # the camera's mounting
surfaces: {relative: 0.003}                  # radius and focal length
source: {translation: 0.01, tilt: 0.001, relative: 0.02}   # pointing drift and beam size
motion: {scale: 0.02, cross: 0.01, lever: 0.1, wobble: 0.001}   # motor scales, skewed stages, pivots, wobble
readout: {scale: 0.05, offset: 0.005, noise: [0.002, 0.002, 0.001, 0.001]}   # the size readout; jitter per reading
