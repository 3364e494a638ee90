"""Where a recognizer node finds its default model file, the ROS way first.

The default models are trained, not shipped (the DMP one is 1.6 MB), so they are found in this order:

1. ``$MOVREC_MODELS_DIR/<kind>_default.npz`` when that variable is set (tests, experiments);
2. ``share/<kind>_recognizer/models/<kind>_default.npz`` of the package found through the ament index
   (``ament_index_python.get_package_share_directory``, i.e. ``AMENT_PREFIX_PATH``): where
   ``movrec install-models`` (``ros2 run movrec movrec install-models``) writes them in a colcon install tree;
3. ``ros2_ws/models/<kind>_default.npz`` of the source checkout above this file or the working directory,
   where ``ros2_ws/setup.sh`` trains them for the editable venv.

4. the user cache, ``$MOVREC_CACHE_DIR`` or ``$XDG_CACHE_HOME/movrec/models`` (``~/.cache/movrec/models``):
   where a recognizer node started with ``auto_train: true`` trains its default model on first start when
   none of the above exists (an install tree on which ``movrec install-models`` never ran).

A node's ``model_path`` parameter overrides all of them.
"""

from __future__ import annotations

import os
from pathlib import Path

from movement_common.datasets import load_data
from movement_common.selection import check_training_set

MODELS_DIR_ENV = 'MOVREC_MODELS_DIR'
CACHE_DIR_ENV = 'MOVREC_CACHE_DIR'


def default_model_name(kind: str) -> str:
    return f'{kind}_default.npz'


def recognizer_package(kind: str) -> str:
    """The ament package that owns the ``kind`` recognizer and whose ``share/`` holds its default model."""
    return f'{kind}_recognizer'


def package_share(package: str) -> Path | None:
    """``share/<package>`` of an installed package found through the ament index (``AMENT_PREFIX_PATH``), as
    ``ros2 launch``/``ros2 run`` find it; None when the package is not indexed or there is no index."""
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(package))
    except (LookupError, ValueError, OSError):
        # PackageNotFoundError is a LookupError; no AMENT_PREFIX_PATH raises EnvironmentError (OSError).
        return None


def installed_models_dir(kind: str) -> Path | None:
    """``share/<kind>_recognizer/models`` of the package in the ament index, or None if it is not indexed."""
    share = package_share(recognizer_package(kind))
    return share / 'models' if share is not None else None


def source_tree_model(kind: str) -> Path | None:
    """``ros2_ws/models/<kind>_default.npz`` of the checkout above this file, else above the cwd (if it exists)."""
    name = default_model_name(kind)
    for base in (Path(__file__).resolve().parent, Path.cwd().resolve()):
        for d in (base, *base.parents):
            candidate = d / 'ros2_ws' / 'models' / name
            if candidate.is_file():
                return candidate
    return None


def user_cache_dir() -> Path:
    """Where models trained on first start go: ``$MOVREC_CACHE_DIR``, else ``$XDG_CACHE_HOME/movrec/models``,
    else ``~/.cache/movrec/models`` (the XDG base directory rules: a per-user cache, safe to delete)."""
    env = os.environ.get(CACHE_DIR_ENV)
    if env:
        return Path(env)
    xdg = os.environ.get('XDG_CACHE_HOME')
    return (Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / '.cache') / 'movrec' / 'models'


def auto_train_target(kind: str) -> Path:
    """Where a missing default model is trained: ``$MOVREC_MODELS_DIR`` when set (the only place looked at
    then), else the user cache."""
    env = os.environ.get(MODELS_DIR_ENV)
    return (Path(env) if env else user_cache_dir()) / default_model_name(kind)


def train_default_model(recognizer_cls, out: Path, log=None) -> Path:
    """Train the ``default`` configuration on the LASA training demonstrations (what ``ros2_ws/setup.sh`` and
    ``movrec install-models`` train) into ``out``, written atomically: a node killed while training, or two
    started at once, never leaves half a model file where the next start would read it."""
    samples = load_data('lasa', 'train')
    check_training_set(samples)
    rec = recognizer_cls('default')
    rec.fit_samples(samples, log=log)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f'{out.stem}.{os.getpid()}.part{out.suffix}')
    try:
        rec.save(tmp)
        tmp.replace(out)
    finally:
        tmp.unlink(missing_ok=True)
    return out


def model_candidates(kind: str) -> list[Path]:
    """Every place looked at, in order (see the module docstring)."""
    name = default_model_name(kind)
    env = os.environ.get(MODELS_DIR_ENV)
    if env:
        return [Path(env) / name]
    found: list[Path] = []
    share = installed_models_dir(kind)
    if share is not None:
        found.append(share / name)
    src = source_tree_model(kind)
    found.append(src if src is not None else Path.cwd() / 'ros2_ws' / 'models' / name)
    found.append(user_cache_dir() / name)
    return found


def default_model_path(kind: str) -> Path:
    """The first existing candidate; if none exists, the first one (so the error names where it belongs)."""
    candidates = model_candidates(kind)
    for c in candidates:
        if c.is_file():
            return c
    return candidates[0]
