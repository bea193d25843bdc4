"""A catalogue of small problems on the shipped domain, with known outcomes.

The facts samplers would certify (walk paths, stances, displacements, ...) are given directly
as initial facts. Used by the symbolic tests (search, states, heuristics).
"""

from __future__ import annotations

from envmanip_tamp.symbolic.problem import make_problem


def manipulation(obj: str, pose: str, new_pose: str, grasp: str, stance: str, end: str,
                 carry: str, tag: str) -> list[str]:
    """The certified facts of one grasp-displace-release of ``obj``."""
    return [f"(grasp-of {obj} {grasp})", f"(stance {obj} {pose} {grasp} {stance})",
            f"(reach-motion {obj} {pose} {grasp} {stance} reach_{tag})",
            f"(displacement {obj} {pose} {new_pose} {grasp} {stance} {end} {carry} move_{tag})",
            f"(release-motion {obj} {new_pose} {grasp} {end} release_{tag})"]


def trajs(*tags: str) -> str:
    return " ".join(f"reach_{t} move_{t} release_{t}" for t in tags) + " - traj"


def one_chair(domain, *, with_displacement: bool = True):
    """A chair at p0 blocks the direct path t0g; carrying it off opens the way by q2."""
    facts = ["(robot-at q0)", "(hand-empty)", "(object-at chair_1 p0)",
             "(walk-path q0 q1 t01)", "(walk-path q2 qg t2g)", "(walk-path q0 qg t0g)",
             "(path-collides t0g chair_1 p0)", "(path-collides t2g chair_1 p0)"]
    if with_displacement:
        facts += manipulation("chair_1", "p0", "p1", "g", "q1", "q2", "t12", "c")
    return make_problem(
        domain, "q0 q1 q2 qg - conf t01 t12 t2g t0g - path p0 p1 - pose g - grasp "
        f"{trajs('c')} chair_1 - chair", facts, "(robot-at qg)",
        {"(path-length t01)": 1.0, "(path-length t12)": 1.5, "(path-length t2g)": 1.0,
         "(path-length t0g)": 1.0, "(mass chair_1)": 5.0, "(workload-factor chair_1)": 1.0})


def non_monotone(domain, *, chair_movable: bool = True):
    """table_1 blocks the way to the goal; chair_2 stands on the table's carrying path.

    The robot can walk straight to the table's stance, but carrying the table is blocked until
    chair_2 is moved: the chair must be displaced first.
    """
    facts = ["(robot-at q0)", "(hand-empty)", "(object-at table_1 pt0)",
             "(object-at chair_2 pc0)", "(walk-path q0 qg t0g)", "(path-collides t0g table_1 pt0)",
             "(walk-path q0 qt t0t)", "(walk-path q0 qc t0c)", "(walk-path qc2 qt tc2t)",
             "(walk-path qt2 qg tt2g)", "(path-collides tt table_2 pt0)",
             "(path-collides tt chair_2 pc0)"]
    facts += manipulation("table_1", "pt0", "pt1", "gt", "qt", "qt2", "tt", "t")
    if chair_movable:
        facts += manipulation("chair_2", "pc0", "pc1", "gc", "qc", "qc2", "tc", "c")
    lengths = {f"(path-length {t})": 1.0 for t in ("t0g", "t0t", "t0c", "tc2t", "tt2g", "tt",
                                                    "tc")}
    return make_problem(
        domain, "q0 qc qc2 qt qt2 qg - conf t0g t0t t0c tc tc2t tt tt2g - path "
        f"pc0 pc1 pt0 pt1 - pose gc gt - grasp {trajs('t', 'c')} chair_2 - chair "
        "table_1 table_2 - table", facts, "(robot-at qg)",
        {**lengths, "(mass chair_2)": 5.0, "(workload-factor chair_2)": 1.0,
         "(mass table_1)": 30.0, "(workload-factor table_1)": 0.6})


def two_routes(domain):
    """Either displace two light chairs on a long route or one heavy table on a short one."""
    facts = ["(robot-at q0)", "(hand-empty)", "(object-at chair_a pa)", "(object-at chair_b pb)",
             "(object-at table_1 pt)",
             # route A: two light chairs on path ta, long walks
             "(walk-path q0 qa t0a)", "(walk-path qa2 qb tab)", "(walk-path qb2 qg ta)",
             "(path-collides ta chair_a pa)", "(path-collides ta chair_b pb)",
             # route B: one heavy table on path tb, short walks
             "(walk-path q0 qt t0t)", "(walk-path qt2 qg tb)", "(path-collides tb table_1 pt)"]
    facts += manipulation("chair_a", "pa", "pa2", "g", "qa", "qa2", "ca", "a")
    facts += manipulation("chair_b", "pb", "pb2", "g", "qb", "qb2", "cb", "b")
    facts += manipulation("table_1", "pt", "pt2", "g", "qt", "qt2", "ct", "t")
    lengths = {"t0a": 2.0, "tab": 2.0, "ta": 2.0, "ca": 1.0, "cb": 1.0,
               "t0t": 1.0, "tb": 1.0, "ct": 1.0}
    return make_problem(
        domain, "q0 qa qa2 qb qb2 qt qt2 qg - conf t0a tab ta ca cb t0t tb ct - path "
        f"pa pa2 pb pb2 pt pt2 - pose g - grasp {trajs('a', 'b', 't')} chair_a chair_b - chair "
        "table_1 - table", facts, "(robot-at qg)",
        {**{f"(path-length {t})": v for t, v in lengths.items()},
         "(mass chair_a)": 5.0, "(mass chair_b)": 5.0, "(mass table_1)": 30.0,
         "(workload-factor chair_a)": 1.0, "(workload-factor chair_b)": 1.0,
         "(workload-factor table_1)": 0.6})


def corridor(domain, n_objects: int = 30, n_segments: int = 10, *,
             blocking_places: bool = False):
    """A corridor of walking segments w_i -> w_(i+1); objects stand on some of them.

    Each object has a stance off the corridor and two places to go, p_ok and the nearer
    p_bad, each with its carrying path; with ``blocking_places`` p_bad blocks the next segment
    (a trap the delete relaxation does not see). Some carrying paths cross other objects.
    """
    objects = {f"w{i}": "conf" for i in range(n_segments + 1)}
    objects.update({f"s{i}": "path" for i in range(n_segments)})
    facts = {("robot-at", "w0"), ("hand-empty",)}
    numeric = {("path-length", f"s{i}"): 1.0 for i in range(n_segments)}
    for i in range(n_segments):
        facts.add(("walk-path", f"w{i}", f"w{i + 1}", f"s{i}"))
    for k in range(n_objects):
        o, seg = f"obj{k}", k % n_segments
        kind = ("chair", "box", "trash_box", "table")[k % 4]
        objects.update({o: kind, f"a{k}": "conf", f"b{k}": "conf", f"b{k}x": "conf",
                        f"p{k}": "pose", f"p{k}ok": "pose", f"p{k}bad": "pose", f"g{k}": "grasp",
                        f"to{k}": "path", f"back{k}": "path", f"backx{k}": "path",
                        f"c{k}": "path", f"cx{k}": "path",
                        **{f"{x}{k}": "traj" for x in ("r", "m", "mx", "l", "lx")}})
        facts |= {("object-at", o, f"p{k}"), ("grasp-of", o, f"g{k}"),
                  ("walk-path", f"w{seg}", f"a{k}", f"to{k}"),
                  ("walk-path", f"b{k}", f"w{seg}", f"back{k}"),
                  ("walk-path", f"b{k}x", f"w{seg}", f"backx{k}"),
                  ("stance", o, f"p{k}", f"g{k}", f"a{k}"),
                  ("reach-motion", o, f"p{k}", f"g{k}", f"a{k}", f"r{k}"),
                  ("displacement", o, f"p{k}", f"p{k}ok", f"g{k}", f"a{k}", f"b{k}", f"c{k}",
                   f"m{k}"),
                  ("displacement", o, f"p{k}", f"p{k}bad", f"g{k}", f"a{k}", f"b{k}x",
                   f"cx{k}", f"mx{k}"),
                  ("release-motion", o, f"p{k}ok", f"g{k}", f"b{k}", f"l{k}"),
                  ("release-motion", o, f"p{k}bad", f"g{k}", f"b{k}x", f"lx{k}")}
        if k % 3 == 0:  # a third of the objects stand on the corridor
            facts.add(("path-collides", f"s{seg}", o, f"p{k}"))
        if blocking_places and seg + 1 < n_segments:
            facts.add(("path-collides", f"s{seg + 1}", o, f"p{k}bad"))
        if k % 5 == 1 and k + n_segments < n_objects:  # some carrying paths cross another
            other = k + n_segments  # object by the same segment
            facts.add(("path-collides", f"c{k}", f"obj{other}", f"p{other}"))
            facts.add(("path-collides", f"cx{k}", f"obj{other}", f"p{other}"))
        numeric |= {("path-length", f"to{k}"): 0.5, ("path-length", f"back{k}"): 0.5,
                    ("path-length", f"backx{k}"): 0.5, ("path-length", f"c{k}"): 1.0,
                    ("path-length", f"cx{k}"): 0.6, ("mass", o): 3.0 + k % 7,
                    ("workload-factor", o): 1.0 if k % 2 else 0.6}
    return make_problem(domain, objects, facts, f"(robot-at w{n_segments})", numeric)
