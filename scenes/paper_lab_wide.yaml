# paper_lab (Okada et al., IROS 2004, Figs. 10-13) rebuilt for PAL's TALOS: the same rooms,
# passages and blocking objects, the floor plan stretched about 1.4 times so that TALOS's
# walking footprint (0.46 m along its heading by 1.12 m across, geometry/robots/talos.yaml)
# passes the openings side-on and turns in the rooms. The objects keep their sizes.
#
# Layout (x east, y north; 14 m x 11 m, walls 0.1 m thick):
#
#   y=11 +------------------------------------+-----------------------------------+
#        | bookshelf                          T blue_trash_box_7 in gap_T  green_6 |
#        |                  +--cap-----+      |           pillar                  |
#        |    lab bench     |          |      8 table_8 over the       table_9    |
#        | desk  chair_1    |  aisle   |      |  opening in V            desk     |
#        | trash_4   shelf  |          |      |             +---------------------+
#        |           row R  |          |      |             |                     |
#        |  START ->        A box_5    B red_chair_2 ->     3 red_chair_3   GOAL  |
#   y=0  +------------------------------------+-------------+---------------------+
#        x=0               x=5.8      x=7.65              x=10.65               x=14
#
# Every route ends through door_3 (1.2 m, x = 10.65, y 1.5..2.7) of the goal room, blocked
# by red_chair_3 (0.375 m free either side, less than TALOS's 0.46 m depth). From the west
# room to the hall in front of it there are three passages (walls otherwise closed):
#   P1 short, direct (~10.5 m): gap_A (0.8 m, y 1.7..2.5, in shelf row R) blocked by
#      brown_box_5, then the 1.6 m aisle between R and wall V, then door_B (1.2 m) in V
#      blocked by red_chair_2: two objects in series.
#   P2 long detour (~21 m): north across the west room, gap_T (0.8 m) in V near the north
#      wall, blocked by blue_trash_box_7, then south across the hall.
#   P3 through gap_A (brown_box_5), north up the aisle, then the 1.4 m opening in V at
#      y 6.4..7.8 covered by table_8 (heavy, workload 9), then the hall.
# So, as in paper_lab, the only ways are {brown_box_5, red_chair_2, red_chair_3} (workload
# 4 + 3 + 3 = 10, shortest walk), {blue_trash_box_7, red_chair_3} (2 + 3 = 5, about 10 m
# longer) and {brown_box_5, table_8, red_chair_3} (16): P3 is strictly worse than the optimum
# under both costs. red_chair_1, blue_trash_box_4, green_trash_box_6 and table_9 are clutter
# off every route.
#
# Expected (as paper_lab):
#   --cost distance: displaces {brown_box_5, red_chair_2, red_chair_3}, in that order.
#   --cost workload: displaces {blue_trash_box_7, red_chair_3}, in that order.
#   --cost objects : {blue_trash_box_7, red_chair_3} (2 displacements).
format: envmanip-scene/1
name: paper_lab_wide
description: >-
  paper_lab stretched for PAL's TALOS (talos from example-robot-data): minimum distance
  displaces brown_box_5, red_chair_2, red_chair_3; minimum workload displaces
  blue_trash_box_7, red_chair_3.
bounds: [[0.0, 0.0], [14.0, 11.0]]
robot:
  model: talos
  start: [2.1, 2.1, 0.0]
goal: [12.6, 2.1, 0.0]
goal_tolerance: [0.05, 0.10]
fixed:
  # outer walls
  - {name: wall_south, shape: box, size: [14.0, 0.1, 2.5], pose: [7.0, 0.05, 0.0]}
  - {name: wall_north, shape: box, size: [14.0, 0.1, 2.5], pose: [7.0, 10.95, 0.0]}
  - {name: wall_west, shape: box, size: [0.1, 10.8, 2.5], pose: [0.05, 5.5, 0.0]}
  - {name: wall_east, shape: box, size: [0.1, 10.8, 2.5], pose: [13.95, 5.5, 0.0]}
  # shelf row R (x 5.6..6.0) with gap_A at y 1.7..2.5, and the cap closing the aisle
  # (x 6.0..7.6) to the north
  - {name: shelf_row_south, shape: box, size: [0.4, 1.6, 1.8], pose: [5.8, 0.9, 0.0]}
  - {name: shelf_row_north, shape: box, size: [0.4, 5.9, 1.8], pose: [5.8, 5.45, 0.0]}
  - {name: aisle_cap, shape: box, size: [2.0, 0.1, 1.8], pose: [6.6, 8.45, 0.0]}
  # partition wall V (x 7.6..7.7): door_B y 1.5..2.7, opening y 6.4..7.8, gap_T y 9.8..10.6
  - {name: wall_v_1, shape: box, size: [0.1, 1.4, 2.5], pose: [7.65, 0.8, 0.0]}
  - {name: wall_v_2, shape: box, size: [0.1, 3.7, 2.5], pose: [7.65, 4.55, 0.0]}
  - {name: wall_v_3, shape: box, size: [0.1, 2.0, 2.5], pose: [7.65, 8.8, 0.0]}
  - {name: wall_v_4, shape: box, size: [0.1, 0.3, 2.5], pose: [7.65, 10.75, 0.0]}
  # goal room (x 10.7..13.9, y 0.1..4.2): north wall, west wall with door_3 at y 1.5..2.7
  - {name: goal_room_north, shape: box, size: [3.3, 0.1, 2.5], pose: [12.25, 4.25, 0.0]}
  - {name: goal_room_west_1, shape: box, size: [0.1, 1.4, 2.5], pose: [10.65, 0.8, 0.0]}
  - {name: goal_room_west_2, shape: box, size: [0.1, 1.6, 2.5], pose: [10.65, 3.5, 0.0]}
  # furniture
  - {name: desk_west, shape: box, size: [0.7, 1.6, 0.72], pose: [0.45, 5.3, 0.0]}
  - {name: lab_bench, shape: box, size: [1.2, 1.4, 0.9], pose: [3.6, 6.0, 0.0]}
  - {name: bookshelf_north, shape: box, size: [3.0, 0.4, 1.8], pose: [2.8, 10.7, 0.0]}
  - {name: desk_east, shape: box, size: [0.6, 2.8, 0.72], pose: [13.6, 7.0, 0.0]}
  - {name: workstation, shape: box, size: [1.7, 0.5, 0.72], pose: [13.0, 0.35, 0.0]}
  - {name: pillar, shape: cylinder, radius: 0.2, height: 2.5, pose: [10.4, 9.0, 0.0]}
movable:
  - {name: red_chair_1, type: chair, pose: [1.05, 5.3, 3.14159]}
  - {name: red_chair_2, type: chair, pose: [7.65, 2.1, 0.0]}
  - {name: red_chair_3, type: chair, pose: [10.65, 2.1, 0.0]}
  - {name: blue_trash_box_4, type: trash_box, pose: [0.35, 3.6, 0.0]}
  # brown_box_5 stands lengthwise in the mouth of gap_A (west side), its east end 0.1 m into
  # the gap: the robot's centre in the aisle is within the task graph's standing reach
  # (0.55 m) of it (TALOS is 0.46 m deep but 1.12 m wide), and from the west room the hands
  # take its long faces clear of the shelf row
  - {name: brown_box_5, type: box, pose: [5.5, 2.1, 0.0]}
  - {name: green_trash_box_6, type: trash_box, pose: [13.4, 10.5, 0.0]}
  - {name: blue_trash_box_7, type: trash_box, pose: [7.65, 10.2, 0.0]}
  - {name: table_8, type: table, pose: [8.05, 7.1, 1.5708]}
  - {name: table_9, type: table, pose: [11.8, 8.1, 1.5708]}
