# The two-toroid KB beamline of NSLS-II blop's simulated tutorial (src/blop/sim/xrt_kb_model.py in
# NSLS-II/blop, an xrt model; docs/source/tutorials/xrt-kb-mirrors.md): a geometric source, a
# vertically focusing toroid 10 m downstream, a horizontally focusing one 1 m further, both at 5 degrees,
# and a screen. Its DOFs are the two benders (the meridional radii R), in blop's tutorial ranges
# (V 25 000-45 000 mm, H 15 000-35 000 mm); blop's optimum is near the nominal radii.
#
# Frame: the beam leaves the source along +z, y is up, x = y x z (xrt's frame is x, y = beam, z = up:
# here (x, y, z) = (-x_xrt, z_xrt, y_xrt)). Energy and reflectivity are ignored (geometry only).
name: kb_blop
description: blop's simulated KB beamline (two toroids at 5 deg, benders as DOFs), traced exactly.
rays: 4096

source:
  type: synchrotron
  position: [0, 0, 0]
  direction: [0, 0, 1]
  size: [0.2 mm, 0.1 mm]               # RMS horizontal, vertical (xrt GeometricSource dx, dz)
  divergence: [0.15 mrad, 0.1 mrad]    # RMS horizontal, vertical (xrt dxprime; dzprime at xrt's default)

elements:
  - name: m1                           # vertical focusing: deflects the beam up by 10 degrees
    type: toroidal
    R: 38245                           # meridional radius (mm): the vertical bender
    r: 100000000                       # sagittal radius (mm): flat across the beam
    along_beam: 10 m
    grazing: {angle: 5 deg, towards: [0, 1, 0]}
    aperture: {width: 40, height: 300} # xrt limPhysX +-20 mm (sagittal), limPhysY +-150 mm (along the beam)
    adjust:
      R: {range: [-13245, 6755], step: 2000}    # 25 000-45 000 mm

  - name: m2                           # horizontal focusing: deflects the beam towards -x (xrt's +x)
    type: toroidal
    R: 21035
    r: 100000000
    along_beam: 1015.426612            # 1 m along xrt's y at 10 degrees up: 1000 / cos(10 deg)
    # blop's orientation (xrt pitch 5 deg, yaw 10 deg, positionRoll 90 deg, rotationSequence RyRxRz): its
    # normal is horizontal, so the beam arriving 10 degrees up meets it at 4.92 degrees, not 5
    pose: {tilt_x: -180, tilt_y: -85, tilt_z: 100}
    aperture: {width: 40, height: 300}
    adjust:
      R: {range: [-6035, 13965], step: 2000}    # 15 000-35 000 mm

detector:
  name: screen
  pose: {x: -164.87347936545572, y: 343.73164815693235, z: 11935}   # blop's screen01, square to xrt's y
  width: 1.2                           # blop's histogram limits: x +-0.6 mm, z +-0.45 mm
  height: 0.9
  pixels: [400, 300]
