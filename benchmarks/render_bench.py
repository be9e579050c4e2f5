"""Benchmark of the renderer (issue 14): stereo pairs per second at 752x480 on one core, and the
front end's cost on rendered frames next to the real static EuRoC frames.

In one process with one compute thread (``vinkit.threads``):

1. rendering alone (ray casting + trilinear texturing, :meth:`Renderer.render`), the finished
   images (plus sensor noise and exposure, :meth:`RenderedSequence.image`), and with motion blur
   (5 poses per exposure), for stereo pairs along the V1_01 path in the default room scene;
2. ``render_dataset`` end to end for ``--seconds`` of 20 Hz stereo (PNG files written, encoding
   in a second thread), as real-time factor: a 60 s sequence renders faster than it plays when > 1;
3. the front end (``track_euroc``, IMU-aided) per stereo frame on that rendered sequence and on the
   95 real static frames of ``euroc_v101_start``.

    .venv/bin/python benchmarks/render_bench.py [--seconds 10] [--work /tmp/vinkit_render_bench]
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import time
from pathlib import Path

import numpy as np

from vinkit.datasets import load_euroc, shared_dir
from vinkit.render.sequence import RenderConfig, prepare, render_dataset
from vinkit.threads import limit_threads
from vinkit.vision.frontend import track_euroc


def _pairs_per_s(fn, n: int) -> float:
    fn(0)  # compile / cache load
    tic = time.perf_counter()
    for k in range(n):
        fn(k)
    return n / (time.perf_counter() - tic)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="rendered seconds for (2) and (3)")
    ap.add_argument("--work", default="/tmp/vinkit_render_bench", help="scratch folder (deleted first)")
    args = ap.parse_args()
    limit_threads(1)
    config = RenderConfig(trajectory="euroc_V1_01_easy", t_offset=20.0, duration=args.seconds)
    seq = prepare(config)
    n = min(100, len(seq.frame_t))

    def radiance(k: int) -> None:
        for c in (0, 1):
            seq.renderer.render(c, *seq.camera_pose(c, seq.frame_t[k]))

    def images(k: int) -> None:
        for c in (0, 1):
            seq.image(k, c)

    blurred = dataclasses.replace(seq, config=dataclasses.replace(config, blur=True))

    def images_blur(k: int) -> None:
        for c in (0, 1):
            blurred.image(k, c)

    print(f"752x480 stereo, V1_01 path, room scene ({len(seq.scene.quads)} rectangles), one thread:")
    print(f"   rendering alone:            {_pairs_per_s(radiance, n):5.1f} stereo pairs/s (target >= 20)")
    print(f"   finished images (noise):    {_pairs_per_s(images, n):5.1f} stereo pairs/s")
    print(f"   with motion blur (5 poses): {_pairs_per_s(images_blur, n // 4):5.1f} stereo pairs/s")
    work = Path(args.work)
    shutil.rmtree(work, ignore_errors=True)
    tic = time.perf_counter()
    summary = render_dataset(config, work)
    wall = time.perf_counter() - tic
    print(f"render_dataset {args.seconds:g} s (PNG files): {summary['frames'] / wall:.1f} pairs/s wall, "
          f"real-time factor {args.seconds / wall:.2f} (set-up included)")
    rendered = track_euroc(load_euroc(work, load_ground_truth=False))
    ms_r = float(np.median([f.ms for f in rendered.frames]))
    line = f"front end per stereo frame: rendered {ms_r:.1f} ms (median of {len(rendered.frames)})"
    real_dir = shared_dir() / "data" / "euroc_v101_start" if shared_dir() else None
    if real_dir is not None and real_dir.is_dir():
        real = track_euroc(load_euroc(real_dir, load_ground_truth=False))
        line += f", real static EuRoC frames {np.median([f.ms for f in real.frames]):.1f} ms"
    print(line)


if __name__ == "__main__":
    main()
