# A toroidal focusing mirror with a figure error: an undulator source imaged 2:1 (p = 20 m, q = 10 m) at
# 4 mrad, its 400 mm long surface carrying a generated height profile of 0.5 urad RMS slope error
# (PSD ~ f^-2, seeded). The slope error dominates the vertical focus: 2 x 0.5 urad x 10 m = 10 um RMS of
# blur against the 2.5 um RMS image of the source. DOFs: pitch, height and the meridional bender.
#
# Frame: the beam leaves the source along +z, y is up; the mirror deflects up by 8 mrad.
name: toroid_slope_errors
description: Toroidal mirror at 4 mrad, 2:1 focusing, 0.5 urad RMS generated slope error, 3 DOFs.
rays: 4096

source:
  type: synchrotron
  position: [0, 0, 0]
  direction: [0, 0, 1]
  size: [30 um, 5 um]               # RMS horizontal, vertical
  divergence: [15 urad, 8 urad]

elements:
  - name: m1
    type: toroidal
    R: 3333333.3                      # 2 p q / ((p + q) sin(theta)): meridional focus at q = 10 m
    r: 53.3333                        # 2 p q sin(theta) / (p + q): sagittal focus there too
    along_beam: 20 m
    grazing: {angle: 4 mrad, towards: [0, 1, 0]}
    aperture: {width: 30, height: 400}
    slope_error: {rms_slope: 0.5 urad, psd_exponent: 2, spacing: 1 mm, seed: 7}
    motion: local
    adjust:
      z: [-0.2, 0.2]                  # height along the normal (mm)
      tilt_x: [-0.002, 0.002]         # pitch (deg: +-35 urad)
      R: {range: [-1000000, 1000000], step: 200000}   # the bender (mm)

detector:
  name: camera
  along_beam: 10 m
  square_to_beam: {up: [0, 1, 0]}
  facing: +z
  width: 1.0
  height: 1.0
  pixels: [1000, 1000]
