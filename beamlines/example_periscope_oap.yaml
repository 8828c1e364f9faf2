# A worked example that is neither of the paper's beamlines: the everyday laser-lab task of steering a
# beam with two mirrors onto the focus of an off-axis parabola, where a camera watches the spot.
#
#   HeNe (along +z) -> m1 (45 deg, up to +y) -> m2 (45 deg, back to +z, 150 mm higher)
#   -> oap (f = 100 mm, used 30 mm off axis, focuses back and down) -> camera at the focus
#
# Units: lengths mm, angles degrees. Only the two steering mirrors' tilts are adjustable, as on a
# real periscope's kinematic mounts (4 DOFs); walking the beam with them moves the spot on the camera
# by about 2 * f * tilt, and its angle of incidence on the parabola changes the focus' coma.
name: example_periscope_oap
description: Two-mirror periscope steering a HeNe beam onto an off-axis parabola's focus.
rays: 1024

source:
  type: gaussian
  position: [0, 0, 0]
  direction: [0, 0, 1]
  waist: 1.0              # 1/e^2 radius, mm
  divergence: 0.01154     # 1/e^2 half-angle, degrees (0.2 mrad, HeNe with w0 = 1 mm)

elements:
  - name: m1
    type: plane
    pose: {z: 200, tilt_x: 45}
    facing: -z                  # the beam arrives travelling +z, from the -z side of the local frame
    aperture: {diameter: 25.4}
    adjust:
      tilt_x: {range: [-0.5, 0.5], step: 0.1}
      tilt_y: {range: [-0.5, 0.5], step: 0.1}

  - name: m2
    type: plane
    pose: {y: 150, z: 200, tilt_x: 45}
    aperture: {diameter: 25.4}
    adjust:
      tilt_x: {range: [-0.5, 0.5], step: 0.1}
      tilt_y: {range: [-0.5, 0.5], step: 0.1}

  - name: oap
    type: collimating
    focal_length: 100.0          # parent focal length; pose = parent vertex, focus 100 mm in front of it
    pose: {y: 120, z: 400}
    facing: -z
    aperture: {diameter: 25.4, center: [0, 30]}   # 30 mm off axis: the incoming beam's height
    fixed: true

detector:
  name: camera
  pose: {y: 120, z: 300, tilt_x: 162.938}   # at the focus, facing the parabola
  width: 6.4
  height: 4.8
  pixels: [1280, 960]                        # 5 um pixels
  facing: -z                                 # the sensitive side: the light arrives travelling along local +z
