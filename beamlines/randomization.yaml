# Domain randomisation for training agents that must work on a machine they never saw (docs/sim2real.md).
# One-sigma widths of what a real beamline hides, stated physically (mm, degrees, fractions); every
# episode of training draws a machine around the beamline file it is used with.
poses: {translation: 0.2, tilt: 0.02}        # each element's as-built pose against its file
detector: {translation: 0.2, tilt: 0.05}     # the camera's mounting
surfaces: {relative: 0.01}                   # radius and focal length tolerances, 1 %
source: {translation: 0.1, tilt: 0.01, relative: 0.05}   # pointing drift and beam size
motion: {scale: 0.03, cross: 0.02, lever: 0.3, wobble: 0.003}   # motor scales, skewed stages, pivots, wobble
readout: {scale: 0.05, offset: 0.005, noise: [0.003, 0.003, 0.002, 0.002]}   # the size readout; jitter per reading
