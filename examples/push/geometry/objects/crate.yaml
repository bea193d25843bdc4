# A heavy crate, 0.70 x 0.70 x 0.50 m, pushed along the floor. Its only handles are
# recessed at floor level under its middle, out of the hands' reach: it cannot be
# grasped, only pushed (the push domain, examples/push/domains/push.pddl).
format: envmanip-object/1
type: crate
description: heavy crate, 0.70 x 0.70 x 0.50 m; pushed, never lifted
shape: box
size: [0.70, 0.70, 0.50]
mass: 30.0
colour: "#8c6d31"
manipulation: push
range: 2.5
grasps:
  - name: floor_recess
    hands:
      right: {position: [0.0, -0.05, 0.02], approach: [0.0, 1.0, 0.0]}
      left: {position: [0.0, 0.05, 0.02], approach: [0.0, -1.0, 0.0]}
