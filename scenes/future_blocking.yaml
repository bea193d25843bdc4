# The walk doubles back: the nearest free spot for the displaced chair lies on a
# LATER part of the walk.
#
# Layout (x east, y north):
#
#   y=6 +--------------------------------+--+
#       |  north room                    |  |
#       |  GOAL <--------------------  [door_2] (x 4.0..4.1, y 2.6..3.5)
#   2.4 +=====wall_h=============+-------+ C|  C: passage x 4.1..4.85, y 1.2..3.5
#       |  south room   | K corridor     |  |     (0.75 m wide, closed both ends)
#       |  START ------>|  -->     [door_1] (y 1.2..2.1), red_chair_1 in it
#       |               |___[alcove]_____|  |
#   y=0 +--------------------------------+--+
#
# The robot walks east along corridor K (0.9 m wide) to door_1, which red_chair_1
# blocks (0.225 m left each side), goes north along the 0.75 m passage C (it
# sidesteps: 0.62 m across its heading fits), and comes back west through door_2
# into the north room. Any chair pose inside C leaves at most 0.30 m: C blocked.
#
# The trap: the chair must leave door_1. The closest pose to where it stands that
# is clear of the walk so far (the approach along K, 0.62 m wide) and of the
# doorway it vacates is inside passage C, just north of door_1 (about 0.8 m
# away): it blocks the later walk C -> door_2. K itself has no room beside the
# walk. A planner keeping only the current corridor free puts it there and then
# has no way on (or must displace it again). The right place is off every later
# corridor: the alcove south of K (x 2.75..3.45, y 0.45..1.2; chair at about
# (3.1, 0.85), 1.2 m from where it stood), the only such place within the
# chair's 1.5 m range (it is dragged back west along K and into the alcove).
#
# Expected: solvable under every cost; red_chair_1 displaced exactly once, to a
# pose intersecting no later walking path (in particular not inside passage C).
format: envmanip-scene/1
name: future_blocking
description: >-
  door_1 and door_2 side by side on a 0.75 m passage the walk doubles back through;
  the nearest free spot for the chair blocks the later walk
bounds: [[0.0, 0.0], [5.0, 6.0]]
robot:
  model: hrp2
  start: [1.0, 1.0, 0.0]
goal: [1.0, 4.5, 3.14159]
fixed:
  - {name: wall_south, shape: box, size: [5.0, 0.1, 2.0], pose: [2.5, 0.05, 0.0]}
  - {name: wall_north, shape: box, size: [5.0, 0.1, 2.0], pose: [2.5, 5.95, 0.0]}
  - {name: wall_west, shape: box, size: [0.1, 5.8, 2.0], pose: [0.05, 3.0, 0.0]}
  - {name: wall_east, shape: box, size: [0.15, 5.8, 2.0], pose: [4.925, 3.0, 0.0]}
  # wall V (x 4.0..4.1): door_1 at y 1.2..2.1, door_2 at y 2.6..3.5
  - {name: wall_v_south, shape: box, size: [0.1, 1.1, 2.0], pose: [4.05, 0.65, 0.0]}
  - {name: wall_v_pier, shape: box, size: [0.1, 0.5, 2.0], pose: [4.05, 2.35, 0.0]}
  - {name: wall_v_north, shape: box, size: [0.1, 2.4, 2.0], pose: [4.05, 4.7, 0.0]}
  # passage C (x 4.1..4.85, y 1.2..3.5) closed at both ends
  - {name: store_south, shape: box, size: [0.75, 1.1, 2.0], pose: [4.475, 0.65, 0.0]}
  - {name: store_north, shape: box, size: [0.75, 2.4, 2.0], pose: [4.475, 4.7, 0.0]}
  # wall between the south and north rooms
  - {name: wall_h, shape: box, size: [3.9, 0.1, 2.0], pose: [2.05, 2.35, 0.0]}
  # corridor K (x 2.6..4.0, y 1.2..2.1) with the alcove in its south side
  - {name: cabinet_k_north, shape: box, size: [1.4, 0.2, 1.2], pose: [3.3, 2.2, 0.0]}
  - {name: cabinet_k_south_w, shape: box, size: [0.15, 1.1, 1.2], pose: [2.675, 0.65, 0.0]}
  - {name: cabinet_k_south_m, shape: box, size: [0.7, 0.35, 1.2], pose: [3.1, 0.275, 0.0]}
  - {name: cabinet_k_south_e, shape: box, size: [0.55, 1.1, 1.2], pose: [3.725, 0.65, 0.0]}
  # furniture in the rooms
  - {name: desk_south, shape: box, size: [1.2, 0.6, 0.72], pose: [1.2, 2.0, 0.0]}
  - {name: desk_north, shape: box, size: [1.6, 0.7, 0.72], pose: [2.4, 5.55, 0.0]}
movable:
  - {name: red_chair_1, type: chair, pose: [4.05, 1.65, 0.0]}
  - {name: trash_box_1, type: trash_box, pose: [0.35, 5.6, 0.0]}
