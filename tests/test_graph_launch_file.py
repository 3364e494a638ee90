"""The Jazzy launch file, evaluated with launch_ros's parameter rules (tests/launch_standin.py), against the nodes'
own parameter declarations: every value a node would receive must have the type the node declares (rclpy
refuses a mismatch at start-up: ``rate:=10`` is an INTEGER where a DOUBLE is declared) and lie in its range.

Nodes, their packages and their parameter tables are taken from the launch file and the code, never listed here.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import sys
import textwrap
from pathlib import Path

import pytest
import yaml
from rclpy.parameter import Parameter

ROOT = Path(__file__).resolve().parents[1]


def _standin():
    name = 'movrec_launch_standin'
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, ROOT / 'tests' / 'graph_helpers' / 'launch_standin.py')
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # before exec: its dataclasses look their module up
        spec.loader.exec_module(module)
    return sys.modules[name]


standin = _standin()
LaunchError, LaunchedNode, run_launch = standin.LaunchError, standin.LaunchedNode, standin.run_launch
BRINGUP = ROOT / 'src' / 'movrec_bringup'
LAUNCH = BRINGUP / 'launch' / 'recognition.launch.py'
CONFIG = BRINGUP / 'config' / 'recognition.yaml'
BAG = str(ROOT / 'bags' / 'lasa_short')
#: Parameters every rclpy node declares itself.
BUILTIN = {'use_sim_time': Parameter.Type.BOOL, 'start_type_description_service': Parameter.Type.BOOL}


def source_share(package: str) -> str:
    """FindPackageShare in the source tree: a package's launch/ and config/ are installed as they lie."""
    path = ROOT / 'src' / package
    assert (path / 'package.xml').is_file(), package
    return str(path)


def console_scripts(package: str) -> dict[str, str]:
    """``executable -> module:function`` from the package's setup.py."""
    tree = ast.parse((ROOT / 'src' / package / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values, strict=True):
                if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                    specs = [ast.literal_eval(e) for e in value.elts]
                    return {s.split('=')[0].strip(): s.split('=')[1].strip() for s in specs}
    return {}


def declared_parameters(node: LaunchedNode):
    """The Param table of the node's executable: ``PARAMS`` of its entry module, or of the module its entry point
    delegates to (the recognizers' thin entry modules call ``movement_ros.recognizer_node``)."""
    scripts = console_scripts(node.package)
    assert node.executable in scripts, f'{node.package} has no executable {node.executable} ({scripts})'
    module = importlib.import_module(scripts[node.executable].split(':')[0])
    if hasattr(module, 'PARAMS'):
        return module.PARAMS
    for value in vars(module).values():
        origin = getattr(value, '__module__', None)
        if callable(value) and origin and origin != module.__name__:
            params = getattr(importlib.import_module(origin), 'PARAMS', None)
            if params is not None:
                return params
    raise AssertionError(f'no parameter table found for {node.package}/{node.executable}')


def declared_type(param) -> Parameter.Type:
    if isinstance(param.default, Parameter.Type):
        return param.default
    return Parameter.Type.from_parameter_value(param.default)


def problems(node: LaunchedNode) -> list[str]:
    """What rclpy would refuse (type, range, choice) and what it would silently ignore in the node's own section."""
    table = {p.name: p for p in declared_parameters(node)}
    own = own_section_keys(node)
    out = []
    for name, value in node.parameters.items():
        if name in BUILTIN:
            want = BUILTIN[name]
        elif name in table:
            want = declared_type(table[name])
        else:
            if name in own:
                out.append(f'{node.name}: {name} is not declared by the node (typo?)')
            continue  # a wildcard section's parameter for other nodes: ignored by rclpy, as intended
        got = Parameter.Type.from_parameter_value(value)
        if got != want:
            out.append(f'{node.name}: {name}={value!r} is {got.name} where {want.name} is declared')
            continue
        p = table.get(name)
        if p is not None and p.range is not None and not isinstance(value, bool) and isinstance(value, (int, float)):
            if not p.range[0] <= value <= p.range[1]:
                out.append(f'{node.name}: {name}={value!r} outside {p.range}')
        if p is not None and p.choices and value not in p.choices:
            out.append(f'{node.name}: {name}={value!r} not one of {p.choices}')
    return out


def own_section_keys(node: LaunchedNode) -> set[str]:
    keys: set[str] = set()
    for path in node.parameter_files:
        for key, section in (yaml.safe_load(path.read_text()) or {}).items():
            if str(key).rstrip('/').split('/')[-1] == node.name:
                keys |= set((section or {}).get('ros__parameters', {}))
    return keys


ARGUMENT_SETS = [
    {'bag': BAG, 'rate': '10'},            # the README's command: an integer-looking rate
    {'bag': BAG, 'rate': '2.5', 'namespace': 'kitchen'},
    {'bag': BAG},
    {'mode': 'live'},
    {'mode': 'live', 'use_sim_time': 'true', 'namespace': '/house/hall'},
    {'bag': BAG, 'rate': '10', 'params_file': str(CONFIG)},
]


@pytest.mark.parametrize('arguments', ARGUMENT_SETS, ids=lambda a: ' '.join(f'{k}:={v}' for k, v in a.items()))
def test_every_parameter_has_the_declared_type_and_range(arguments):
    launch = run_launch(LAUNCH, arguments, source_share)
    assert launch.nodes
    assert [p for node in launch.nodes for p in problems(node)] == []


def test_replay_passes_bag_and_rate_as_the_source_declares_them():
    launch = run_launch(LAUNCH, {'bag': BAG, 'rate': '10'}, source_share)
    by_name = {n.name: n for n in launch.nodes}
    source = [n for n in launch.nodes if n.package == 'skeleton_source']
    assert len(source) == 1
    assert source[0].parameters['bags'] == [BAG]
    assert source[0].parameters['rate'] == 10.0 and isinstance(source[0].parameters['rate'], float)
    assert source[0].parameters['use_sim_time'] is False            # the clock source keeps the wall clock
    assert launch.shutdown_on_exit_of == [source[0].name]            # the end of the replay ends the run
    others = [n for n in by_name.values() if n is not source[0]]
    assert others and all(n.parameters['use_sim_time'] is True for n in others)


def test_a_bag_path_that_looks_like_another_yaml_type_stays_a_string():
    launch = run_launch(LAUNCH, {'bag': '2024', 'rate': '1'}, source_share)
    source = next(n for n in launch.nodes if n.package == 'skeleton_source')
    assert source.parameters['bags'] == ['2024']


def test_live_mode_has_no_replay_and_runs_on_the_wall_clock():
    launch = run_launch(LAUNCH, {'mode': 'live'}, source_share)
    assert launch.nodes and not [n for n in launch.nodes if n.package == 'skeleton_source']
    assert all(n.parameters['use_sim_time'] is False for n in launch.nodes)
    with pytest.raises(LaunchError, match='not one of'):
        run_launch(LAUNCH, {'mode': 'replay-ish'}, source_share)


def test_a_namespace_keeps_every_node_section_of_the_yaml():
    """rcl applies a ``node:`` section only in the root namespace; the YAML must still reach namespaced nodes."""
    cfg = yaml.safe_load(CONFIG.read_text())
    plain = run_launch(LAUNCH, {'bag': BAG}, source_share)
    spaced = run_launch(LAUNCH, {'bag': BAG, 'namespace': 'kitchen'}, source_share)
    assert [n.fqn for n in spaced.nodes] == [f'/kitchen/{n.name}' for n in plain.nodes]
    for a, b in zip(plain.nodes, spaced.nodes, strict=True):
        assert a.parameters == b.parameters, a.name
        section = [k for k in cfg if str(k).split('/')[-1] == a.name]
        assert section, f'{a.name} has no section in {CONFIG.name}'
        for key in section:
            for name, value in cfg[key]['ros__parameters'].items():
                if name not in ('bags', 'rate'):
                    assert b.parameters[name] == value, (a.name, name)


def test_every_launched_node_has_a_yaml_section_and_the_yaml_only_sets_declared_parameters():
    launch = run_launch(LAUNCH, {'bag': BAG}, source_share)
    for node in launch.nodes:
        assert own_section_keys(node), f'{node.name}: no section in the parameter file'
        assert [p for p in problems(node) if 'not declared' in p] == []


@pytest.mark.parametrize('mode', ['replay', 'live'])
@pytest.mark.parametrize('config', sorted((BRINGUP / 'config').glob('*.yaml')), ids=lambda p: p.name)
def test_every_installed_parameter_file_fits_the_nodes_in_a_namespace(config, mode):
    """Each YAML of config/ (all are installed) as params_file: values of the declared types, and every node
    section reaching its node under a namespace (a plain ``node:`` key would not)."""
    arguments = {'mode': mode, 'params_file': str(config), 'namespace': 'kitchen', 'bag': BAG}
    launch = run_launch(LAUNCH, arguments, source_share)
    assert [p for node in launch.nodes for p in problems(node)] == []
    doc = yaml.safe_load(config.read_text()) or {}
    for node in launch.nodes:
        for key, section in doc.items():
            if str(key).rstrip('/').split('/')[-1] != node.name:
                continue
            for name, value in (section or {}).get('ros__parameters', {}).items():
                if name not in ('bags', 'rate', 'use_sim_time'):   # the launch arguments override these
                    assert node.parameters.get(name) == value, f'{config.name} [{key}] {name} misses {node.fqn}'


OLD_STYLE = '''
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('bag'),
        DeclareLaunchArgument('rate', default_value='1.0'),
        Node(package='skeleton_source', executable='skeleton_source_node', name='skeleton_source',
             parameters=[{'bags': [LaunchConfiguration('bag')], 'rate': LaunchConfiguration('rate')}]),
    ])
'''


def test_the_checker_refuses_the_parameters_of_the_old_launch_file(tmp_path):
    """The launch file of before (issue 14): a list of substitutions becomes ONE string, rate:=10 an integer."""
    path = tmp_path / 'old.launch.py'
    path.write_text(textwrap.dedent(OLD_STYLE))
    launch = run_launch(path, {'bag': BAG, 'rate': '10'}, source_share)
    found = problems(launch.nodes[0])
    assert any('bags=' in p and 'STRING where STRING_ARRAY' in p for p in found), found
    assert any('rate=10 is INTEGER where DOUBLE' in p for p in found), found


def test_processing_nodes_respawn_and_a_node_that_cannot_start_ends_the_launch():
    from movement_ros.runner import START_FAILURE

    launch = run_launch(LAUNCH, {'bag': BAG}, source_share)
    processing = [n for n in launch.nodes if n.package != 'skeleton_source']
    assert {n.name for n in processing} == {'motion_detector', 'dmp_recognizer', 'hmm_recognizer', 'house_fusion'}
    assert all(n.respawn and n.respawn_delay and n.respawn_delay <= 2.0 for n in processing)
    source = next(n for n in launch.nodes if n.package == 'skeleton_source')
    assert not source.respawn                                   # a restarted replay would restart the bag
    assert sorted(launch.exit_handlers) == sorted(n.name for n in processing)
    for name, handler in launch.exit_handlers.items():
        ends = handler(standin.ProcessExited(None, f'{name}-1', START_FAILURE), None)
        shutdown = [e for e in ends or () if isinstance(e, standin.EmitEvent) and isinstance(e.event, standin.Shutdown)]
        assert shutdown and name in shutdown[0].event.reason, name
        assert handler(standin.ProcessExited(None, f'{name}-1', -9), None) is None   # killed: left to respawn
        assert handler(standin.ProcessExited(None, f'{name}-1', 1), None) is None    # crashed: left to respawn
    assert not any(n.respawn for n in run_launch(LAUNCH, {'bag': BAG, 'respawn': 'false'}, source_share).nodes)


def test_each_node_can_be_disabled():
    launch = run_launch(LAUNCH, {'bag': BAG, 'enable_hmm_recognizer': 'false', 'enable_skeleton_source': 'false'},
                        source_share)
    assert sorted(n.name for n in launch.nodes) == ['dmp_recognizer', 'house_fusion', 'motion_detector']
    assert 'hmm_recognizer' not in launch.exit_handlers and launch.shutdown_on_exit_of == []
    live = run_launch(LAUNCH, {'mode': 'live', 'enable_motion_detector': 'false'}, source_share)
    assert sorted(n.name for n in live.nodes) == ['dmp_recognizer', 'hmm_recognizer', 'house_fusion']


def test_the_ros4hri_bridge_is_optional():
    assert 'hri_bridge' not in {n.name for n in run_launch(LAUNCH, {'bag': BAG}, source_share).nodes}
    launch = run_launch(LAUNCH, {'bag': BAG, 'enable_hri_bridge': 'true'}, source_share)
    bridge = next(n for n in launch.nodes if n.name == 'hri_bridge')
    assert bridge.respawn and 'hri_bridge' in launch.exit_handlers and problems(bridge) == []
