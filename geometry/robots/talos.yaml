# The second built-in robot: PAL Robotics' TALOS (Stasse et al., Humanoids 2017), 1.75 m,
# 90.3 kg in this model, 32 joints (legs 6+6, torso 2, head 2, arms 7+7, grippers 1+1).
# The URDF, meshes and SRDF are example-robot-data's (talos_data, Apache-2.0, from
# pal-robotics/talos_robot), installed by the extra `envmanip-tamp[robots]`; the planner uses
# a planning copy of talos_reduced.urdf (envmanip_tamp/world/robot_packages.py): its collision
# meshes as their bounding boxes, the boxes of fixed links (wrist sensors, fingers) on the link
# that moves them, the joints in pinocchio's order, the visual meshes (STL) as they are.
# Frames: x forward, y left, z up. SI units (m, rad).
# The figures below are measured on the model with pinocchio; tests/test_talos.py recomputes them.
format: envmanip-robot/1
name: talos
description: PAL TALOS (example-robot-data talos_reduced), legs 6+6, torso 2, head 2, arms 7+7, grippers 1+1
urdf: package://example-robot-data/robots/talos_data/robots/talos_reduced.urdf
root_link: base_link
# base_link origin above the floor in the nominal posture, soles on the floor: 1.01927 m, the
# root height of the SRDF's half_sitting state.
base_height: 1.01927
# Walking footprint, centred on the base pose: the floor projection of every collision box in
# the nominal posture spans x -0.214..0.225 m (torso back, knees) and y -0.55..0.55 m (the
# grippers, arms slightly spread): 0.46 m along the heading by 1.12 m across.
footprint: [0.46, 1.12]
feet:
  # Sole centre in the ankle-roll link frame: 0.107 m below the ankle (the URDF's *_sole_link),
  # 5 mm behind it; the plate is the sole box of talos_reduced_box.urdf (0.21 x 0.13 m).
  right: {link: leg_right_6_link, sole: [-0.005, 0.0, -0.107], size: [0.21, 0.13]}
  left: {link: leg_left_6_link, sole: [-0.005, 0.0, -0.107], size: [0.21, 0.13]}
hands:
  # Grasp centre between the fingertips, 0.12 m along -z (the fingers' direction) from the
  # gripper's base link. The gripper pinches along its y axis (two fingertips at +y, one at
  # -y): that is the approach axis. In the nominal posture -y points inwards on both sides
  # (the right arm's frames are turned half a turn about z), so a hand pointing down closes
  # across a rim or an edge the way the object files' grasps approach it.
  right: {link: gripper_right_base_link, tool: [0.0, 0.0, -0.12], gripper_joint: gripper_right_joint, approach: [0.0, -1.0, 0.0]}
  left: {link: gripper_left_base_link, tool: [0.0, 0.0, -0.12], gripper_joint: gripper_left_joint, approach: [0.0, -1.0, 0.0]}
# The SRDF's half_sitting state (srdf/talos.srdf), except torso_2_joint (0.006761) and the ankle
# rolls leg_*_6_joint (-0.001708), set to 0 so that the soles are flat and level and the
# posture is left-right symmetric. Joints left out (head, wrists 5-6, grippers) are 0 there too.
nominal_posture:
  torso_1_joint: 0.0
  torso_2_joint: 0.0
  arm_left_1_joint: 0.25847
  arm_left_2_joint: 0.173046
  arm_left_3_joint: -0.0002
  arm_left_4_joint: -0.525366
  arm_left_7_joint: 0.1
  arm_right_1_joint: -0.25847
  arm_right_2_joint: -0.173046
  arm_right_3_joint: 0.0002
  arm_right_4_joint: -0.525366
  arm_right_7_joint: 0.1
  leg_left_1_joint: 0.0
  leg_left_2_joint: 0.0
  leg_left_3_joint: -0.411354
  leg_left_4_joint: 0.859395
  leg_left_5_joint: -0.448041
  leg_left_6_joint: 0.0
  leg_right_1_joint: 0.0
  leg_right_2_joint: 0.0
  leg_right_3_joint: -0.411354
  leg_right_4_joint: 0.859395
  leg_right_5_joint: -0.448041
  leg_right_6_joint: 0.0
# Walking: read by envmanip_tamp/world/walking_params.py; SI units (m, rad, s).
walking:
  # ZMP support rectangle of a sole: the 0.21 x 0.13 m plate less 5 mm on every side.
  sole: [0.20, 0.12]
  # Sole centres of a stance in the base frame, from the model in the nominal posture: the
  # hips put the ankles 0.085 m either side of the base, 8.85 mm behind it, and the sole centre
  # is 5 mm behind the ankle.
  foot_separation: 0.17
  sole_forward: -0.01385
  # Swing foot relative to the support foot: HRP-2's bounds (hrp2.yaml) kept for a robot whose
  # legs are longer (thigh and shin 0.38 m and 0.325 m against HRP-2's 0.30 m), which makes them
  # conservative; inward 0.02 m leaves 2 cm between the 0.13 m plates at the 0.17 m separation.
  # Turns towards the body (turn_in) stay at HRP-2's 0.1 rad, its limit against knee and shin
  # collisions in the whole-body walking motion.
  step_limits: {forward: 0.22, backward: 0.10, outward: 0.12, inward: 0.02, turn_out: 0.7, turn_in: 0.1}
  # Step timing: HRP-2's 0.7 s single and 0.1 s double support (Kajita et al., ICRA 2003).
  single_support: 0.7
  double_support: 0.1
  # Sole clearance at mid-swing on flat floors.
  swing_height: 0.05
  # CoM height of the walking posture: pinocchio's centerOfMass of the planning URDF at
  # nominal_posture, base at base_height, is 0.87665 m.
  com_height: 0.8767
  # The legs' room to step (the footprint plans use with walking patterns): the bounding boxes
  # of the leg links reach 0.225 m ahead of the base standing in the nominal posture and up to
  # 0.256 m stepping sideways, back or turning in place, behind it at most 0.175 m and 0.37 m
  # to a side (tests/walking/test_walking_parameters.py recomputes them); the 0.46 m footprint
  # ends 0.23 m ahead. A released chair touched a shin in the first steps away from it. Across,
  # the footprint's 1.12 m is kept although the spread arms sway 0.06-0.07 m past it walking
  # (links up to 0.63 m to a side): 1.28 m leaves TALOS no plan with walking patterns in
  # paper_lab_wide within half the time limit; the walking motions check the arms, and a walk
  # that touches with them leaves the plan on its base paths.
  stepping_footprint: [0.52, 1.12]
