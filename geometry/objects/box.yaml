# A cardboard box, lifted with both hands on opposite faces and placed.
format: envmanip-object/1
type: box
description: box, 0.40 x 0.30 m, 0.30 m high; lifted by two opposite faces
shape: box
size: [0.40, 0.30, 0.30]
mass: 4.0
colour: "#8c564b"
manipulation: lift
range: 1.5
grasps:
  # Robot facing a short face (standing on the -x side): hands on the long faces.
  - name: long_faces
    symmetry: 2
    hands:
      right: {position: [0.0, -0.15, 0.20], approach: [0.0, 1.0, 0.0]}
      left: {position: [0.0, 0.15, 0.20], approach: [0.0, -1.0, 0.0]}
  # Robot facing a long face (standing on the -y side): hands on the short faces.
  - name: short_faces
    symmetry: 2
    hands:
      right: {position: [0.20, 0.0, 0.20], approach: [-1.0, 0.0, 0.0]}
      left: {position: [-0.20, 0.0, 0.20], approach: [1.0, 0.0, 0.0]}
