"""`pidtune render` headless: small frames of the arm that are not blank, the ghost drawn where
the commanded pose differs, and the MP4 and GIF written and readable. Skipped, saying why, where
no offscreen OpenGL (EGL or OSMesa) exists."""

import json

import numpy as np
import pytest

from pidtune import cli
from pidtune.export import video

pytestmark = pytest.mark.skipif(video.gl_problem() is not None, reason=str(video.gl_problem()))


@pytest.fixture(scope="module")
def arm():
  from pidtune.robots import apple_arm

  return apple_arm.robot().load()


def test_a_frame_shows_the_arm_and_its_ghost(arm):
  panel = video.Panel(arm.model, 96, 64, apple=np.array([0.0, 0.625, 0.5]))
  try:
    home = arm.home_qpos.copy()
    plain = panel.render(home, home)
    moved = home.copy()
    moved[arm.qpos_adr[arm.index("J1")]] += 0.6
    ghosted = panel.render(home, moved)
  finally:
    panel.close()
  assert plain.shape == (64, 96, 3) and plain.dtype == np.uint8
  assert plain.std() > 10 and len(np.unique(plain.reshape(-1, 3), axis=0)) > 20  # not a blank frame
  changed = np.any(plain != ghosted, axis=-1).mean()
  assert 0.001 < changed < 0.5  # the ghost of the moved shoulder shows, the scene stays


def test_render_writes_a_video_and_a_gif(tmp_path, capsys):
  import imageio.v3 as iio

  mp4, gif = tmp_path / "m.mp4", tmp_path / "m.gif"
  assert cli.main(["render", "--gains", "J1=600,0.5,30", "--plant", "ideal", "--out", str(mp4), "--gif", str(gif),
                   "--width", "64", "--height", "48", "--fps", "2", "--gif-every", "1"]) == 0
  out = json.loads(capsys.readouterr().out)
  frames = iio.imread(gif, index=None)
  assert out["frames"] == len(frames) >= 10  # a 5.5 s motion at 2 frames per second
  assert frames.shape[1:3] == (48 + 144, 128)  # two panels side by side, the error strip under them
  assert all(f.std() > 10 for f in frames)
  assert out["tuned_reward"] > out["baseline_reward"]
  import imageio.v2 as iio2

  with iio2.get_reader(mp4) as reader:  # ffmpeg (imageio-ffmpeg) decodes what it encoded
    assert reader.count_frames() == out["frames"]
    assert reader.get_data(0).std() > 10


def test_render_refuses_an_odd_size_before_any_work(tmp_path, capsys):
  assert cli.main(["render", "--gains", "J1=600,0.5,30", "--gif", str(tmp_path / "m.gif"), "--width", "50"]) == 2
  assert "multiple of 16" in capsys.readouterr().err
  assert not (tmp_path / "m.gif").exists()


def test_geoms_in_a_hidden_group_are_drawn_as_in_group_0():
  """A published model's geoms in group 3 (hidden by MuJoCo's default options): the panel shows
  every group the model uses, so the frame equals the same model's with its geoms in group 0."""
  from pathlib import Path

  import mujoco

  xml = (Path(__file__).resolve().parents[1] / "robots" / "three_link" / "three_link.xml").read_text()
  img = []
  for group in ("0", "3"):
    m = mujoco.MjModel.from_xml_string(xml.replace('<geom type="capsule"', f'<geom group="{group}" type="capsule"'))
    assert set(m.geom_group) == {int(group)}
    panel = video.Panel(m, 64, 48)
    try:
      img.append(panel.render(m.key_qpos[0], m.key_qpos[0]))
    finally:
      panel.close()
  np.testing.assert_array_equal(img[1], img[0])
  assert (img[0].astype(int).sum(-1) > 60).mean() > 0.01  # the arm is there, not a black panel


def test_long_labels_wrap_inside_the_panel():
  """A six-joint arm's gain line, wider than the panel, wraps at spaces: every line's backing box
  ends inside the image, and the text takes several lines."""
  img = np.full((96, 160, 3), 128, np.uint8)
  text = " ".join(f"joint{k} 300/1.00/40.0" for k in range(6))
  out = video.label(img, ["tuned, reward -0.0123", text])
  black = np.all(out == 0, axis=-1)
  rows = np.flatnonzero(black.any(1))
  assert rows.max() >= 3 * video.LINE_PX  # the label, then at least three lines of gains
  assert not black[:, -1].any()  # nothing runs off the right edge


@pytest.mark.parametrize("flags, needle", [(["--target", "9"], "--target 9: task 'points' has targets 0..1"),
                                           (["--target", "0", "--robot", None], "--target is for a task's targets")])
def test_render_picks_a_tasks_target_or_says_why_not(flags, needle, tmp_path, capsys):
  """`--target N` renders a task's target N; out of the task's range, or on the thesis arm (whose
  motion is --apple), one line before any work."""
  from pathlib import Path

  robot = Path(__file__).resolve().parents[1] / "robots" / "three_link"
  task = ["--robot", str(robot / "three_link.toml"), "--task", str(robot / "points.toml"), "--gains", "pitch=60,1,2"]
  if None in flags:  # the thesis arm
    flags, task = flags[:2], ["--gains", "J1=60,0.5,5"]
  assert cli.main(["render", *task, "--plant", "ideal", "--gif", str(tmp_path / "m.gif"), *flags]) == 2
  err = capsys.readouterr().err.strip().splitlines()
  assert len(err) == 1 and needle in err[0], err
  assert not (tmp_path / "m.gif").exists()
