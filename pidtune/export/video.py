"""`pidtune render`: a video of one motion, the baseline gains and the tuned gains side by side,
the commanded pose as a translucent ghost in each, and the tuned joints' tracking error plotted
under them with a cursor at the frame's time.

Offscreen rendering with `mujoco.Renderer`, which needs an OpenGL context without a screen: EGL
(`MUJOCO_GL=egl`, Mesa's libEGL on a CPU machine) or OSMesa (`MUJOCO_GL=osmesa`). MuJoCo reads
`MUJOCO_GL` when it is imported, so entry points set it (default egl) before importing it;
`gl_problem` says in one line what is missing when neither works. Files: imageio (MP4 through
imageio-ffmpeg's ffmpeg, GIF through Pillow)."""

from __future__ import annotations

import dataclasses

import os

import numpy as np

#: The ghost's colour (RGBA): a translucent blue over the arm.
GHOST_RGBA = (0.25, 0.65, 1.0, 0.3)
#: The apple marker: radius (m, a 70 mm apple) and colour.
APPLE_RADIUS, APPLE_RGBA = 0.035, (0.85, 0.1, 0.1, 1.0)


def choose_gl() -> None:
  """Sets `MUJOCO_GL=egl` unless the user chose a backend: call before MuJoCo is imported."""
  os.environ.setdefault("MUJOCO_GL", "egl")


def gl_problem() -> str | None:
  """None if an offscreen OpenGL context can be made, else a one-line reason and what to do."""
  import mujoco

  try:
    m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='.1'/></worldbody></mujoco>")
    with mujoco.Renderer(m, 8, 8) as r:
      r.update_scene(mujoco.MjData(m))
      r.render()
  except Exception as err:  # noqa: BLE001 (every backend fails in its own way)
    return (f"no offscreen OpenGL for rendering (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}: "
            f"{type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}); install Mesa's EGL "
            f"(Debian: libegl1 libgl1-mesa-dri) or OSMesa (libosmesa6) and set MUJOCO_GL=egl or osmesa")
  return None


def camera(model, focus=None):
  """A free camera from above and in front, aimed at the middle of the `focus` points `[K, 3]`
  (the target and the tool at home; default the model's centre), far enough to hold them all."""
  import mujoco

  cam = mujoco.MjvCamera()
  mujoco.mjv_defaultFreeCamera(model, cam)
  pts = np.atleast_2d(model.stat.center if focus is None else np.asarray(focus, np.float64))
  cam.lookat[:] = pts.mean(axis=0)
  cam.distance = max(1.0, 0.9 + 1.2 * float(np.ptp(pts, axis=0).max()))
  cam.azimuth, cam.elevation = -90.0, -50.0
  return cam


class Panel:
  """Renders one arm's state with the ghost of the commanded pose and an apple marker."""

  def __init__(self, model, width: int, height: int, apple=None, focus=None):
    import mujoco

    import copy

    self.m = model = copy.copy(model)  # brighter than the MJCF's lights for a small video; the
    model.vis.headlight.ambient[:] = 0.45  # simulator's model is left as it is
    model.vis.headlight.diffuse[:] = 0.6
    self.r = mujoco.Renderer(model, height, width)
    self.d, self.ghost = mujoco.MjData(model), mujoco.MjData(model)
    self.cam, self.opt, self.pert = camera(model, focus), mujoco.MjvOption(), mujoco.MjvPerturb()
    # every geom group the model uses (MuJoCo shows groups 0-2 by default; published models often
    # put their meshes in group 2 or 3, their collision geoms in another)
    self.opt.geomgroup[:] = 0
    self.opt.geomgroup[np.unique(model.geom_group).clip(0, len(self.opt.geomgroup) - 1)] = 1
    self.apple = None if apple is None or not np.all(np.isfinite(apple)) else np.asarray(apple, np.float64)

  def render(self, qpos, qpos_cmd) -> np.ndarray:
    """`[H, W, 3]` uint8 of the arm at `qpos` `[nq]` with the ghost at `qpos_cmd` `[nq]`."""
    import mujoco

    self.d.qpos[:], self.ghost.qpos[:] = qpos, qpos_cmd
    mujoco.mj_kinematics(self.m, self.d)
    mujoco.mj_kinematics(self.m, self.ghost)
    scn = self.r.scene
    self.r.update_scene(self.d, self.cam, self.opt)
    n0 = scn.ngeom
    mujoco.mjv_addGeoms(self.m, self.ghost, self.opt, self.pert, mujoco.mjtCatBit.mjCAT_DYNAMIC, scn)
    for i in range(n0, scn.ngeom):
      scn.geoms[i].rgba[:] = GHOST_RGBA
    if self.apple is not None and scn.ngeom < scn.maxgeom:
      mujoco.mjv_initGeom(scn.geoms[scn.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE, np.full(3, APPLE_RADIUS),
                          self.apple, np.eye(3).ravel(), np.array(APPLE_RGBA, np.float32))
      scn.ngeom += 1
    return self.r.render()

  def close(self) -> None:
    self.r.close()


def error_strip(t, err_base, err_tuned, joints, width: int, height: int, title: str):
  """The error plot under the panels: `(image [H, W, 3] uint8, x_pixel(t) function)`; |e| of each
  tuned joint, baseline dashed and tuned solid, on a log scale (the tuned error is orders of
  magnitude below the baseline's)."""
  from matplotlib.backends.backend_agg import FigureCanvasAgg
  from matplotlib.figure import Figure

  dpi = 100
  fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
  canvas = FigureCanvasAgg(fig)
  ax = fig.add_axes((0.08, 0.2, 0.76, 0.68))
  floor = 1e-6
  for a, j in enumerate(joints):  # one legend entry per joint (its colour), two for the styles
    line, = ax.plot(t, np.maximum(err_base[:, a], floor), "--", lw=1)
    ax.plot(t, np.maximum(err_tuned[:, a], floor), "-", lw=1.2, color=line.get_color(), label=j)
  ax.plot([], [], "k--", lw=1, label="baseline")
  ax.plot([], [], "k-", lw=1.2, label="tuned")
  ax.set_yscale("log")
  ax.set_xlim(t[0], t[-1])
  ax.set_xlabel("time (s)", fontsize=7, labelpad=1)
  ax.set_ylabel("|q* - q| (rad)", fontsize=7)
  ax.tick_params(labelsize=6, pad=1)
  ax.set_title(title, fontsize=7, pad=2)
  rows = max(1, int(0.68 * height / 11))  # legend rows that fit the axes' height at 6 pt
  ax.legend(fontsize=6, loc="center left", bbox_to_anchor=(1.0, 0.5), frameon=False, handlelength=1.8,
            ncol=-(-(len(joints) + 2) // rows), columnspacing=0.8)
  canvas.draw()
  img = np.asarray(canvas.buffer_rgba())[..., :3].copy()
  x0, x1 = ax.transData.transform([(t[0], 1.0), (t[-1], 1.0)])[:, 0]
  y_top, y_bottom = ax.get_window_extent().y1, ax.get_window_extent().y0
  rows = (int(height - y_top), int(height - y_bottom))

  def x_pixel(time):
    return int(round(x0 + (x1 - x0) * (time - t[0]) / max(t[-1] - t[0], 1e-9))), rows

  return img, x_pixel


#: Pillow's default bitmap font: about this many pixels a character, and a line.
CHAR_PX, LINE_PX = 6, 13


def label(img: np.ndarray, lines) -> np.ndarray:
  """`img` with the text `lines` written in its top-left corner (Pillow's default font), each line
  wrapped at spaces to the image's width (a six-joint arm's gains do not fit one line)."""
  import textwrap

  from PIL import Image, ImageDraw

  im = Image.fromarray(img)
  draw = ImageDraw.Draw(im)
  width = max(8, (img.shape[1] - 8) // CHAR_PX)
  lines = [part for text in lines for part in textwrap.wrap(text, width) or [""]]
  for i, text in enumerate(lines):
    draw.rectangle((0, LINE_PX * i, CHAR_PX * len(text) + 8, LINE_PX * (i + 1)), fill=(0, 0, 0))
    draw.text((4, LINE_PX * i + 1), text, fill=(255, 255, 255))
  return np.asarray(im)


@dataclasses.dataclass(frozen=True)
class Motion:
  """One motion as the video shows it: `t` `[T]` s; the baseline's and the tuned gains' `qpos`
  `[T, nq]` and the commanded pose's (`cmd`, the ghost); their tracked joints' errors `err_*` `[T,
  J]` (|q* - q|) over `joints`; each panel's `labels` (two lines each); the strip's `title`."""

  t: np.ndarray
  qpos_base: np.ndarray
  qpos_tuned: np.ndarray
  cmd: np.ndarray
  err_base: np.ndarray
  err_tuned: np.ndarray
  joints: tuple
  labels: tuple
  title: str = ""


@dataclasses.dataclass(frozen=True)
class View:
  """How the video looks: panels of `width` x `height` pixels, `fps` frames per second, `speed`
  motion seconds per video second; `apple` the point marked (or None), `focus` `[K, 3]` points the
  camera keeps in view (the whole arm's reach when None)."""

  width: int = 320
  height: int = 240
  fps: float = 25.0
  speed: float = 1.0
  apple: object = None
  focus: object = None


def frames(model, m: Motion, view: View = View()):
  """Yields the video's frames `[H, W, 3]` uint8: the baseline and tuned panels side by side,
  the error strip under them; one frame every `view.speed / view.fps` s of the motion."""
  t, width, height = m.t, view.width, view.height
  strip_h = max(144, (height // 2) // 16 * 16)
  strip, x_pixel = error_strip(t, m.err_base, m.err_tuned, m.joints, 2 * width, strip_h, m.title)
  panels = [Panel(model, width, height, view.apple, view.focus), Panel(model, width, height, view.apple, view.focus)]
  try:
    for time in np.arange(t[0], t[-1] + 1e-9, view.speed / view.fps):
      k = int(np.searchsorted(t, time - 1e-12).clip(0, len(t) - 1))
      left = label(panels[0].render(m.qpos_base[k], m.cmd[k]), m.labels[0])
      right = label(panels[1].render(m.qpos_tuned[k], m.cmd[k]), m.labels[1])
      s = strip.copy()
      x, (r0, r1) = x_pixel(t[k])
      s[r0:r1, max(x - 1, 0):x + 1] = (220, 30, 30)
      yield np.concatenate([np.concatenate([left, right], axis=1), s], axis=0)
  finally:
    for p in panels:
      p.close()


def write(frames_iter, mp4=None, gif=None, fps: float = 25.0, gif_every: int = 2) -> int:
  """Writes the frames to `mp4` (H.264 through imageio-ffmpeg) and/or `gif` (every `gif_every`-th
  frame, looping); returns the number of frames. The caller makes the paths atomic."""
  import warnings

  import imageio.v2 as iio2
  import imageio.v3 as iio

  # imageio-ffmpeg starts ffmpeg with fork+exec; the child only execs, so JAX's threads are safe
  warnings.filterwarnings("ignore", message="os.fork", category=RuntimeWarning)
  writer = iio2.get_writer(mp4, fps=fps, codec="libx264", quality=7, macro_block_size=16,
                           ffmpeg_log_level="error") if mp4 else None
  kept, n = [], 0
  try:
    for i, f in enumerate(frames_iter):
      n += 1
      if writer is not None:
        writer.append_data(f)
      if gif and i % gif_every == 0:
        kept.append(f)
  finally:
    if writer is not None:
      writer.close()
  if gif:
    iio.imwrite(gif, np.stack(kept), extension=".gif", duration=1000.0 * gif_every / fps, loop=0)
  return n
