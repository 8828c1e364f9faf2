# A hard X-ray Kirkpatrick-Baez pair: two elliptic cylinders at 3 mrad, 30 m from a bending-magnet-like
# source, focusing it to about 5 x 2 um (2-sigma half-widths) 1.2 m behind the first mirror. A slit 2 m
# upstream defines the beam; both mirrors have pitch, height and bender (image distance q) DOFs, moved
# along and about their own axes (motion: local), as KB benches move them.
#
# Frame: the beam leaves the source along +z, y is up. The vertical mirror (m1) deflects up by 6 mrad,
# the horizontal one (m2) towards +x; the detector (a scintillator and microscope camera, 0.5 um pixels)
# sits square to the beam at the horizontal mirror's focus.
name: kb_synchrotron
description: Hard X-ray KB pair of elliptic cylinders at 3 mrad, 30 m source distance, 12 DOFs, um focus.
rays: 4096

source:
  type: synchrotron
  position: [0, 0, 0]
  direction: [0, 0, 1]
  size: [100 um, 20 um]             # RMS horizontal, vertical
  divergence: [20 urad, 10 urad]    # RMS horizontal, vertical

elements:
  - name: slit
    type: slit
    along_beam: 28 m
    square_to_beam: {up: [0, 1, 0]}
    aperture: {width: 0.7, height: 0.6}       # the gap (mm): x horizontal, y vertical
    adjust:
      x: [-0.5, 0.5]                          # centre (mm)
      y: [-0.3, 0.3]
      width: [-0.5, 0.5]                      # gaps (mm)
      height: [-0.4, 0.4]

  - name: m1                                  # vertical focusing mirror
    type: elliptic_cylinder
    p: 30 m                                   # source to the mirror's centre
    q: 1200 mm                                # mirror's centre to the focus
    theta: 3 mrad
    along_beam: 2 m
    grazing: {angle: 3 mrad, towards: [0, 1, 0]}
    aperture: {width: 20, height: 300}        # 20 mm wide, 300 mm long (local y runs along the beam)
    motion: local
    adjust:
      z: [-0.3, 0.3]                          # height, along the mirror's normal (mm)
      tilt_x: [-0.003, 0.003]                 # pitch about its sagittal axis (deg: +-52 urad)
      q: [-100, 100]                          # the bender (mm of image distance)

  - name: m2                                  # horizontal focusing mirror
    type: elliptic_cylinder
    p: 30400 mm
    q: 800 mm
    theta: 3 mrad
    along_beam: 400 mm
    grazing: {angle: 3 mrad, towards: [1, 0, 0]}
    aperture: {width: 20, height: 300}
    motion: local
    adjust:
      z: [-0.3, 0.3]
      tilt_x: [-0.003, 0.003]
      q: [-100, 100]

detector:
  name: camera
  along_beam: 800 mm
  square_to_beam: {up: [0, 1, 0]}
  facing: +z
  width: 0.4
  height: 0.4
  pixels: [800, 800]
