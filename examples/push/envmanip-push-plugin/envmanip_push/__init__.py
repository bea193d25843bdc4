"""A sampler plugin for envmanip-tamp: ``pushing-motion``, the straight push of the
``push`` action of ``examples/push/domains/push.pddl``.

The package exposes `PUSHING_MOTION` (a `SamplerEntry`) under the entry-point group
``envmanip_tamp.samplers`` (see ``pyproject.toml``); its stream is
`envmanip_push.pushing.pushing_motion`.
"""

from envmanip_tamp.samplers.registry import InputRule, RetryPolicy, SamplerEntry

PUSHING_MOTION = SamplerEntry(
    name="pushing-motion",
    kind="sampler",
    certifies="push-motion",
    stream="envmanip_push.pushing:pushing_motion",
    retry=RetryPolicy(calls_per_level=2, avoid_previous=True),
    inputs=InputRule(scene_pose=1),
)
"""``pushing-motion (o p1) -> (p2 q1 q2 t)``: two calls per level, each avoiding the places
found before; only from where the scene puts the object."""

__all__ = ["PUSHING_MOTION"]
