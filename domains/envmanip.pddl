;;; envmanip.pddl -- the shipped domain of envmanip-tamp.
;;;
;;; A humanoid walks from its start configuration to a goal configuration and displaces the
;;; movable objects (chairs, boxes, trash boxes, tables) that block its way, after
;;; K. Okada, A. Haneda, H. Nakai, M. Inaba, H. Inoue, "Environment Manipulation Planner for
;;; Humanoid Robots Using Task Graph That Generates Action Sequence", IROS 2004.
;;;
;;; Each displacement is the paper's manipulation procedure: grasp (walk-in stance, reach),
;;; displace (carry or push the object to a new location while walking), release.
;;;
;;; Facts only geometry can decide are *static* predicates certified by the samplers declared at
;;; the end of this file (our extension, in the style of PDDLStream streams):
;;;
;;;   precondition      used by          certified by              paper
;;;   walk-path         walk             walking-path              V   (task graph arcs)
;;;   path-collides     (path-blocked)   footprint-collision       V   (what blocks a path)
;;;   stance            grasp            standing-location         VI-A
;;;   reach-motion      grasp            whole-body-reach          VII-B
;;;   displacement      displace         displacing-location       VII-A (+ VII-B carrying)
;;;   release-motion    release          whole-body-release        VII-B
;;;
;;; The problem (built from the scene file) states the initial fluents (robot-at, hand-empty,
;;; object-at), the static facts no sampler certifies (grasp-of, from each object type's
;;; geometry file) and the numeric facts (mass, workload-factor); samplers report the
;;; path-length of the paths they produce. The goal is (robot-at <goal configuration>).
;;;
;;; Costs. The metric fluents are walk-distance (m), workload (kg: mass x manipulation factor,
;;; lift 1.0, push 0.6, no constant term) and displacements (count). The CLI's --cost orders
;;; them lexicographically:
;;;   distance = walk-distance
;;;   workload = workload, then walk-distance to break ties
;;;   objects  = displacements, then walk-distance to break ties
;;;   time     = execution-time (s), then walk-distance to break ties. While planning, its
;;;              estimate below: walking 4 s a metre (HRP-2 walks about 0.25 m/s), carrying
;;;              6 s a metre (shorter, slower steps), 4 s for each reach and each release
;;;              motion; the plan's cost is then the execution time of its walking patterns
;;;              and whole-body motions (envmanip solve --walking pattern).
;;; total-cost (for planners that read only action costs, e.g. Fast Downward) is
;;; walk-distance + workload: walk adds its length, displace its length plus its workload;
;;; grasp and release add nothing (their effort is part of the displacement's workload).
;;;
;;; To add an object type or an action without editing this file, see domains/README.md.

(define (domain envmanip)
  (:requirements :strips :typing :negative-preconditions :existential-preconditions
                 :equality :derived-predicates :action-costs :numeric-fluents)

  (:types
    movable - object                ; what may be displaced; scene objects have its subtypes
    chair trash_box box table - movable
    conf                            ; robot base configuration on the floor [x y yaw]
    pose                            ; object pose on the floor [x y yaw] (footprint centre)
    grasp                           ; a set of hand targets on an object (its geometry file)
    path                            ; a walking path of the base: [x y yaw] waypoints
    traj)                           ; a whole-body trajectory: joint vectors in time

  (:predicates
    ;; fluents: the actions change them
    (robot-at ?q - conf)
    (hand-empty)
    (holding ?o - movable ?g - grasp)
    (object-at ?o - movable ?p - pose)
    (displaced ?o - movable)
    ;; static, stated by the problem: ?g is one of the grasps of ?o's type
    (grasp-of ?o - movable ?g - grasp)
    ;; static, certified by samplers (see the table above)
    (walk-path ?q1 ?q2 - conf ?t - path)
    (stance ?o - movable ?p - pose ?g - grasp ?q - conf)
    (reach-motion ?o - movable ?p - pose ?g - grasp ?q - conf ?tr - traj)
    (displacement ?o - movable ?p1 ?p2 - pose ?g - grasp ?q1 ?q2 - conf ?t - path ?tr - traj)
    (release-motion ?o - movable ?p - pose ?g - grasp ?q - conf ?tr - traj)
    (path-collides ?t - path ?o - movable ?p - pose)
    ;; derived (the :derived rules below)
    (path-blocked ?t - path)
    (carry-blocked ?t - path ?o - movable))

  (:functions
    (total-cost) - number                   ; walk-distance + workload (see the header)
    (walk-distance) - number                ; m, approaches and carrying included
    (workload) - number                     ; kg, sum over displacements of mass x factor
    (displacements) - number                ; number of displacements
    (execution-time) - number               ; s, the estimate of the header (--cost time)
    (path-length ?t - path) - number        ; m, reported by the sampler that made ?t
    (mass ?o - movable) - number            ; kg, from the scene or the geometry file
    (workload-factor ?o - movable) - number) ; geometry file: workload_factor, or by
                                            ; manipulation mode: lift 1.0, push 0.6

  ;; ------------------------------------------------------------------ derived predicates

  ;; Paper V: the walking path ?t is blocked if the robot's footprint along it overlaps an
  ;; object where that object now stands. This is what makes an object an obstacle: the task
  ;; graph links the robot to the objects whose displacement unblocks a path.
  (:derived (path-blocked ?t - path)
    (exists (?o - movable ?p - pose)
      (and (object-at ?o ?p) (path-collides ?t ?o ?p))))

  ;; The same for a carrying path of ?o: robot and carried object must miss every *other*
  ;; object (?o itself starts on the path).
  (:derived (carry-blocked ?t - path ?o - movable)
    (exists (?other - movable ?p - pose)
      (and (not (= ?other ?o)) (object-at ?other ?p) (path-collides ?t ?other ?p))))

  ;; -------------------------------------------------------------------------- actions

  ;; Walk with empty hands from ?q1 to ?q2 along ?t.
  (:action walk
    :parameters (?q1 ?q2 - conf ?t - path)
    :precondition (and (robot-at ?q1)
                       (hand-empty)
                       (walk-path ?q1 ?q2 ?t)          ; walking-path (V): free of fixed geometry
                       (not (path-blocked ?t)))        ; footprint-collision (V): no object on it
    :effect (and (not (robot-at ?q1))
                 (robot-at ?q2)
                 (increase (walk-distance) (path-length ?t))
                 (increase (execution-time) (* 4.0 (path-length ?t)))
                 (increase (total-cost) (path-length ?t))))

  ;; Standing at ?q, put the hands on ?o (at ?p) in grasp ?g.
  (:action grasp
    :parameters (?o - movable ?p - pose ?g - grasp ?q - conf ?tr - traj)
    :precondition (and (robot-at ?q)
                       (hand-empty)
                       (object-at ?o ?p)
                       (stance ?o ?p ?g ?q)            ; standing-location (VI-A)
                       (reach-motion ?o ?p ?g ?q ?tr)) ; whole-body-reach (VII-B): IK, balance
    :effect (and (holding ?o ?g)
                 (not (hand-empty))
                 (increase (execution-time) 4.0)))

  ;; Carry (lift) or push (?o's manipulation mode) the held object from ?p1 to ?p2 while the
  ;; base walks from ?q1 to ?q2 along ?t, moving the body along ?tr.
  (:action displace
    :parameters (?o - movable ?p1 ?p2 - pose ?g - grasp ?q1 ?q2 - conf ?t - path ?tr - traj)
    :precondition (and (holding ?o ?g)
                       (object-at ?o ?p1)
                       (robot-at ?q1)
                       (displacement ?o ?p1 ?p2 ?g ?q1 ?q2 ?t ?tr) ; displacing-location (VII-A)
                       (not (carry-blocked ?t ?o)))    ; footprint-collision (V)
    :effect (and (not (object-at ?o ?p1))
                 (object-at ?o ?p2)
                 (not (robot-at ?q1))
                 (robot-at ?q2)
                 (displaced ?o)
                 (increase (workload) (* (mass ?o) (workload-factor ?o)))
                 (increase (walk-distance) (path-length ?t))
                 (increase (displacements) 1)
                 (increase (execution-time) (* 6.0 (path-length ?t)))
                 (increase (total-cost)
                           (+ (path-length ?t) (* (mass ?o) (workload-factor ?o))))))

  ;; Let go of ?o at ?p and bring the hands back.
  (:action release
    :parameters (?o - movable ?p - pose ?g - grasp ?q - conf ?tr - traj)
    :precondition (and (holding ?o ?g)
                       (object-at ?o ?p)
                       (robot-at ?q)
                       (release-motion ?o ?p ?g ?q ?tr)) ; whole-body-release (VII-B)
    :effect (and (hand-empty)
                 (not (holding ?o ?g))
                 (increase (execution-time) 4.0)))

  ;; ------------------------------------------------------------------------- samplers
  ;; Given inputs satisfying :domain, a sampler yields outputs satisfying :certified; a test
  ;; decides whether its :certified fact holds. Samplers see fixed geometry only: movable
  ;; objects enter through path-collides, which the planner evaluates at the current state.

  ;; V: a collision-free walking path of the base between two configurations, around the
  ;; fixed geometry; also reports (path-length ?t).
  (:sampler walking-path
    :inputs (?q1 ?q2 - conf)
    :outputs (?t - path)
    :certified (walk-path ?q1 ?q2 ?t))

  ;; V: does the robot's footprint along ?t (and, for a carrying path, the carried object's)
  ;; overlap object ?o standing at ?p?
  (:test footprint-collision
    :inputs (?t - path ?o - movable ?p - pose)
    :certified (path-collides ?t ?o ?p))

  ;; VI-A: a standing location from which the hands reach the grasp ?g of ?o at ?p
  ;; (reachable-area search around the object).
  (:sampler standing-location
    :inputs (?o - movable ?p - pose ?g - grasp)
    :domain (grasp-of ?o ?g)
    :outputs (?q - conf)
    :certified (stance ?o ?p ?g ?q))

  ;; VII-B: whole-body IK and a balanced, collision-free motion bringing the hands onto the
  ;; grasp targets, feet fixed at ?q.
  (:sampler whole-body-reach
    :inputs (?o - movable ?p - pose ?g - grasp ?q - conf)
    :domain (stance ?o ?p ?g ?q)
    :outputs (?tr - traj)
    :certified (reach-motion ?o ?p ?g ?q ?tr))

  ;; VII-A: the displacing obstacle location search -- a new pose ?p2 within the object's
  ;; range, off the walking path to the goal -- with the carrying/pushing walk ?t to the
  ;; stance ?q2 there and its whole-body motion ?tr (VII-B); also reports (path-length ?t).
  (:sampler displacing-location
    :inputs (?o - movable ?p1 - pose ?g - grasp ?q1 - conf)
    :domain (stance ?o ?p1 ?g ?q1)
    :outputs (?p2 - pose ?q2 - conf ?t - path ?tr - traj)
    :certified (displacement ?o ?p1 ?p2 ?g ?q1 ?q2 ?t ?tr))

  ;; VII-B: a balanced, collision-free motion taking the hands off ?o and back to the
  ;; nominal posture, feet fixed at ?q.
  (:sampler whole-body-release
    :inputs (?o - movable ?p - pose ?g - grasp ?q - conf)
    :domain (grasp-of ?o ?g)
    :outputs (?tr - traj)
    :certified (release-motion ?o ?p ?g ?q ?tr)))
