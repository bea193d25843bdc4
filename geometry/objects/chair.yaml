# An office chair, pushed or dragged by its backrest (paper Fig. 3).
# Object frame: origin at the footprint centre on the floor, +x from the backrest
# towards the front of the seat, z up.
format: envmanip-object/1
type: chair
description: chair, 0.45 m square seat at 0.45 m, backrest to 0.90 m; pushed by the backrest
shape: box
size: [0.45, 0.45, 0.90]
mass: 5.0
colour: "#d62728"
manipulation: push
range: 1.5
parts:
  - {name: seat, shape: box, size: [0.45, 0.45, 0.05], position: [0.0, 0.0, 0.425]}
  - {name: backrest, shape: box, size: [0.05, 0.45, 0.45], position: [-0.20, 0.0, 0.675]}
  - {name: leg_fr, shape: box, size: [0.04, 0.04, 0.40], position: [0.19, -0.19, 0.20]}
  - {name: leg_fl, shape: box, size: [0.04, 0.04, 0.40], position: [0.19, 0.19, 0.20]}
  - {name: leg_br, shape: box, size: [0.04, 0.04, 0.40], position: [-0.19, -0.19, 0.20]}
  - {name: leg_bl, shape: box, size: [0.04, 0.04, 0.40], position: [-0.19, 0.19, 0.20]}
grasps:
  # Both hands on top of the backrest, palms facing forward (+x), robot behind it.
  - name: backrest
    hands:
      right: {position: [-0.22, -0.15, 0.88], approach: [1.0, 0.0, 0.0]}
      left: {position: [-0.22, 0.15, 0.88], approach: [1.0, 0.0, 0.0]}
