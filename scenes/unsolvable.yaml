# Start and goal in two rooms separated by an unbroken wall: no plan exists,
# whatever is displaced.
#
# The dividing wall (x 3.95..4.05) runs the full height of the room with no
# opening; the outer walls are closed too. With every movable object removed the
# free floor still splits into two regions, start in one and goal in the other.
# The movables (a chair against the wall, a trash box, a table) tempt a planner
# to try displacements; none can help.
#
# Expected: unsolvable under both strategies and every cost, at once (before any
# manipulation planning), with a reason saying that start and goal are not
# connected even with every movable object removed.
format: envmanip-scene/1
name: unsolvable
description: two rooms with no opening between them; no displacement can help
bounds: [[0.0, 0.0], [8.0, 4.0]]
robot:
  model: hrp2
  start: [1.0, 2.0, 0.0]
goal: [7.0, 2.0, 0.0]
fixed:
  - {name: wall_south, shape: box, size: [8.0, 0.1, 2.0], pose: [4.0, 0.05, 0.0]}
  - {name: wall_north, shape: box, size: [8.0, 0.1, 2.0], pose: [4.0, 3.95, 0.0]}
  - {name: wall_west, shape: box, size: [0.1, 3.8, 2.0], pose: [0.05, 2.0, 0.0]}
  - {name: wall_east, shape: box, size: [0.1, 3.8, 2.0], pose: [7.95, 2.0, 0.0]}
  - {name: wall_mid, shape: box, size: [0.1, 3.8, 2.0], pose: [4.0, 2.0, 0.0]}
  - {name: desk_west, shape: box, size: [1.6, 0.7, 0.72], pose: [1.5, 3.5, 0.0]}
movable:
  - {name: red_chair_1, type: chair, pose: [3.6, 2.0, 0.0]}
  - {name: trash_box_1, type: trash_box, pose: [2.5, 0.5, 0.0]}
  - {name: table_1, type: table, pose: [6.0, 3.4, 0.0]}
