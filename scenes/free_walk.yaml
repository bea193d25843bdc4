# A furnished room where nothing blocks the way: the walk from the south-west
# corner to the north-east corner is free with every object where it stands.
#
# Room x 0.1..5.9, y 0.1..4.9. A desk row in the middle (x 1.6..4.0, y 2.0..2.8)
# with two chairs tucked at its south side; the walk can pass the row on its east
# end (1.1 m between the desk and the east cabinet) or its west end (1.5 m). A
# trash box and a table stand against the walls, a box behind the desk row.
# Narrowest opening on the shortest way: 1.1 m (desk row to east cabinet); the
# robot can turn in place all along it.
#
# Expected: solvable with no displacement under every cost (displaced set {}),
# walking distance about 6 m. A planner must not touch any object.
format: envmanip-scene/1
name: free_walk
description: furnished room, no object in the way; expected to displace nothing
bounds: [[0.0, 0.0], [6.0, 5.0]]
robot:
  model: hrp2
  start: [0.8, 0.8, 0.0]
goal: [5.2, 4.2, 1.5708]
fixed:
  - {name: wall_south, shape: box, size: [6.0, 0.1, 2.0], pose: [3.0, 0.05, 0.0]}
  - {name: wall_north, shape: box, size: [6.0, 0.1, 2.0], pose: [3.0, 4.95, 0.0]}
  - {name: wall_west, shape: box, size: [0.1, 4.8, 2.0], pose: [0.05, 2.5, 0.0]}
  - {name: wall_east, shape: box, size: [0.1, 4.8, 2.0], pose: [5.95, 2.5, 0.0]}
  - {name: desk_row, shape: box, size: [2.4, 0.8, 0.72], pose: [2.8, 2.4, 0.0]}
  - {name: cabinet_east, shape: box, size: [0.8, 0.5, 1.2], pose: [5.5, 2.4, 0.0]}
  - {name: bookshelf_north, shape: box, size: [2.0, 0.4, 1.8], pose: [1.5, 4.7, 0.0]}
  - {name: pillar, shape: cylinder, radius: 0.2, height: 2.0, pose: [3.0, 4.0, 0.0]}
movable:
  - {name: chair_1, type: chair, pose: [2.2, 1.7, 1.5708]}
  - {name: chair_2, type: chair, pose: [3.4, 1.7, 1.5708]}
  - {name: trash_box_1, type: trash_box, pose: [0.3, 4.6, 0.0]}
  - {name: table_1, type: table, pose: [5.55, 0.7, 1.5708]}
  - {name: box_1, type: box, pose: [2.8, 3.05, 0.0]}
