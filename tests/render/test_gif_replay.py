"""The replay as an animated GIF (issue 12, item 4): PyBullet's headless camera over the same
timeline, frames that change as the plan plays, each captioned with its step; paper_lab's GIF
within 5 MB."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from PIL import Image

from envmanip_tamp.cli import main
from envmanip_tamp.render.gif_replay import MAX_FRAMES, frame_times, render_gif
from tests.conftest import SCENES

MAX_GIF_BYTES = 5_000_000
"""The issue's bound for paper_lab."""


def _frames(path) -> list[np.ndarray]:
    with Image.open(path) as gif:
        frames = []
        for k in range(gif.n_frames):
            gif.seek(k)
            frames.append(np.asarray(gif.convert("RGB"), dtype=np.int16))
    return frames


def test_frame_times_cover_the_plan_from_start_to_end_within_the_frame_budget():
    times = frame_times(500.0)
    assert (times[0], times[-1], len(times)) == (0.0, 500.0, MAX_FRAMES)
    assert len(frame_times(1.0)) >= 2 and list(frame_times(0.0)) == [0.0]


def test_a_short_plan_becomes_a_gif_whose_frames_change_as_it_plays(paper_lab, paper_lab_plan, tmp_path):
    first_steps = paper_lab_plan.steps[:3]  # walk, grasp and carry the box
    plan = dataclasses.replace(paper_lab_plan, steps=first_steps, displaced=(first_steps[2].object,))
    out = tmp_path / "carry.gif"
    render_gif(paper_lab, out, plan=plan, width=200, height=150)
    frames = _frames(out)
    assert len(frames) > 10 and frames[0].shape == (150, 200, 3)
    assert np.abs(frames[0] - frames[-1]).max() > 50  # the robot has moved and carries the box
    assert [p.name for p in tmp_path.iterdir()] == ["carry.gif"]


@pytest.mark.slow  # 200 frames of PyBullet's CPU renderer (about 30 s): .ci/run's second step
def test_paper_labs_gif_is_within_5_mb(tmp_path, capsys):
    out = tmp_path / "paper_lab.gif"
    plan = SCENES.parent / "tests" / "render" / "data" / "paper_lab_plan.json"
    assert main(["render", str(SCENES / "paper_lab.yaml"), "--plan", str(plan), "-o", str(out)]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out}"
    assert out.stat().st_size <= MAX_GIF_BYTES
    assert len(_frames(out)) == MAX_FRAMES
