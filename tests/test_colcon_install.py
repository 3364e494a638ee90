"""The Jazzy path on a colcon-built install tree, not the editable venv: ``colcon build`` of the workspace into a
temporary directory, ``source install/setup.bash``, the installed share files, ``movrec install-models`` into the
packages' share/ (found through the ament index), then the installed executables replay a bag end to end from a
directory outside the checkout (so nothing is found through the source tree).

About 1.5 minutes on 2 cores (3.5 under the load of parallel developers), most of it the build: 52 s, of
which 33 s the interface package's rosidl generation and compilation.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
VENV = Path(sys.prefix)
MODELS = ROOT / 'ros2_ws' / 'models'

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(1800)]


def _load(name: str, path: Path):
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


def launch_checks():
    """tests/test_graph_launch_file.py: its parameter checks and setup.py reading, reused on the install tree."""
    return _load('movrec_test_graph_launch_file', ROOT / 'tests' / 'test_graph_launch_file.py')


def build_env(base: dict[str, str] | None = None) -> dict[str, str]:
    """The recipe of ros2_ws/setup.sh: the wheels' ament prefix is the venv (on ``base``: a test's ROS env)."""
    env = dict(os.environ if base is None else base)
    env.update(VIRTUAL_ENV=str(VENV), AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV),
               PATH=f'{VENV / "bin"}{os.pathsep}{env.get("PATH", "")}')
    env.pop('MOVREC_MODELS_DIR', None)
    return env


def in_install(procs, install: Path, command: str, cwd: Path, timeout: int) -> subprocess.CompletedProcess:
    """``source install/setup.bash`` then ``command`` in bash: a process group that dies with the test."""
    script = f'source {install}/setup.bash && {command}'
    return procs.run(['bash', '-c', script], timeout=timeout, cwd=cwd, env=build_env(procs.env))


@pytest.fixture(scope='module')
def install(tmp_path_factory, procs_module) -> Path:
    base = tmp_path_factory.mktemp('colcon')
    cmd = [str(VENV / 'bin' / 'colcon'), '--log-base', str(base / 'log'), 'build',
           '--base-paths', str(ROOT / 'src'), '--build-base', str(base / 'build'),
           '--install-base', str(base / 'install'), '--event-handlers', 'console_cohesion-', 'summary+',
           '--cmake-args', '-DBUILD_TESTING=OFF']
    done = procs_module.run(cmd, timeout=960, cwd=base, env=build_env(procs_module.env))
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return base / 'install'


def test_install_tree_holds_launch_config_executables_and_index(install):
    share = install / 'movrec_bringup' / 'share' / 'movrec_bringup'
    for rel in ('launch/recognition.launch.py', 'config/recognition.yaml'):
        assert (share / rel).read_text() == (ROOT / 'src' / 'movrec_bringup' / rel).read_text(), rel
    for setup_py in sorted((ROOT / 'src').glob('*/setup.py')):
        pkg = setup_py.parent.name
        assert (install / pkg / 'share' / 'ament_index' / 'resource_index' / 'packages' / pkg).is_file(), pkg
        assert (install / pkg / 'share' / pkg / 'package.xml').is_file(), pkg
        for exe in launch_checks().console_scripts(pkg):   # where ros2 run <pkg> <exe> looks
            path = install / pkg / 'lib' / pkg / exe
            assert path.is_file() and os.access(path, os.X_OK), path


def test_installed_launch_file_finds_its_installed_config(install, monkeypatch):
    from ament_index_python.packages import get_package_share_directory

    standin = _load('movrec_launch_standin', ROOT / 'tests' / 'graph_helpers' / 'launch_standin.py')
    checks = launch_checks()
    prefixes = [str(p) for p in sorted(install.iterdir()) if (p / 'share').is_dir()]
    monkeypatch.setenv('AMENT_PREFIX_PATH', os.pathsep.join([*prefixes, str(VENV)]))
    launch_file = Path(get_package_share_directory('movrec_bringup')) / 'launch' / 'recognition.launch.py'
    launch = standin.run_launch(launch_file, {'bag': str(ROOT / 'bags' / 'lasa_short'), 'rate': '10'},
                                get_package_share_directory)
    config = install / 'movrec_bringup' / 'share' / 'movrec_bringup' / 'config' / 'recognition.yaml'
    assert launch.nodes and all(n.parameter_files == [config] for n in launch.nodes)
    assert [p for n in launch.nodes for p in checks.problems(n)] == []


def test_installed_executables_replay_a_bag_with_models_from_the_share_directory(install, tmp_path, procs):
    if not all((MODELS / f'{k}_default.npz').is_file() for k in ('dmp', 'hmm')):
        pytest.skip('default models not trained (run bash ros2_ws/setup.sh)')
    movrec = install / 'movrec' / 'lib' / 'movrec' / 'movrec'
    # The documented step: train into share/ (the DMP, a few seconds), or copy models trained elsewhere (the HMM).
    done = in_install(procs, install, f'{movrec} install-models --recognizer dmp && '
                               f'{movrec} install-models --recognizer hmm --from {MODELS}', tmp_path, 300)
    assert done.returncode == 0, done.stdout + done.stderr
    for kind in ('dmp', 'hmm'):
        assert (install / f'{kind}_recognizer' / 'share' / f'{kind}_recognizer' / 'models' /
                f'{kind}_default.npz').is_file()

    # What the installed code resolves, from a directory outside the checkout.
    probe = ('import json, movrec, movement_ros; from movrec.launch.graph import graph_nodes, find_executable, '
             'default_params_file; from movement_ros.model_paths import default_model_path; '
             'print(json.dumps({"modules": [movrec.__file__, movement_ros.__file__], '
             '"exes": [find_executable(s)[0] for s in graph_nodes()], "params": str(default_params_file()), '
             '"models": [str(default_model_path(k)) for k in ("dmp", "hmm")]}))')
    done = in_install(procs, install, f'python3 -c {probe!r}', tmp_path, 60)
    assert done.returncode == 0, done.stderr
    where = json.loads(done.stdout.strip().splitlines()[-1])
    paths = [p for v in where.values() for p in ([v] if isinstance(v, str) else v)]
    assert all(Path(p).is_relative_to(install) for p in paths), where

    out = tmp_path / 'demo.json'
    done = in_install(procs, install, f'{movrec} demo --bag {ROOT / "bags" / "lasa_short"} --rate 10 --json {out} '
                                      '--verbose', tmp_path, 240)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    summary = json.loads(out.read_text())
    assert summary['segment_f1'] == 1.0 and summary['n_segments'] == summary['n_tags'] == 10
    for kind in ('dmp', 'hmm'):
        rec = summary['recognizers'][kind]
        # Through the graph the trajectories are the detector's segments, not the tags' spans: a letter at the
        # edge between two classes (the bag's Leaf_1: DMP 0.41 Leaf_2 with the segment's end on the tag's, 0.42
        # Leaf_1 with 0.07 s more) may go either way, so one letter of slack, never more.
        assert rec['n'] == 10 and rec['correct'] >= round(10 * rec['offline_accuracy']) - 1, (kind, rec)
        ready = [line for line in done.stdout.splitlines() if f'[{kind}_recognizer]' in line and 'ready' in line]
        assert ready and str(install / f'{kind}_recognizer' / 'share') in ready[0], ready
