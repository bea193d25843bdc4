# A table, pushed by the near edge of a long side.
# Object frame: +x along the long side, origin at the footprint centre on the floor.
format: envmanip-object/1
type: table
description: table, 1.20 x 0.60 m top at 0.72 m; pushed by the edge of a long side
shape: box
size: [1.20, 0.60, 0.72]
mass: 15.0
colour: "#4e9a3a"
manipulation: push
range: 1.0
parts:
  - {name: top, shape: box, size: [1.20, 0.60, 0.04], position: [0.0, 0.0, 0.70]}
  - {name: leg_1, shape: box, size: [0.05, 0.05, 0.68], position: [0.56, 0.26, 0.34]}
  - {name: leg_2, shape: box, size: [0.05, 0.05, 0.68], position: [-0.56, 0.26, 0.34]}
  - {name: leg_3, shape: box, size: [0.05, 0.05, 0.68], position: [0.56, -0.26, 0.34]}
  - {name: leg_4, shape: box, size: [0.05, 0.05, 0.68], position: [-0.56, -0.26, 0.34]}
grasps:
  # Robot at the -y long side, hands on the edge, palms pushing towards +y; the
  # table is symmetric, so the same grasp exists on the +y side.
  - name: long_edge
    symmetry: 2
    hands:
      right: {position: [0.25, -0.30, 0.72], approach: [0.0, 1.0, 0.0]}
      left: {position: [-0.25, -0.30, 0.72], approach: [0.0, 1.0, 0.0]}
