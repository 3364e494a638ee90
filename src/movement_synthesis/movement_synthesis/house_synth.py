"""A folder tree of synthesised house recordings for autotag's tests, evaluation and benchmark.

Several cameras (a folder each), several people (bodies) per recording, long idle stretches
between letters: what a smart house's recordings look like, as far as
:mod:`movement_synthesis.synth` can make them. Cameras alternate between this project's
``Skeleton`` bags (Kinect v2) and the Azure Kinect driver's ``MarkerArray`` bags, where all
bodies of an instant share one message. The ground truth of every bag is ``truth.xml`` in its
directory (not ``tags.xml``: that is what autotag writes), one tag per letter, ``source``
saying the letter and the body (``lasa:<shape>:<demo>@body<N>``).

Movements other than letters (everyday movements) and camera placement are not synthesised
here; bags that have them are read the same way.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from movement_common.bags import SkeletonBagWriter, SkeletonFrame, write_marker_bag
from movement_common.layouts import AZURE_KINECT, KINECT_V2
from movement_common.tags import Tag, tags_to_xml
from movement_common.trajectory import Sample

from .synth import DEFAULT_START_NS, Person, SynthConfig, synthesize

TRUTH_FILE = 'truth.xml'


@dataclass
class HouseBag:
    path: Path
    camera: str
    truth: list[Tag]
    bodies: list[int]
    seconds: float


def house_recording(samples: Sequence[Sample], bodies: int, seed: int, idle_s: tuple[float, float],
                    start_ns: int = DEFAULT_START_NS, azure: bool = False,
                    ) -> tuple[list[list[SkeletonFrame]], list[Tag], float]:
    """Frames per instant (every body seen then) and truth tags: ``samples`` shared out between ``bodies`` people."""
    layout = AZURE_KINECT if azure else KINECT_V2
    rng = np.random.default_rng(seed)
    per_body: list[list[Sample]] = [list(samples[b::bodies]) for b in range(bodies)]
    frames: dict[int, list[SkeletonFrame]] = {}
    truth: list[Tag] = []
    end_ns = start_ns
    for b, mine in enumerate(per_body):
        if not mine:
            continue
        cfg = SynthConfig(start_ns=start_ns, pause_s=idle_s, lead_in_s=float(rng.uniform(*idle_s)) / 2,
                          person=replace(Person(), distance_m=2.0 + 0.6 * b), drop_p=0.0 if azure else 0.004)
        rec = synthesize(mine, layout, seed=seed * 31 + b, config=cfg, body_id=b + 1)
        for f in rec.frames:
            frames.setdefault(f.stamp_ns, []).append(f)
        truth += [replace(t, source=f'{t.source}@body{b + 1}') for t in rec.tags]
        end_ns = max(end_ns, rec.end_ns)
    instants = [frames[k] for k in sorted(frames)]
    return instants, sorted(truth, key=lambda t: t.start_s), (end_ns - start_ns) * 1e-9


def write_house_bag(path: Path, samples: Sequence[Sample], bodies: int, seed: int, idle_s: tuple[float, float],
                    azure: bool, storage: str = 'mcap') -> HouseBag:
    instants, truth, seconds = house_recording(samples, bodies, seed, idle_s, azure=azure)
    files = {TRUTH_FILE: tags_to_xml(truth)}
    if azure:
        write_marker_bag(path, instants, topic='/body_tracking_data', storage=storage, files=files)
    else:
        with SkeletonBagWriter(path, storage=storage, topic='/skeleton', overwrite=True) as w:
            for group in instants:
                for f in group:
                    w.write(f)
            for name, text in files.items():
                w.add_file(name, text)
    return HouseBag(path, path.parent.name, truth, list(range(1, bodies + 1)), seconds)


def write_house_tree(root: Path, samples: Sequence[Sample], cameras: int = 3, bags_per_camera: int = 2,
                     bodies: int = 2, idle_s: tuple[float, float] = (20.0, 60.0), seed: int = 0) -> list[HouseBag]:
    """``root/camera_NN/rec_MM`` bags sharing out ``samples``; odd cameras are Azure Kinect MarkerArray bags."""
    out = []
    n = cameras * bags_per_camera
    for k in range(n):
        cam, rec = divmod(k, bags_per_camera)
        mine = list(samples[k::n])
        if not mine:
            continue
        path = Path(root) / f'camera_{cam + 1:02d}' / f'rec_{rec + 1:02d}'
        path.parent.mkdir(parents=True, exist_ok=True)
        out.append(write_house_bag(path, mine, bodies, seed * 1000 + k, idle_s, azure=cam % 2 == 1,
                                   storage='sqlite3' if (cam == 0 and rec == 1) else 'mcap'))
    return out
