# Non-monotone: a chair that is NOT in the way must be moved first, to make room
# for the table that is.
#
# Layout (x east, y north). The only way into the goal room is door_1 (0.9 m,
# wall x 5.0..5.1, y 2.05..2.95):
#
#   y=5 +--------------------------------------+-----------+
#       |            north part of the room    |           |
#   3.6 |            +=========+ entrance +====|           |
#       |            | cabinet | alcove [chair_1]          |
#   2.8 |            |  _high  |[===table_1===]door_1  goal|
#   2.2 |            +cabinet_low--+slot+------|   room    |
#   1.3 |  START     +-------------+    +------|           |
#       |           start room                 |           |
#   y=0 +--------------------------------------+-----------+
#
# Next to the wall there is a bay 1.24 m wide (x 3.76..5.0, y 2.18..3.5):
# table_1 (1.20 x 0.60) stands in it at right angles to the wall, its end 0.02 m
# from it, centred on door_1; 0.15 m of the doorway is left north of it and none
# south of it (cabinet_slot_east covers the doorway's lower 0.13 m; from the
# start side the doorway is y 2.18..2.95). North of the table is the alcove
# (y 2.8..3.5), closed by a wall with a 0.75 m entrance from the north part of
# the room; chair_1 stands in it, 0.10 m from the table, its backrest (where it
# is grasped) towards the entrance. South of the table a
# 0.8 m slot (x 3.98..4.78, y 1.3..2.18) leads from the start room: the robot
# stands there to push the table (hands on its long edge) north.
#
# Pushed north by 0.5..0.7 m the table frees 0.52..0.72 m of the doorway and
# rests in the alcove; it cannot go south (the slot is narrower than the table)
# nor turn while chair_1 is there. With chair_1 in place a push north can go
# 0.10 m (0.12 m of doorway): checked over every table pose reachable by any
# collision-free motion within its 1.0 m range (turning included), none frees
# the walk.
#
# chair_1 does not block the walk (with the table gone the walk goes up the slot
# and through the door, away from the chair) and removing it alone opens nothing,
# so no task-graph route contains it: the task graph's only route is {table_1},
# and that displacement has no free place. The robot reaches chair_1 from the
# north, standing in the entrance 0.35..0.55 m from it, and drags it out into the
# north part of the room (e.g. to (4.38, 4.2), clear of every walk); then it walks
# round to the slot and pushes table_1 north into the alcove (e.g. to
# (4.38, 3.1)).
#
# Expected: task-graph -> unsolvable (its only route, {table_1}, has no feasible
# displacement); backtrack -> solved, displaced [chair_1, table_1] in that order
# (walking about 15-16 m: 5.4 m to the chair, 6.7 m back round to the slot,
# 2.5 m on to the goal, plus the manoeuvres).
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
  # the column's west side and the alcove's north wall (entrance x 4.0..4.75)
  - {name: cabinet_low, shape: box, size: [1.38, 0.88, 1.0], pose: [3.29, 1.74, 0.0]}
  - {name: cabinet_high, shape: box, size: [1.16, 1.32, 1.0], pose: [3.18, 2.84, 0.0]}
  - {name: cabinet_slot_east, shape: box, size: [0.22, 0.88, 1.0], pose: [4.89, 1.74, 0.0]}
  - {name: alcove_wall_west, shape: box, size: [1.4, 0.1, 2.0], pose: [3.3, 3.55, 0.0]}
  - {name: alcove_wall_east, shape: box, size: [0.25, 0.1, 2.0], pose: [4.875, 3.55, 0.0]}
  # furniture
  - {name: shelf_west, shape: box, size: [0.5, 1.6, 1.8], pose: [0.35, 3.6, 0.0]}
  - {name: desk_goal, shape: box, size: [1.6, 0.6, 0.72], pose: [6.8, 4.55, 0.0]}
movable:
  - {name: table_1, type: table, pose: [4.38, 2.5, 0.0]}
  - {name: chair_1, type: chair, pose: [4.38, 3.125, -1.5708]}
