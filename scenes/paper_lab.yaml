# Reconstruction of the laboratory experiment of Okada et al. (IROS 2004), section
# VIII, Figs. 10-13: HRP-2 walks from the west lab room to a workstation in the
# south-east room, with chairs, trash boxes, a box and tables in the way.
#
# Layout (x east, y north; 10 m x 8 m, walls 0.1 m thick):
#
#   y=8 +------------------------------+-----------------------------------+
#       | bookshelf                    T blue_trash_box_7 in gap_T  green_6 |
#       |                  +--cap---+  |           pillar                  |
#       |    lab bench     |        |  8 table_8 over the       table_9    |
#       | desk  chair_1    | aisle  |  |  opening in V            desk     |
#       | trash_4   shelf  |        |  |             +---------------------+
#       |           row R  |        |  |             |                     |
#       |  START ->        A box_5  B red_chair_2 -> 3 red_chair_3   GOAL  |
#   y=0 +------------------------------+-------------+---------------------+
#       x=0               x=4.2     x=5.45          x=7.55                x=10
#
# Every route ends through door_3 (0.9 m, x = 7.55, y 1.05..1.95) of the goal
# room, blocked by red_chair_3. To reach the hall in front of it from the west
# room there are exactly three passages (walls otherwise closed):
#   P1 short, direct (~7.5 m): gap_A (0.6 m, between the two parts of shelf row
#      R) blocked by brown_box_5, then the aisle between R and wall V, then
#      door_B (0.9 m) in V blocked by red_chair_2: two objects in series.
#   P2 long detour (~16 m): north across the west room, gap_T (0.6 m) in V near
#      the north wall, blocked by blue_trash_box_7, then south across the hall.
#   P3 through gap_A (brown_box_5), north up the aisle, then the 1.0 m opening in
#      V at y 4.6..5.6 covered by table_8 (heavy, workload 9), then the hall.
# So the only ways are {brown_box_5, red_chair_2, red_chair_3} (workload
# 4 + 3 + 3 = 10, shortest walk), {blue_trash_box_7, red_chair_3} (2 + 3 = 5,
# about 8 m longer walk) and {brown_box_5, table_8, red_chair_3} (16, ~12.3 m):
# P3 is strictly worse than the optimum under both costs.
# red_chair_1, blue_trash_box_4, green_trash_box_6 and table_9 are clutter off
# every route.
#
# Expected (paper Figs. 12 and 13):
#   --cost distance: displaces {brown_box_5, red_chair_2, red_chair_3}, in that order.
#   --cost workload: displaces {blue_trash_box_7, red_chair_3}, in that order.
#   --cost objects : {blue_trash_box_7, red_chair_3} (2 displacements).
# Each displaced object has hundreds of free poses within its range, clear of the
# route's corridor (0.62 m wide) and of everything else, the nearest 0.5-0.6 m
# away: brown_box_5 beside gap_A (west room or aisle), red_chair_2 beside door_B,
# red_chair_3 beside door_3 (hall or goal room), blue_trash_box_7 beside gap_T.
format: envmanip-scene/1
name: paper_lab
description: >-
  Laboratory of Okada et al. (IROS 2004), Figs. 10-13: minimum distance displaces
  brown_box_5, red_chair_2, red_chair_3; minimum workload displaces
  blue_trash_box_7, red_chair_3.
bounds: [[0.0, 0.0], [10.0, 8.0]]
robot:
  model: hrp2
  start: [1.5, 1.5, 0.0]
goal: [9.0, 1.5, 0.0]
goal_tolerance: [0.05, 0.10]
fixed:
  # outer walls
  - {name: wall_south, shape: box, size: [10.0, 0.1, 2.5], pose: [5.0, 0.05, 0.0]}
  - {name: wall_north, shape: box, size: [10.0, 0.1, 2.5], pose: [5.0, 7.95, 0.0]}
  - {name: wall_west, shape: box, size: [0.1, 7.8, 2.5], pose: [0.05, 4.0, 0.0]}
  - {name: wall_east, shape: box, size: [0.1, 7.8, 2.5], pose: [9.95, 4.0, 0.0]}
  # shelf row R (x 4.0..4.4) with gap_A at y 1.2..1.8, and the cap closing the
  # aisle (x 4.4..5.4) to the north
  - {name: shelf_row_south, shape: box, size: [0.4, 1.1, 1.8], pose: [4.2, 0.65, 0.0]}
  - {name: shelf_row_north, shape: box, size: [0.4, 4.2, 1.8], pose: [4.2, 3.9, 0.0]}
  - {name: aisle_cap, shape: box, size: [1.4, 0.1, 1.8], pose: [4.7, 6.05, 0.0]}
  # partition wall V (x 5.4..5.5): door_B y 1.05..1.95, opening y 4.6..5.6,
  # gap_T y 7.0..7.6
  - {name: wall_v_1, shape: box, size: [0.1, 0.95, 2.5], pose: [5.45, 0.575, 0.0]}
  - {name: wall_v_2, shape: box, size: [0.1, 2.65, 2.5], pose: [5.45, 3.275, 0.0]}
  - {name: wall_v_3, shape: box, size: [0.1, 1.4, 2.5], pose: [5.45, 6.3, 0.0]}
  - {name: wall_v_4, shape: box, size: [0.1, 0.3, 2.5], pose: [5.45, 7.75, 0.0]}
  # goal room (x 7.6..9.9, y 0.1..3.0): north wall, west wall with door_3 at
  # y 1.05..1.95
  - {name: goal_room_north, shape: box, size: [2.4, 0.1, 2.5], pose: [8.7, 3.05, 0.0]}
  - {name: goal_room_west_1, shape: box, size: [0.1, 0.95, 2.5], pose: [7.55, 0.575, 0.0]}
  - {name: goal_room_west_2, shape: box, size: [0.1, 1.05, 2.5], pose: [7.55, 2.475, 0.0]}
  # furniture
  - {name: desk_west, shape: box, size: [0.7, 1.6, 0.72], pose: [0.45, 3.8, 0.0]}
  - {name: lab_bench, shape: box, size: [1.2, 1.4, 0.9], pose: [2.6, 4.3, 0.0]}
  - {name: bookshelf_north, shape: box, size: [3.0, 0.4, 1.8], pose: [2.0, 7.7, 0.0]}
  - {name: desk_east, shape: box, size: [0.6, 2.8, 0.72], pose: [9.6, 5.0, 0.0]}
  - {name: workstation, shape: box, size: [1.7, 0.5, 0.72], pose: [9.05, 0.35, 0.0]}
  - {name: pillar, shape: cylinder, radius: 0.2, height: 2.5, pose: [7.4, 6.4, 0.0]}
movable:
  - {name: red_chair_1, type: chair, pose: [1.05, 3.8, 3.14159]}
  - {name: red_chair_2, type: chair, pose: [5.45, 1.5, 0.0]}
  - {name: red_chair_3, type: chair, pose: [7.55, 1.5, 0.0]}
  - {name: blue_trash_box_4, type: trash_box, pose: [0.35, 2.6, 0.0]}
  # brown_box_5 stands in the mouth of gap_A (west side), where the robot can reach it
  - {name: brown_box_5, type: box, pose: [3.84, 1.5, 1.5708]}
  - {name: green_trash_box_6, type: trash_box, pose: [9.6, 7.55, 0.0]}
  - {name: blue_trash_box_7, type: trash_box, pose: [5.45, 7.3, 0.0]}
  - {name: table_8, type: table, pose: [5.85, 5.1, 1.5708]}
  - {name: table_9, type: table, pose: [8.4, 5.8, 1.5708]}
