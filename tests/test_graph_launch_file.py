"""The Jazzy launch file cannot run here (no ``launch``); check what can be checked without it."""

import ast
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / 'ros2_ws' / 'launch' / 'recognition.launch.py'
CONFIG = ROOT / 'ros2_ws' / 'config' / 'recognition.yaml'


def _setup_scripts(package: str) -> str:
    return (ROOT / 'src' / package / 'setup.py').read_text()


def test_launch_file_names_existing_executables_and_config():
    tree = ast.parse(LAUNCH.read_text())
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, 'id', '') == 'Node']
    assert len(calls) == 4
    for call in calls:
        kw = {k.arg: k.value.value for k in call.keywords if isinstance(k.value, ast.Constant)}
        assert f"'{kw['executable']} = " in _setup_scripts(kw['package']), kw
        assert kw['name'] in yaml.safe_load(CONFIG.read_text()), kw['name']


def test_config_sections_match_node_parameters():
    from motion_detector.node import PARAMS as MD
    from movement_ros.recognizer_node import PARAMS as REC
    from skeleton_source.node import PARAMS as SRC

    cfg = yaml.safe_load(CONFIG.read_text())
    for node, params in (('motion_detector', MD), ('dmp_recognizer', REC), ('hmm_recognizer', REC),
                         ('skeleton_source', SRC)):
        known = {p.name for p in params} | {'use_sim_time'}
        assert set(cfg[node]['ros__parameters']) <= known, (node, set(cfg[node]['ros__parameters']) - known)
