"""Learning time on the thesis's jump workload: one class from 10 takes of 581 frames at 120 fps.

Usage: python benchmarks/bench_learn.py [--take FILE] [--repeat R]

The 10 takes are real 581-frame stretches of a 120 fps CMU take (default: CMU 01_01, forward jumps;
from ../shared/data, else the longest 120 fps sample), written as BVH files so that reading them is
real work. Printed, best of R runs each: the time to only parse the 10 takes, the time to learn the
class from the files (parse, map joints, features, key poses, model), and the difference. The thesis
took 1.771 s on a 2012 laptop; target here: learning at most 0.3 s beyond parsing.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from mocapclass import read_bvh, write_bvh
from mocapclass.library.pipeline import learn_class
from mocapclass.body.scene import Motion, Scene

ROOT = Path(__file__).resolve().parent.parent
SHARED_TAKE = ROOT.parent / "shared" / "data" / "cmu" / "cmu_01_01_forward_jumps_turn_around.bvh"
TAKES, FRAMES = 10, 581


def best(work, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        work()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    fallback = ROOT / "data" / "samples" / "xia_neutral_01_000.bvh"
    parser.add_argument("--take", type=Path, default=SHARED_TAKE if SHARED_TAKE.exists() else fallback)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    scene = read_bvh(args.take)
    frames = scene.motion.frame_count
    with tempfile.TemporaryDirectory() as folder:
        files = []
        for k in range(TAKES):
            # evenly spread starts; stretches overlap when the take is shorter than 10 x 581 frames
            start = 0 if frames <= FRAMES else round(k * (frames - FRAMES) / (TAKES - 1))
            values = scene.motion.values[start:start + FRAMES]
            files.append(str(Path(folder) / f"take{k}.bvh"))
            write_bvh(Scene(scene.skeleton, Motion(scene.motion.frame_time_s, values), files[-1]), files[-1])
        parse = best(lambda: [read_bvh(f) for f in files], args.repeat)
        model = None

        def learn():
            nonlocal model
            model, _ = learn_class("jump", files)

        learning = best(learn, args.repeat)
    print(f"take: {args.take.name}, {TAKES} x {min(FRAMES, frames)} frames at {1 / scene.motion.frame_time_s:.0f} fps")
    print(f"parse only:  {parse:.3f} s")
    print(f"learn:       {learning:.3f} s  ({model.length} key poses in the model; thesis: 1.771 s, 22 key poses)")
    print(f"beyond parse: {learning - parse:.3f} s (target <= 0.3 s)")


if __name__ == "__main__":
    main()
