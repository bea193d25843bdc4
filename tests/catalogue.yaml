# Catalogue of the shipped scenes (scenes/*.yaml) with their expected outcomes.
#
# Schema (format envmanip-catalogue/1): `scenes` is a list of entries with
#   scene:       file name in scenes/.
#   solvable:    true if a plan exists under the model (some strategy can solve it).
#   strategies:  {STRATEGY: solved | unsolvable | failed} for task-graph and backtrack:
#                the status `envmanip solve --strategy STRATEGY` must report, under every
#                cost criterion (unsolvable: proven; failed: the strategy gives up on a
#                scene that has a plan, without claiming a proof).
#   reasons:     (optional) {STRATEGY: tag} for each strategy expected unsolvable or
#                failed; the plan's `reason` should say this (tags: "every task-graph
#                route failed": no task-graph route whose displacements are all feasible;
#                "disconnected": start and goal are not connected even with every
#                movable object removed).
#   at_once:     (optional) true if "unsolvable" must come before any manipulation
#                planning (the connectivity check alone decides it).
#   expected:    (solvable scenes) {COST: outcome} for the costs distance, workload,
#                objects; it applies to every strategy listed as solved. An outcome has
#                  displaced_set:     the exact set of objects displaced (order free).
#                  displaced_order:   (optional) the order the plan's `displaced` list
#                                     must have (each object once).
#                  max_displacements: (optional) upper bound on len(displaced): no
#                                     object displaced twice.
#   forbidden_final: (optional) {OBJECT: [[xmin, ymin, xmax, ymax], ...]}: axis-aligned
#                rectangles the object's final footprint must not overlap (places on
#                a later walking corridor).
#   notes:       free text: why, and the analysis numbers (walking distances are
#                grid shortest paths with a 0.18-0.25 m disk robot; manoeuvres add
#                roughly twice each displacement's distance).
format: envmanip-catalogue/1
scenes:
  - scene: paper_lab.yaml
    solvable: true
    strategies: {task-graph: solved, backtrack: solved}
    expected:
      distance:
        displaced_set: [brown_box_5, red_chair_2, red_chair_3]
        displaced_order: [brown_box_5, red_chair_2, red_chair_3]
      workload:
        displaced_set: [blue_trash_box_7, red_chair_3]
        displaced_order: [blue_trash_box_7, red_chair_3]
      objects:
        displaced_set: [blue_trash_box_7, red_chair_3]
        displaced_order: [blue_trash_box_7, red_chair_3]
    notes: >-
      Paper Figs. 12-13. Minimal sets connecting start and goal (all subsets up to
      size 4 of the 9 objects checked): {5,2,3} walk 7.5 m, workload 10;
      {5,8,3} walk 12.2 m, workload 16; {7,3} walk 15.7 m, workload 5. Nothing
      connects without red_chair_3, and no set of workload < 5 or walk < 7.5 m
      exists. With manoeuvres roughly 11 m vs 18 m. Gaps: gap_A 0.6 m (box leaves
      0.1 m a side), door_B and door_3 0.9 m (chair leaves 0.225 m), gap_T 0.6 m
      (trash box leaves 0.13 m), table_8 covers a 1.0 m opening 0.05 m from the wall.
      red_chair_1, blue_trash_box_4, green_trash_box_6, table_9 are on no route.

  - scene: paper_lab_wide.yaml
    solvable: true
    strategies: {task-graph: solved, backtrack: solved}
    expected:
      distance:
        displaced_set: [brown_box_5, red_chair_2, red_chair_3]
        displaced_order: [brown_box_5, red_chair_2, red_chair_3]
      workload:
        displaced_set: [blue_trash_box_7, red_chair_3]
        displaced_order: [blue_trash_box_7, red_chair_3]
      objects:
        displaced_set: [blue_trash_box_7, red_chair_3]
        displaced_order: [blue_trash_box_7, red_chair_3]
    notes: >-
      paper_lab stretched about 1.4 times for TALOS (robot.model talos, 0.46 m x 1.12 m
      footprint; needs the extra envmanip-tamp[robots]): the same three passages and the
      same expected displacements. Task-graph routes: {5,2,3} 10.5 m, {5,8,3} 17.8 m,
      {7,3} 22.1 m. Gaps: gap_A and gap_T 0.8 m (the box, lengthwise, leaves 0.25 m a side,
      the trash box 0.23 m), door_B and door_3 1.2 m (a chair leaves 0.375 m a side, less
      than TALOS's 0.46 m depth), the aisle 1.6 m, table_8 covers a 1.4 m opening 0.05 m
      from the wall. Both strategies, all three costs, checked for TALOS (--walking none).

  - scene: free_walk.yaml
    solvable: true
    strategies: {task-graph: solved, backtrack: solved}
    expected:
      distance: {displaced_set: []}
      workload: {displaced_set: []}
      objects: {displaced_set: []}
    notes: >-
      Start and goal connected with every object in place (walk about 6.6 m,
      narrowest passage 1.1 m, the robot can turn in place all along it). A plan
      with any displacement is wrong.

  - scene: doorway_chair.yaml
    solvable: true
    strategies: {task-graph: solved, backtrack: solved}
    expected:
      distance: {displaced_set: [red_chair_1], max_displacements: 1}
      workload: {displaced_set: [red_chair_1], max_displacements: 1}
      objects: {displaced_set: [red_chair_1], max_displacements: 1}
    notes: >-
      One 0.9 m doorway, the chair in it leaves 0.225 m a side. Walk 6.0 m plus the
      manoeuvre (nearest free place about 0.6 m from the door, beside it).

  - scene: future_blocking.yaml
    solvable: true
    strategies: {task-graph: solved, backtrack: solved}
    expected:
      distance: {displaced_set: [red_chair_1], max_displacements: 1}
      workload: {displaced_set: [red_chair_1], max_displacements: 1}
      objects: {displaced_set: [red_chair_1], max_displacements: 1}
    forbidden_final:
      red_chair_1: [[4.1, 1.2, 4.85, 3.5]]
    notes: >-
      The walk doubles back: K corridor -> door_1 -> 0.75 m passage C -> door_2 ->
      north room (walk about 8.5 m). The chair's nearest pose clear of the walk so
      far and of door_1 is inside C (0.83 m away, at about (4.35, 2.42)) and
      disconnects start and goal; a planner that keeps only the current corridor
      free fails or displaces the chair twice. Must hold: displaced once, its final
      footprint not in passage C (nor anywhere on the later walk). The only free
      places off every corridor within its 1.5 m range are in the alcove south of
      K (about (3.1, 0.85), 1.1-1.2 m away; 58 poses on a 5 cm / 45 deg grid).

  - scene: non_monotone.yaml
    solvable: true
    strategies: {task-graph: failed, backtrack: solved}
    reasons: {task-graph: every task-graph route failed}
    expected:
      distance:
        displaced_set: [chair_1, table_1]
        displaced_order: [chair_1, table_1]
      workload:
        displaced_set: [chair_1, table_1]
        displaced_order: [chair_1, table_1]
      objects:
        displaced_set: [chair_1, table_1]
        displaced_order: [chair_1, table_1]
    notes: >-
      The only connecting set is {table_1} (chair_1 is on no route: removing it
      alone opens nothing), but with chair_1 in the alcove no table pose reachable
      by any collision-free motion within 1.0 m frees the walk (checked exactly:
      4792 reachable poses at 2 cm / 2 deg, none connects start and goal even for a
      0.30 m wide robot). chair_1 moved out (e.g. to (4.38, 4.2)), pushing the
      table north 0.5-0.7 m into the alcove frees 0.52-0.72 m of door_1. The
      task-graph expectation assumes its routes only contain objects whose removal
      connects free space (a task graph that also tries routes through
      non-blocking objects, start -> chair_1 -> table_1 -> goal, would solve it).

  - scene: unsolvable.yaml
    solvable: false
    strategies: {task-graph: unsolvable, backtrack: unsolvable}
    reasons: {task-graph: disconnected, backtrack: disconnected}
    at_once: true
    notes: >-
      An unbroken wall between the rooms: start and goal disconnected with every
      movable removed (also for a 0.30 m wide robot).

  - scene: two_routes.yaml
    solvable: true
    strategies: {task-graph: solved, backtrack: solved}
    expected:
      distance: {displaced_set: [table_1], max_displacements: 1}
      workload:
        displaced_set: [chair_1, chair_2]
        displaced_order: [chair_1, chair_2]
      objects: {displaced_set: [table_1], max_displacements: 1}
    notes: >-
      Minimal connecting sets: {table_1} walk 6.0 m, workload 9 (1 object);
      {chair_1, chair_2} walk 8.9 m, workload 6 (2 objects). With manoeuvres about
      7.8 m vs 10.9 m. table_1's range is raised to 1.5 m in the scene.
