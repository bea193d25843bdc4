# Two rooms joined by a single doorway that a chair stands in.
#
# West room x 0.1..3.95 (start), east room x 4.05..7.9 (goal); the only opening in
# the dividing wall is door_1, 0.90 m wide (y 1.55..2.45). red_chair_1 stands in
# the middle of it, leaving 0.225 m on each side: blocked (the robot needs more
# than 0.36 m, sidestepping). Nothing else stands between start and goal.
#
# Expected: solvable; every cost displaces exactly {red_chair_1} (workload 3.0),
# e.g. dragged back into the west room or pushed into the east room beside the
# door, off the walking corridor. Walking distance about 6 m plus the manoeuvre.
format: envmanip-scene/1
name: doorway_chair
description: two rooms joined by one 0.9 m doorway blocked by a chair
bounds: [[0.0, 0.0], [8.0, 4.0]]
robot:
  model: hrp2
  start: [1.0, 2.0, 0.0]
goal: [7.0, 2.0, 0.0]
fixed:
  # outer walls, 0.1 m thick, inside the bounds
  - {name: wall_south, shape: box, size: [8.0, 0.1, 2.0], pose: [4.0, 0.05, 0.0]}
  - {name: wall_north, shape: box, size: [8.0, 0.1, 2.0], pose: [4.0, 3.95, 0.0]}
  - {name: wall_west, shape: box, size: [0.1, 3.8, 2.0], pose: [0.05, 2.0, 0.0]}
  - {name: wall_east, shape: box, size: [0.1, 3.8, 2.0], pose: [7.95, 2.0, 0.0]}
  # dividing wall at x = 4.0 with door_1 at y 1.55..2.45
  - {name: wall_mid_south, shape: box, size: [0.1, 1.45, 2.0], pose: [4.0, 0.825, 0.0]}
  - {name: wall_mid_north, shape: box, size: [0.1, 1.45, 2.0], pose: [4.0, 3.175, 0.0]}
  # furniture, away from the walk
  - {name: desk_west, shape: box, size: [1.6, 0.7, 0.72], pose: [1.5, 3.5, 0.0]}
  - {name: shelf_east, shape: box, size: [0.4, 1.6, 1.8], pose: [7.65, 0.95, 0.0]}
movable:
  - {name: red_chair_1, type: chair, pose: [4.0, 2.0, 0.0]}
