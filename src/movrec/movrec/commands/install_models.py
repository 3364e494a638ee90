"""``movrec install-models``: put the default models where the recognizer nodes of an install tree find them.

The default models are trained, not shipped (the DMP one is 1.6 MB), and after ``colcon build`` nothing has
trained them yet. On a Jazzy machine, after ``source install/setup.bash``::

    ros2 run movrec movrec install-models            # trains both on the LASA training demos (~30 s)
    ros2 run movrec movrec install-models --from DIR # or copies <kind>_default.npz files trained elsewhere

They land in ``share/<kind>_recognizer/models/`` of the package found through the ament index, the place
:mod:`movement_ros.model_paths` looks first after ``$MOVREC_MODELS_DIR``; ``--dir`` writes elsewhere (then point
``MOVREC_MODELS_DIR`` or the nodes' ``model_path`` there). The training is the one of ``ros2_ws/setup.sh``:
``movrec train --config default --data lasa --split train``.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from movement_common.model_io import load_model
from movement_ros.model_paths import default_model_name, installed_models_dir, recognizer_package

from ..errors import CommandError
from .train import train

#: The recognizers that run as nodes, each with a default model in its package's share/.
NODE_RECOGNIZERS = ('dmp', 'hmm')


def register(sub) -> None:
    p = sub.add_parser('install-models', help='train (or copy) the default models into the install tree',
                       description='Train the default DMP and HMM models on the LASA training demonstrations (or '
                                   'copy them with --from) into share/<kind>_recognizer/models of the packages '
                                   'found through the ament index, where the recognizer nodes look for them.')
    p.add_argument('--recognizer', action='append', choices=NODE_RECOGNIZERS, metavar='KIND',
                   help='dmp or hmm (repeat; default both)')
    p.add_argument('--from', dest='source', metavar='DIR',
                   help='copy DIR/<kind>_default.npz (checked) instead of training')
    p.add_argument('--dir', metavar='DIR', help='write into DIR instead of the packages\' share/ directories')
    p.set_defaults(func=run)


def target_dir(kind: str, directory: str | None) -> Path:
    if directory:
        return Path(directory)
    share = installed_models_dir(kind)
    if share is None:
        raise CommandError(f'package {recognizer_package(kind)} is not in the ament index (AMENT_PREFIX_PATH): '
                           'source install/setup.bash first, or give --dir')
    return share


def run(args: argparse.Namespace) -> int:
    for kind in args.recognizer or NODE_RECOGNIZERS:
        out_dir = target_dir(kind, args.dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        out = out_dir / default_model_name(kind)
        if args.source:
            src = Path(args.source) / default_model_name(kind)
            model = load_model(src)  # refuses a missing, foreign or broken file with a clear message
            if model.kind != kind:
                raise CommandError(f'{src}: holds a {model.kind!r} model, not {kind!r}')
            tmp = out.with_name(out.name + '.part')
            shutil.copyfile(src, tmp)
            tmp.replace(out)
            print(f'copied {src} -> {out}', flush=True)
        else:
            train(kind, 'default', 'lasa', 'train', out)
    return 0
