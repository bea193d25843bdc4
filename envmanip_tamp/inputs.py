"""Loading a planning problem's inputs: the domain file and a scene that uses it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from envmanip_tamp.errors import InputError
from envmanip_tamp.resources import geometry_roots
from envmanip_tamp.samplers.registry import check_domain_samplers
from envmanip_tamp.strategies.action_steps import check_domain_actions
from envmanip_tamp.strategies.domain_terms import check_domain_terms
from envmanip_tamp.symbolic import Domain, parse_domain
from envmanip_tamp.world.scene import Scene, load_scene

MOVABLE_TYPE = "movable"


@dataclass(frozen=True, slots=True)
class Inputs:
    """A parsed domain and a validated scene, and where geometry was looked up."""

    domain: Domain
    scene: Scene
    geometry_roots: tuple[Path, ...]

    def summary(self) -> str:
        return (
            f"ok: domain '{self.domain.name}' ({len(self.domain.actions)} actions, "
            f"{len(self.domain.samplers)} samplers); {self.scene.summary()}"
        )


def movable_types(domain: Domain) -> list[str]:
    """The domain's concrete subtypes of ``movable`` (object types a scene may use)."""
    return list(domain.subtypes_of(MOVABLE_TYPE))


def load_inputs(domain_path: Path, scene_path: Path) -> Inputs:
    """Parse the domain (and check that its samplers are registered, its actions have plan
    steps and the facts it asks for are ones a scene states), then load the scene against
    its types.

    Raises:
        InputError: every problem of the domain, or of the scene.
    """
    domain_path = Path(domain_path)
    scene_path = Path(scene_path)
    if not domain_path.is_file():
        raise InputError.at(domain_path, "file not found", expected="a PDDL domain file")
    domain = parse_domain(domain_path)
    check_domain_samplers(domain)
    check_domain_actions(domain)
    check_domain_terms(domain)
    roots = geometry_roots(domain_path)
    scene = load_scene(
        scene_path,
        movable_types=movable_types(domain),
        geometry_roots=roots,
        extra_roots=(domain_path.resolve().parent,),
    )
    return Inputs(domain, scene, roots)
