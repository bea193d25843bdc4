# One heavy object on the short way, two light ones on the long way: the cost
# criterion decides.
#
# Layout (x east, y north), west room (start) and east room (goal) split by a
# wall at x 3.95..4.05 with two openings:
#
#   y=6 +-------------------------+-------------------+
#       |  north part      [door_b: chair_2]           |
#   3.5 |====[door_p: chair_1]====|                    |
#       |                         |                    |
#       |  START  ------->  [opening_a: table_1]  GOAL |
#   y=0 +-------------------------+-------------------+
#
# Route A (short, about 6 m): opening_a (1.3 m, y 1.35..2.65), covered by
# table_1 standing across it (0.05 m left at each end). Workload 15 x 0.6 = 9.
# Its range is raised to 1.5 m in this scene so that a place off the straight
# walk is easy to find (e.g. about 1 m along the wall, (3.65, 1.1) or (4.35, 2.9),
# or pushed east into the east room and aside).
# Route B (long, about 9 m): door_p (0.9 m) in the partition north of the start,
# blocked by chair_1 (backrest towards the start), then door_b (0.9 m, y 4.6..5.5) in the dividing wall,
# blocked by chair_2. Workload 3 + 3 = 6. No other opening.
#
# Expected:
#   --cost distance: displaces {table_1}.
#   --cost workload: displaces {chair_1, chair_2} (6 < 9), in that order.
#   --cost objects : displaces {table_1} (1 displacement < 2).
format: envmanip-scene/1
name: two_routes
description: >-
  a short way blocked by a heavy table and a long way blocked by two light chairs
  in series; distance and objects pick the table, workload picks the chairs
bounds: [[0.0, 0.0], [8.0, 6.0]]
robot:
  model: hrp2
  start: [1.0, 2.0, 0.0]
goal: [7.0, 2.0, 0.0]
fixed:
  - {name: wall_south, shape: box, size: [8.0, 0.1, 2.0], pose: [4.0, 0.05, 0.0]}
  - {name: wall_north, shape: box, size: [8.0, 0.1, 2.0], pose: [4.0, 5.95, 0.0]}
  - {name: wall_west, shape: box, size: [0.1, 5.8, 2.0], pose: [0.05, 3.0, 0.0]}
  - {name: wall_east, shape: box, size: [0.1, 5.8, 2.0], pose: [7.95, 3.0, 0.0]}
  # dividing wall: opening_a at y 1.35..2.65, door_b at y 4.6..5.5
  - {name: wall_mid_1, shape: box, size: [0.1, 1.25, 2.0], pose: [4.0, 0.725, 0.0]}
  - {name: wall_mid_2, shape: box, size: [0.1, 1.95, 2.0], pose: [4.0, 3.625, 0.0]}
  - {name: wall_mid_3, shape: box, size: [0.1, 0.4, 2.0], pose: [4.0, 5.7, 0.0]}
  # partition of the west room at y 3.45..3.55 with door_p at x 1.0..1.9
  - {name: partition_w, shape: box, size: [0.9, 0.1, 2.0], pose: [0.55, 3.5, 0.0]}
  - {name: partition_e, shape: box, size: [2.0, 0.1, 2.0], pose: [2.9, 3.5, 0.0]}
  # furniture
  - {name: desk_north, shape: box, size: [1.6, 0.6, 0.72], pose: [2.2, 5.6, 0.0]}
  - {name: shelf_east, shape: box, size: [0.4, 1.6, 1.8], pose: [7.7, 4.6, 0.0]}
movable:
  - {name: table_1, type: table, pose: [4.0, 2.0, 1.5708], range: 1.5}
  - {name: chair_1, type: chair, pose: [1.45, 3.5, 1.5708]}
  - {name: chair_2, type: chair, pose: [4.0, 5.05, 0.0]}
