"""Write tests/reference/aeon_minirocket.npz: aeon's MiniRocket fitted on the plain tracks of four
sample takes, its kernels and the features it computes, which tests/test_rocket.py checks
mocapclass.recognition.rocket's transform against (aeon itself is not installed with the project: it pins
numba and numpy below their current releases).

    python -m venv /tmp/aeon && /tmp/aeon/bin/pip install aeon==1.6.0 -e .
    /tmp/aeon/bin/python tests/reference/make_rocket_reference.py
"""

from pathlib import Path

import numpy as np
from aeon.transformations.collection.convolution_based import MiniRocket

from mocapclass.body.features import moving_span, plain_track
from mocapclass.library.pipeline import read_features
from mocapclass.recognition.rocket import resampled

HERE = Path(__file__).resolve().parent
TAKES = ["xia_neutral_01_000.bvh", "xia_neutral_16_000.bvh", "snu_wd2_WalkForwardFast00.bvh", "dataset-1_run_active_001.bvh"]


def main() -> None:
    tracks = []
    for name in TAKES:
        take = read_features(str(HERE.parent.parent / "data" / "samples" / name))
        tracks.append(plain_track(take, *moving_span(take.values)))
    series = np.stack([resampled(t) for t in tracks])
    rocket = MiniRocket(random_state=0).fit(series)
    counts, channels, dilations, bias_counts, biases = rocket.parameters
    np.savez_compressed(HERE / "aeon_minirocket.npz", takes=np.array(TAKES), series=series,
                        channel_counts=counts, channels=channels, dilations=dilations, bias_counts=bias_counts,
                        biases=biases, features=rocket.transform(series).astype(np.float32))


if __name__ == "__main__":
    main()
