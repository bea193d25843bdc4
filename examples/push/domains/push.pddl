;;; push.pddl -- envmanip with pushing: the robot shoves an object ahead of it while it
;;; walks, without grasping it (pass this file as DOMAIN).
;;;
;;; It includes the shipped domain (domains/envmanip.pddl, linked into this folder: an
;;; include names a file of the same folder) and adds:
;;;
;;;   precondition   used by   certified by      provided by
;;;   push-motion    push      pushing-motion    the plugin envmanip-push-plugin
;;;                                              (entry point group envmanip_tamp.samplers)
;;;
;;; and the type crate: a heavy box whose only handles are out of the hands' reach, so
;;; that it can only be pushed.

(define (domain envmanip-push)
  (:include "envmanip.pddl")
  (:types crate - movable)

  (:predicates
    ;; static, certified by pushing-motion: standing at ?q1 behind ?o (at ?p1), the robot
    ;; walks straight ahead along ?t to ?q2 and ?o ends at ?p2.
    (push-motion ?o - movable ?p1 ?p2 - pose ?q1 ?q2 - conf ?t - path))

  ;; Push ?o from ?p1 to ?p2, the hands free, walking from ?q1 to ?q2 along ?t. The cost
  ;; effects are displace's, so that --cost means the same for every object.
  (:action push
    :parameters (?o - crate ?p1 ?p2 - pose ?q1 ?q2 - conf ?t - path)
    :precondition (and (robot-at ?q1)
                       (hand-empty)
                       (object-at ?o ?p1)
                       (push-motion ?o ?p1 ?p2 ?q1 ?q2 ?t) ; pushing-motion (plugin)
                       (not (carry-blocked ?t ?o)))        ; footprint-collision (V)
    :effect (and (not (object-at ?o ?p1))
                 (object-at ?o ?p2)
                 (not (robot-at ?q1))
                 (robot-at ?q2)
                 (displaced ?o)
                 (increase (workload) (* (mass ?o) (workload-factor ?o)))
                 (increase (walk-distance) (path-length ?t))
                 (increase (displacements) 1)
                 (increase (total-cost)
                           (+ (path-length ?t) (* (mass ?o) (workload-factor ?o))))))

  ;; Where to stand behind ?o to push it along one of its sides' normals, how far
  ;; (within its range, off the walk to the goal), and the straight walk doing it; also
  ;; reports (path-length ?t).
  (:sampler pushing-motion
    :inputs (?o - crate ?p1 - pose)
    :outputs (?p2 - pose ?q1 ?q2 - conf ?t - path)
    :certified (push-motion ?o ?p1 ?p2 ?q1 ?q2 ?t)))
