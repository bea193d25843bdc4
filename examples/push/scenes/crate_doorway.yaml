# A crate stands in the only doorway between the start room and the goal room.
#
#   y=4 +-----------------+------------------+
#       |                 |                  |
#   2.5 |  START  ->  [crate] door    GOAL   |
#       |                 |                  |
#   y=0 +-----------------+------------------+
#      x=0              x=3.0               x=7
#
# The door (y 2.0..3.0) is 1.0 m wide; the crate (0.70 x 0.70, 30 kg) fills it. Its
# handles are out of reach (geometry/objects/crate.yaml), so no grasp works: the robot
# stands behind it and pushes it east into the goal room, out of its way, then walks
# round it to the goal. Expected (backtrack, push domain): solved with one push step.
format: envmanip-scene/1
name: crate_doorway
description: a crate that can only be pushed blocks the only door
bounds: [[0.0, 0.0], [7.0, 4.0]]
robot:
  model: hrp2
  start: [1.0, 2.5, 0.0]
goal: [6.0, 1.0]
fixed:
  - {name: wall_south, shape: box, size: [7.0, 0.1, 2.0], pose: [3.5, 0.05, 0.0]}
  - {name: wall_north, shape: box, size: [7.0, 0.1, 2.0], pose: [3.5, 3.95, 0.0]}
  - {name: wall_west, shape: box, size: [0.1, 3.8, 2.0], pose: [0.05, 2.0, 0.0]}
  - {name: wall_east, shape: box, size: [0.1, 3.8, 2.0], pose: [6.95, 2.0, 0.0]}
  - {name: wall_mid_south, shape: box, size: [0.1, 1.9, 2.0], pose: [3.0, 1.05, 0.0]}
  - {name: wall_mid_north, shape: box, size: [0.1, 0.9, 2.0], pose: [3.0, 3.45, 0.0]}
movable:
  - {name: crate_1, type: crate, pose: [3.0, 2.5, 0.0]}
