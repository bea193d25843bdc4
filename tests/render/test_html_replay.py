"""The HTML replay is one self-contained offline page (issue 12, item 2): meshcat's viewer
inlined, nothing loaded from elsewhere, the robot's visuals from its URDF (primitives and
meshes), paper_lab with its plan well under 10 MB, the same page for the same inputs."""

from __future__ import annotations

import re
import struct

import pinocchio as pin
import pytest

from envmanip_tamp.backends.visual_geometry import _visual as urdf_visual
from envmanip_tamp.render.html_replay import _Commands, _mesh_geometry, _visual, replay_html
from envmanip_tamp.render.replay_scene import replay_of

MAX_HTML_BYTES = 10_000_000
"""The issue's bound for paper_lab with its plan."""


def test_the_page_of_paper_lab_with_its_plan_is_one_file_under_10_mb(paper_lab_page):
    assert paper_lab_page.stat().st_size <= MAX_HTML_BYTES
    text = paper_lab_page.read_text(encoding="utf-8")
    assert not re.search(r"<(script|link|img|iframe)\b[^>]*\b(src|href)=", text)  # nothing to fetch
    assert "MeshCat.Viewer" in text and "window.envmanipReplay" in text


def test_the_page_holds_every_step_of_the_plan_with_its_pddl(paper_lab_page, paper_lab_plan):
    text = paper_lab_page.read_text(encoding="utf-8")
    spans = re.search(r"const spans = (\[.*?\]);\n", text).group(1)
    for step in paper_lab_plan.steps:
        assert step.pddl.replace("/", "\\/") in spans or step.pddl in spans


def test_the_same_scene_and_plan_give_the_same_page(paper_lab, paper_lab_plan):
    first = replay_html(replay_of(paper_lab, paper_lab_plan))
    assert replay_html(replay_of(paper_lab, paper_lab_plan)) == first


def test_without_a_plan_the_page_shows_the_scene_and_hides_the_timeline(paper_lab):
    text = replay_html(replay_of(paper_lab))
    assert '<div id="envmanip-timeline" hidden>' in text
    assert "const spans = [];" in text


def test_the_robots_urdf_primitives_are_its_visuals(paper_lab):
    visuals = replay_of(paper_lab).robot.visuals
    assert len(visuals) >= 30  # hrp2: a box or cylinder per link part
    assert {v.kind for v in visuals} <= {"box", "cylinder", "sphere"}


def _tetrahedron_stl(path):
    """A binary STL of a 0.1 m tetrahedron."""
    points = [(0, 0, 0), (0.1, 0, 0), (0, 0.1, 0), (0, 0, 0.1)]
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    data = b"\0" * 80 + struct.pack("<I", len(faces))
    for face in faces:
        data += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *points[i]) for i in face) + b"\0\0"
    path.write_bytes(data)


def test_a_urdf_mesh_visual_is_read_and_embedded_in_the_page(tmp_path):
    _tetrahedron_stl(tmp_path / "part.stl")
    (tmp_path / "robot.urdf").write_text(
        '<?xml version="1.0"?><robot name="r"><link name="base"><visual><geometry>'
        '<mesh filename="part.stl" scale="2 2 2"/></geometry><material name="m"><color rgba="0.1 0.2 0.3 1"/>'
        '</material></visual><visual><origin xyz="0 0 0.3"/><geometry><sphere radius="0.05"/></geometry>'
        '</visual></link></robot>')
    model = pin.buildModelFromUrdf(str(tmp_path / "robot.urdf"))
    geometry = pin.buildGeomFromUrdf(model, str(tmp_path / "robot.urdf"), pin.VISUAL, package_dirs=[str(tmp_path)])
    mesh, sphere = (urdf_visual(o) for o in geometry.geometryObjects)
    assert (mesh.kind, mesh.size, mesh.mesh.name) == ("mesh", (2.0, 2.0, 2.0), "part.stl")
    assert mesh.colour == pytest.approx((0.1, 0.2, 0.3, 1.0))
    assert (sphere.kind, sphere.size) == ("sphere", (0.05,))
    commands = _Commands()
    _visual(commands, "robot/v0/shape", mesh)
    assert b"BufferGeometry" in commands.packed[0]  # the mesh itself is in the page


def test_a_binary_stl_becomes_an_indexed_mesh_of_the_same_triangles(tmp_path):
    _tetrahedron_stl(tmp_path / "part.stl")
    geometry = _mesh_geometry(tmp_path / "part.stl")
    assert geometry.vertices.shape == (4, 3) and geometry.faces.shape == (4, 3)  # each corner once
    triangles = {tuple(tuple(round(float(v), 6) for v in corner) for corner in geometry.vertices[f])
                 for f in geometry.faces}
    assert ((0.0, 0.0, 0.0), (0.0, 0.1, 0.0), (0.1, 0.0, 0.0)) in triangles  # the first face, in its order
    assert len(triangles) == 4


def test_an_ascii_stl_is_embedded_as_a_file_for_the_viewers_loader(tmp_path):
    (tmp_path / "part.stl").write_text("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                                       "vertex 0 1 0\nendloop\nendfacet\nendsolid t\n")
    lowered = _mesh_geometry(tmp_path / "part.stl").lower({})
    assert (lowered["type"], lowered["format"]) == ("_meshfile", "stl")
