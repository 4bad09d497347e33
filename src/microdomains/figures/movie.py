"""Supplementary movies 1-5: a colony over time from its stored snapshots.

Contract
--------
- :func:`write_movie` draws every snapshot of a trajectory file (one movie frame per stored
  frame, in order) with the agents' true outlines coloured by nematic orientation (period pi,
  colour wheel in the corner), the whole domain in view, and the time in the title.
- The format follows the extension of ``out``: ``.gif`` (Pillow, loops forever) or ``.mp4``
  (H.264 via imageio-ffmpeg). Written atomically; the code version and the source file are
  stored in the GIF comment / mp4 metadata.
- Frames are :data:`MOVIE_PIXELS` square (a multiple of 16, as H.264 needs).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

import numpy as np

from . import colony, style

#: default frames per second (Δt = 0.5 between snapshots -> 2 growth times per second)
DEFAULT_FPS = 4.0
#: movie frame side in pixels (multiple of 16 for H.264 macro blocks)
MOVIE_PIXELS = 480
_DPI = 100
FORMATS = (".gif", ".mp4")


def render_frames(traj, *, quiet: bool = True, title: str | None = None):
    """Yield one RGB uint8 image (MOVIE_PIXELS, MOVIE_PIXELS, 3) per snapshot of ``traj``."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from tqdm import tqdm

    P, w = float(traj.attrs["P"]), float(traj.attrs["width"])
    D = float(traj.attrs["domain"])
    a_d = float(traj.attrs["a_d"])
    head = title or rf"$\mathcal{{P}}={P:g}$, $a_\mathrm{{d}}={a_d:g}$, $D={D:g}$"
    side = MOVIE_PIXELS / _DPI
    with style.theme():
        fig = plt.figure(figsize=(side, side), dpi=_DPI)
        ax = fig.add_axes((0.02, 0.02, 0.96, 0.90))
        style.colour_wheel(fig, (0.80, 0.80, 0.17, 0.17), label=False)
        ttl = fig.text(0.03, 0.965, "", fontsize=9, va="center")
        from matplotlib.patches import Circle

        coll = None
        bar_done = False
        for k in tqdm(range(traj.n_frames), desc="movie", disable=quiet, file=None):
            f = traj.frame(k)
            if coll is not None:
                coll.remove()
            coll = colony.draw_colony(ax, f, P=P, width=w, extent=0.5 * D * 1.02,
                                      bar=None if bar_done else colony.nice_bar(D),
                                      linewidth=0.1, rasterized=False)
            if not bar_done:
                ax.add_patch(Circle((0, 0), 0.5 * D, fill=False, lw=0.5, ls="--",
                                    ec="#888888"))
                bar_done = True
            ttl.set_text(f"{head}    $t={traj.time[k]:.1f}$, $N={len(f['x'])}$")
            fig.canvas.draw()
            img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
            yield img
        plt.close(fig)


@contextlib.contextmanager
def _atomic_with_suffix(path: Path):
    """Like :func:`microdomains.provenance.atomic_path`, but the temporary file keeps the
    extension (imageio's FFMPEG writer picks the container from it)."""
    from ..provenance import check_writable

    path = check_writable(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def write_movie(traj_path: str | os.PathLike, out: str | os.PathLike, *,
                fps: float = DEFAULT_FPS, quiet: bool = True) -> Path:
    """Animate the trajectory ``traj_path`` into ``out`` (.gif or .mp4); returns ``out``.

    Raises
    ------
    FileNotFoundError : the trajectory does not exist (with the command that makes it)
    ValueError : unknown extension, fps <= 0, or an invalid trajectory
    """
    from ..provenance import code_version
    from ..trajectory import open_trajectory

    out = Path(out)
    ext = out.suffix.lower()
    if ext not in FORMATS:
        raise ValueError(f"movie output {str(out)!r} must end in one of {FORMATS}")
    if not fps > 0:
        raise ValueError(f"fps = {fps} must be > 0")
    traj_path = Path(traj_path)
    if not traj_path.exists():
        raise FileNotFoundError(
            f"movie needs the trajectory {traj_path}, which does not exist; make it with "
            f"`snakemake --cores 2 {traj_path}`"
        )
    traj = open_trajectory(traj_path)
    if traj.n_frames == 0:
        raise ValueError(f"trajectory {traj_path} has no snapshots; nothing to animate")
    comment = f"microdomains {code_version()} from {traj_path.name}"
    frames = render_frames(traj, quiet=quiet)
    with _atomic_with_suffix(out) as tmp:
        if ext == ".gif":
            import imageio.v3 as iio

            iio.imwrite(tmp, list(frames), extension=".gif", duration=1000.0 / fps, loop=0,
                        comment=comment)
        else:
            import imageio.v2 as iio2

            writer = iio2.get_writer(str(tmp), format="FFMPEG", fps=fps, codec="libx264",
                                     pixelformat="yuv420p", macro_block_size=16,
                                     output_params=["-metadata", f"comment={comment}"])
            try:
                for img in frames:
                    writer.append_data(img)
            finally:
                writer.close()
    return Path(out)
