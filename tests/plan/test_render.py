"""Figures: the top-down map (with and without a plan) and the PyBullet 3-D view."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.image import imread

from envmanip_tamp.errors import InputError
from envmanip_tamp.plan import Metrics, Plan
from envmanip_tamp.render import (
    draw_scene,
    render_3d,
    render_top_down,
    top_down_figure,
)
from envmanip_tamp.render.labels import LABEL_ZORDER
from envmanip_tamp.world.object_types import fallback_colour


def read_png(path) -> np.ndarray:
    assert path.is_file() and path.stat().st_size > 10_000
    return imread(path)


def colours_of(image: np.ndarray) -> int:
    return len(np.unique(image.reshape(-1, image.shape[-1]), axis=0))


def test_top_down_scene_only(doorway, tmp_path):
    out = tmp_path / "scene.png"
    render_top_down(doorway, out)
    image = read_png(out)
    height, width = image.shape[:2]
    assert 900 <= width <= 2400 and 500 <= height <= 1600
    assert width > height  # a 6 x 4 m floor and a legend on the right
    assert colours_of(image) > 50
    assert list(tmp_path.iterdir()) == [out]


def test_top_down_with_a_plan_differs_and_is_deterministic(doorway, doorway_plan, tmp_path):
    render_top_down(doorway, tmp_path / "scene.png")
    render_top_down(doorway, tmp_path / "a.png", plan=doorway_plan)
    render_top_down(doorway, tmp_path / "b.png", plan=doorway_plan)
    a, plain = read_png(tmp_path / "a.png"), read_png(tmp_path / "scene.png")
    assert a.shape == plain.shape and not np.array_equal(a, plain)
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()


def test_dpi_scales_the_image(doorway, tmp_path):
    render_top_down(doorway, tmp_path / "low.png", dpi=60)
    render_top_down(doorway, tmp_path / "high.png", dpi=120)
    low, high = imread(tmp_path / "low.png"), imread(tmp_path / "high.png")
    assert abs(high.shape[1] - 2 * low.shape[1]) <= 2


def test_plan_figure_shows_numbers_status_and_labels(doorway, doorway_plan):
    fig = top_down_figure(doorway, plan=doorway_plan)
    ax = fig.axes[0]
    texts = [t.get_text() for t in ax.texts]
    assert "1" in texts and "2" in texts  # displacements numbered in order
    assert "red_chair_1\nchair 5 kg" in texts and "blue_trash_box_1\ntrash_box 1.5 kg" in texts
    assert "desk\ntable 15 kg" in texts and "start" in texts and "goal" in texts
    figure_text = " ".join(t.get_text() for t in fig.texts)
    assert "doorway" in figure_text and "solved" in figure_text and "cost 7.82" in figure_text
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {"chair", "trash box", "box", "table", "walk", "object at its new pose"} <= set(legend)


def test_labels_do_not_overlap_each_other_or_leave_the_axes(clutter, doorway, doorway_plan):
    for scene, plan in ((clutter, None), (doorway, doorway_plan)):
        fig = top_down_figure(scene, plan=plan)
        renderer = fig.canvas.get_renderer()
        ax = fig.axes[0]
        boxes = []
        for text in ax.texts:
            if text.get_zorder() == LABEL_ZORDER:
                text.update_bbox_position_size(renderer)
                boxes.append(text.get_bbox_patch().get_window_extent(renderer))
        assert len(boxes) == len(scene.movable) + 2
        for a, b in itertools.combinations(boxes, 2):
            assert not a.overlaps(b), (a, b)
        axes_box = ax.get_window_extent(renderer)
        for box in boxes:
            assert axes_box.x0 <= box.x0 and box.x1 <= axes_box.x1
            assert axes_box.y0 <= box.y0 and box.y1 <= axes_box.y1


def test_goal_without_heading_and_grasp_points(clutter, tmp_path):
    assert clutter.goal.yaw is None
    render_top_down(clutter, tmp_path / "c.png", grasps=True, title="Clutter")
    image = read_png(tmp_path / "c.png")
    assert image.shape[0] > 700  # a 10 x 8 m floor is taller than the 6 x 4 m one


def test_unsolved_plan_puts_its_reason_in_the_title(doorway, tmp_path):
    plan = Plan(
        status="unsolvable",
        reason="start and goal disconnected with every object removed",
        scene="doorway",
        domain="envmanip",
        strategy="task-graph",
        cost="distance",
        seed=0,
        metrics=Metrics(planning_time_s=0.1),
    )
    fig = top_down_figure(doorway, plan=plan)
    figure_text = " ".join(t.get_text() for t in fig.texts).replace("\n", " ")
    assert "unsolvable: start and goal disconnected" in figure_text
    render_top_down(doorway, tmp_path / "u.png", plan=plan)
    read_png(tmp_path / "u.png")


@pytest.mark.parametrize("suffix, magic", [(".pdf", b"%PDF"), (".svg", b"<?xml")])
def test_other_formats_by_suffix(doorway, tmp_path, suffix, magic):
    out = tmp_path / f"scene{suffix}"
    render_top_down(doorway, out)
    assert out.read_bytes().startswith(magic)


def test_unsupported_format_is_an_input_error_and_writes_nothing(doorway, tmp_path):
    with pytest.raises(InputError, match=r"unsupported image format '\.bmp'"):
        render_top_down(doorway, tmp_path / "scene.bmp")
    assert list(tmp_path.iterdir()) == []


def test_a_failing_render_leaves_no_file(doorway, tmp_path, monkeypatch):
    out = tmp_path / "scene.png"
    out.write_bytes(b"old figure")

    def broken_savefig(self, fname, **kwargs):
        with open(fname, "wb") as handle:
            handle.write(b"\x89PNG half")
        raise RuntimeError("renderer crashed")

    monkeypatch.setattr(Figure, "savefig", broken_savefig)
    with pytest.raises(RuntimeError, match="renderer crashed"):
        render_top_down(doorway, out)
    assert out.read_bytes() == b"old figure"
    assert list(tmp_path.iterdir()) == [out]
    with pytest.raises(RuntimeError):
        render_top_down(doorway, tmp_path / "new.png")
    assert not (tmp_path / "new.png").exists() and list(tmp_path.iterdir()) == [out]


def test_a_plan_for_another_scene_is_refused(doorway, doorway_plan, tmp_path):
    with pytest.raises(InputError, match="the plan is for scene 'clutter', not 'doorway'"):
        render_top_down(doorway, tmp_path / "x.png", plan=dataclasses.replace(doorway_plan, scene="clutter"))
    step = dataclasses.replace(doorway_plan.steps[3], object="ghost")
    steps = doorway_plan.steps[:3] + (step,) + doorway_plan.steps[4:]
    with pytest.raises(InputError, match="moves 'ghost'"):
        render_top_down(doorway, tmp_path / "x.png", plan=dataclasses.replace(doorway_plan, steps=steps))
    assert list(tmp_path.iterdir()) == []


def test_draw_scene_on_any_axes(clutter):
    fig = Figure(figsize=(5, 4))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 2, 1)
    handles = draw_scene(ax, clutter, labels=False, scale_bar=False)
    assert ax.get_xlim() == pytest.approx((-0.45, 10.45)) and ax.get_aspect() == 1.0
    assert [h.get_label() for h in handles][:4] == ["box", "chair", "table", "trash box"]
    assert {t.get_text() for t in ax.texts} - {""} == {"start", "goal"}  # "" are arrows


def test_type_colours_come_from_the_type_files(clutter):
    colours = {obj.type.name: obj.type.colour for obj in clutter.movable}
    assert colours["chair"] == "#d62728" and colours["trash_box"] == "#1f77b4"
    assert fallback_colour("sofa") == fallback_colour("sofa")


# --- 3-D ------------------------------------------------------------------------------------


def test_3d_view(doorway, doorway_plan, tmp_path):
    render_3d(doorway, tmp_path / "start.png", width=320, height=240)
    render_3d(doorway, tmp_path / "end.png", plan=doorway_plan, width=320, height=240)
    start, end = imread(tmp_path / "start.png"), imread(tmp_path / "end.png")
    assert start.shape[:2] == (240, 320)
    assert colours_of(start) > 20  # not a blank picture
    assert not np.array_equal(start, end)  # the chair, the trash box and the robot moved
    assert sorted(p.name for p in tmp_path.iterdir()) == ["end.png", "start.png"]
