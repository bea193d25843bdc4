# A cylindrical trash box, lifted by its rim with both hands and placed.
# Object frame: origin at the centre of the base on the floor, z up.
format: envmanip-object/1
type: trash_box
description: trash box, cylinder r 0.17 m, 0.40 m high; lifted by the rim
shape: cylinder
radius: 0.17
height: 0.40
mass: 2.0
colour: "#1f77b4"
manipulation: lift
range: 1.5
grasps:
  # Hands on opposite sides of the rim, palms squeezing inwards; the box is round,
  # so the grasp repeats every 45 degrees about its axis.
  - name: rim
    symmetry: 8
    hands:
      right: {position: [0.0, -0.17, 0.38], approach: [0.0, 1.0, 0.0]}
      left: {position: [0.0, 0.17, 0.38], approach: [0.0, -1.0, 0.0]}
