# Non-monotone: a chair that is NOT in the way must be moved first, to make room
# for the table that is.
#
# Layout (x east, y north), the only way to the goal room is door_1 (0.9 m, wall
# x 5.0..5.1, y 2.05..2.95):
#
#   y=5 +------------------------------------+----------+
#       |                 shelf_north        |          |
#   3.5 |            +-----------------------|          |
#       |  start     |  alcove  [chair_1]    |  goal    |
#   2.8 |  room      +cabinet_mid+[table_1===]door_1  room |
#   2.2 |            +-----------+           |          |
#       |   START                  cab_se    |          |
#   y=0 +------------------------------------+----------+
#
# table_1 (1.20 x 0.60) stands at right angles to the wall with its end 0.02 m
# from it, centred on door_1: 0.15 m of the doorway is left on each side, too
# little. West of it cabinet_mid, north of it a 0.7 m deep alcove (y 2.8..3.5,
# open to the west) in which chair_1 stands; south of it the start room, with
# cab_se against the wall south of the door.
#
# The table is pushed across its long side (hands on a long edge). The only
# displacement that frees the door within its 1.0 m range is a push north into
# the alcove by 0.35..0.70 m (the robot standing south of it), or a push south
# from the alcove side. chair_1 is in the way of both: it fills the alcove above
# the table (a push north can go at most 0.125 m) and stands where the robot
# would push from the north. Every table pose within range that is clear of the
# chair leaves start and goal disconnected.
#
# chair_1 does not block the walk (with the table gone the walk passes south of
# it) and removing it alone opens nothing: no task-graph route contains it. The
# task graph's only route is {table_1}, whose displacement has no placement, so
# task-graph reports unsolvable. A backtracking planner moves chair_1 out of the
# alcove first (for example 1.0-1.5 m west, into the start room or the alcove's
# open west end), then pushes table_1 north into the alcove.
#
# Expected: task-graph -> unsolvable ("no route" whose displacements are
# feasible); backtrack -> solved, displaced [chair_1, table_1] in that order.
format: envmanip-scene/1
name: non_monotone
description: >-
  the table blocking the only door can only be pushed into an alcove occupied by a
  chair that is not itself in the way: the chair must be moved first
bounds: [[0.0, 0.0], [8.0, 5.0]]
robot:
  model: hrp2
  start: [1.0, 1.0, 0.0]
goal: [6.8, 2.5, 0.0]
fixed:
  - {name: wall_south, shape: box, size: [8.0, 0.1, 2.0], pose: [4.0, 0.05, 0.0]}
  - {name: wall_north, shape: box, size: [8.0, 0.1, 2.0], pose: [4.0, 4.95, 0.0]}
  - {name: wall_west, shape: box, size: [0.1, 4.8, 2.0], pose: [0.05, 2.5, 0.0]}
  - {name: wall_east, shape: box, size: [0.1, 4.8, 2.0], pose: [7.95, 2.5, 0.0]}
  # dividing wall with door_1 at y 2.05..2.95
  - {name: wall_mid_south, shape: box, size: [0.1, 1.95, 2.0], pose: [5.05, 1.075, 0.0]}
  - {name: wall_mid_north, shape: box, size: [0.1, 1.95, 2.0], pose: [5.05, 3.925, 0.0]}
  # furniture around the door on the start side
  - {name: cabinet_mid, shape: box, size: [1.16, 1.8, 1.0], pose: [3.18, 1.9, 0.0]}
  - {name: shelf_north, shape: box, size: [2.4, 0.6, 1.8], pose: [3.8, 3.8, 0.0]}
  # goal room furniture
  - {name: desk_goal, shape: box, size: [1.6, 0.6, 0.72], pose: [6.8, 4.55, 0.0]}
movable:
  - {name: table_1, type: table, pose: [4.38, 2.5, 0.0]}
  - {name: chair_1, type: chair, pose: [4.2, 3.15, 0.0]}
