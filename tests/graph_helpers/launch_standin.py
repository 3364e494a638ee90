"""A stand-in of the ``launch`` / ``launch_ros`` API, enough to evaluate a Python launch file as ``ros2 launch`` does.

launch and launch_ros are not on PyPI and not in Debian 12, so the launch file cannot run here. This module
installs fake ``launch``, ``launch.*``, ``launch_ros`` and ``launch_ros.*`` modules in ``sys.modules``, loads a
launch file, executes its description with given ``name:=value`` arguments and returns the nodes it would start
with the parameter values each node would receive. Parameter values follow launch_ros's documented rules
(``launch_ros.utilities.normalize_parameters`` / ``evaluate_parameters`` and
``launch_ros.parameter_descriptions.ParameterValue``, launch's ``type_utils.coerce_to_type``):

- a bare substitution is performed and read with ``yaml.safe_load``: ``rate:=10`` gives the integer 10;
- a list whose items are substitutions or strings (at least one substitution) is concatenated into ONE string
  (then read as YAML); a list of lists gives a list, each inner list one item read as YAML;
- a list of plain values keeps its type (ints and floats mixed become floats);
- ``ParameterValue(value, value_type=T)`` coerces the performed string: float and int with ``T(s)``, bool and
  lists with YAML, str as is;
- a parameter file applies its sections whose key matches the node's fully qualified name as rcl does
  (``/**`` any namespace, ``*`` one token, a key without leading ``/`` is rooted), later sources override earlier.

Only what the project's launch files use is modelled; anything else raises, so a launch file that starts to use
more fails this test loudly instead of being half-checked.
"""

from __future__ import annotations

import importlib.util
import math
import os
import re
import sys
import types
import typing
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml


class LaunchError(Exception):
    """What ``ros2 launch`` would report before or while starting the nodes."""


# --- substitutions ----------------------------------------------------------------------------------------------
class Context:
    def __init__(self, find_share: Callable[[str], str]):
        self.launch_configurations: dict[str, str] = {}
        self.find_share = find_share


class Substitution:
    def perform(self, context: Context) -> str:  # pragma: no cover - overridden
        raise NotImplementedError


class TextSubstitution(Substitution):
    def __init__(self, *, text: str):
        self.text = text

    def perform(self, context: Context) -> str:
        return self.text


class LaunchConfiguration(Substitution):
    def __init__(self, variable_name, default=None):
        self.name = variable_name
        self.default = None if default is None else normalize(default)

    def perform(self, context: Context) -> str:
        name = perform(context, normalize(self.name))
        if name in context.launch_configurations:
            return context.launch_configurations[name]
        if self.default is not None:
            return perform(context, self.default)
        raise LaunchError(f"launch configuration '{name}' does not exist")


class PythonExpression(Substitution):
    def __init__(self, expression):
        self.expression = normalize(expression)

    def perform(self, context: Context) -> str:
        return str(eval(perform(context, self.expression), {'math': math}))  # as launch does (python_modules=math)


class PathJoinSubstitution(Substitution):
    def __init__(self, substitutions):
        self.parts = [normalize(s) for s in substitutions]

    def perform(self, context: Context) -> str:
        return os.path.join(*(perform(context, p) for p in self.parts))


class FindPackageShare(Substitution):
    def __init__(self, package):
        self.package = normalize(package)

    def perform(self, context: Context) -> str:
        return context.find_share(perform(context, self.package))


def normalize(value) -> list[Substitution]:
    """launch.utilities.normalize_to_list_of_substitutions."""
    if isinstance(value, str):
        return [TextSubstitution(text=value)]
    if isinstance(value, Substitution):
        return [value]
    if isinstance(value, Iterable):
        out: list[Substitution] = []
        for v in value:
            if isinstance(v, str):
                out.append(TextSubstitution(text=v))
            elif isinstance(v, Substitution):
                out.append(v)
            else:
                raise TypeError(f'not a substitution: {v!r}')
        return out
    raise TypeError(f'not a substitution: {value!r}')


def perform(context: Context, subs: Sequence[Substitution]) -> str:
    return ''.join(s.perform(context) for s in subs)


def _is_substitution(x) -> bool:
    """launch.utilities.type_utils.is_substitution."""
    return isinstance(x, Substitution) or (
        isinstance(x, Iterable) and not isinstance(x, (str, bytes)) and len(x) > 0
        and all(isinstance(i, (Substitution, str)) for i in x) and any(isinstance(i, Substitution) for i in x))


# --- parameters (launch_ros) ----------------------------------------------------------------------------------
class ParameterValue:
    def __init__(self, value, *, value_type=None):
        if isinstance(value, (int, float, bool, str)):
            self.value = value
        elif _is_substitution(value):
            self.value = normalize(value)
        else:
            raise TypeError(f'ParameterValue of {value!r} is not modelled')
        self.value_type = value_type

    def evaluate(self, context: Context):
        if not isinstance(self.value, list):
            return self.value
        return coerce_to_type(perform(context, self.value), self.value_type)


class ParameterFile:
    def __init__(self, param_file, *, allow_substs=False):
        if allow_substs:
            raise LaunchError('ParameterFile(allow_substs=True) is not modelled')
        self.param_file = normalize(str(param_file) if isinstance(param_file, os.PathLike) else param_file)


def coerce_to_type(value: str, data_type):
    """launch.utilities.type_utils.coerce_to_type (can_be_str=False)."""
    if data_type is None:
        return _yaml_value(value)
    is_list = typing.get_origin(data_type) is list
    scalar = typing.get_args(data_type)[0] if is_list else data_type
    if is_list:
        out = yaml.safe_load(value)
        if not isinstance(out, list) or not all(isinstance(x, scalar) for x in out):
            raise LaunchError(f"Cannot convert value '{value}' to a list of '{scalar}'")
        return out
    if scalar is str:
        return value
    if scalar in (int, float):
        try:
            return scalar(value)
        except ValueError:
            raise LaunchError(f"Cannot convert value '{value}' to '{scalar.__name__}'") from None
    out = yaml.safe_load(value)
    if not isinstance(out, bool):
        raise LaunchError(f"Cannot convert value '{value}' to 'bool'")
    return out


def _yaml_value(text: str):
    value = yaml.safe_load(text if text else "''")
    if isinstance(value, (bool, int, float, str, bytes)):
        return value
    if isinstance(value, list) and value and all(type(v) is type(value[0]) for v in value) \
            and type(value[0]) in (bool, int, float, str):
        return list(value)
    raise LaunchError(f'{text!r}: not a parameter value (YAML gives {type(value).__name__})')


def _normalize_array(value: Sequence):
    """launch_ros.utilities.normalize_parameters._normalize_parameter_array_value."""
    kinds = set()
    for v in value:
        if isinstance(v, Substitution):
            kinds.add(Substitution)
        elif isinstance(v, str):
            kinds.add(str)
        elif isinstance(v, bool):
            kinds.add(bool)
        elif isinstance(v, int):
            kinds.add(int)
        elif isinstance(v, float):
            kinds.add(float)
        elif isinstance(v, Sequence):
            kinds.add(tuple)
        else:
            raise TypeError(f'parameter list item {v!r}')
    if kinds == {int}:
        return ('plain', [int(v) for v in value])
    if kinds in ({float}, {int, float}):
        return ('plain', [float(v) for v in value])
    if Substitution in kinds and kinds <= {str, Substitution, tuple}:
        return ('one string', normalize(value))  # concatenated: the documented pitfall
    if kinds == {bool}:
        return ('plain', [bool(v) for v in value])
    items = [normalize(yaml.dump(v)) if isinstance(v, (float, int, bool, str)) else normalize(v) for v in value]
    return ('items', items)


def evaluate_parameter_dict(context: Context, params: Mapping, prefix: str = '') -> dict[str, Any]:
    """normalize_parameter_dict + evaluate_parameter_dict of launch_ros, in one pass."""
    out: dict[str, Any] = {}
    for key, value in params.items():
        name = prefix + perform(context, normalize(key))
        if isinstance(value, Mapping):
            out.update(evaluate_parameter_dict(context, value, name + '.'))
        elif isinstance(value, ParameterValue):
            out[name] = value.evaluate(context)
        elif isinstance(value, str):
            out[name] = _yaml_value(yaml.dump(value))
        elif isinstance(value, Substitution):
            out[name] = _yaml_value(perform(context, [value]))
        elif isinstance(value, (bool, int, float, bytes)):
            out[name] = value
        elif isinstance(value, Sequence):
            kind, norm = _normalize_array(value)
            if kind == 'plain':
                out[name] = norm
            elif kind == 'one string':
                out[name] = _yaml_value(perform(context, norm))
            else:
                items = [yaml.safe_load(perform(context, item)) for item in norm]
                if not items or any(type(i) is not type(items[0]) for i in items) \
                        or type(items[0]) not in (bool, int, float, str):
                    raise LaunchError(f'{name}: expected a non-empty sequence with items of uniform type, got {items}')
                out[name] = items
        else:
            raise LaunchError(f'unexpected type for parameter {name}: {value!r}')
    return out


def _key_matches(key: str, fqn: str) -> bool:
    """rcl's node-name matching of a parameter-file section."""
    key = key if key.startswith('/') else '/' + key
    pattern = ''.join('.*' if tok == '**' else '[^/]*' if tok == '*' else re.escape(tok)
                      for tok in re.split(r'(\*\*|\*)', key))
    pattern = pattern.replace('/.*', '(/.*)?') if key.startswith('/**') else pattern
    return re.fullmatch(pattern, fqn) is not None


def _flatten(d: Mapping, prefix: str = '') -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, Mapping):
            out.update(_flatten(v, f'{prefix}{k}.'))
        else:
            out[f'{prefix}{k}'] = v
    return out


def parameters_from_file(path: Path, fqn: str) -> dict[str, Any]:
    if not path.is_file():
        raise LaunchError(f'{path}: parameter file not found')
    doc = yaml.safe_load(path.read_text()) or {}
    out: dict[str, Any] = {}
    for key, section in doc.items():
        if _key_matches(str(key), fqn):
            out.update(_flatten((section or {}).get('ros__parameters', {})))
    return out


# --- conditions and actions -----------------------------------------------------------------------------------
class LaunchConfigurationEquals:
    def __init__(self, launch_configuration_name: str, expected_value):
        self.name, self.expected = launch_configuration_name, expected_value

    def evaluate(self, context: Context) -> bool:
        value = context.launch_configurations.get(self.name)
        expected = perform(context, normalize(self.expected)) if self.expected is not None else None
        return value == expected


class IfCondition:
    negate = False

    def __init__(self, predicate_expression):
        self.predicate = normalize(predicate_expression)

    def evaluate(self, context: Context) -> bool:
        text = perform(context, self.predicate).strip().lower()
        if text not in ('true', '1', 'false', '0'):
            raise LaunchError(f'condition expression {text!r} is not true/false/1/0')
        return (text in ('true', '1')) != self.negate


class UnlessCondition(IfCondition):
    negate = True


class Action:
    def __init__(self, *args, condition=None, **kwargs):
        self.args, self.kwargs, self.condition = args, kwargs, condition


class DeclareLaunchArgument(Action):
    def __init__(self, name, *, default_value=None, description='', choices=None, condition=None, **kwargs):
        super().__init__(condition=condition, **kwargs)
        self.name, self.description, self.choices = name, description, choices
        self.default = None if default_value is None else normalize(default_value)


class Node(Action):
    def __init__(self, *, package, executable, name=None, namespace='', parameters=(), remappings=(),
                 arguments=(), ros_arguments=(), condition=None, output=None, emulate_tty=False,
                 respawn=False, respawn_delay=None, exec_name=None, **unknown):
        if unknown:
            raise LaunchError(f'Node arguments not modelled: {sorted(unknown)}')
        super().__init__(condition=condition)
        self.respawn, self.respawn_delay = respawn, respawn_delay
        self.package, self.executable, self.name, self.namespace = package, executable, name, namespace
        self.parameters, self.remappings = list(parameters or ()), list(remappings or ())
        self.arguments, self.ros_arguments = list(arguments or ()), list(ros_arguments or ())


class RegisterEventHandler(Action):
    def __init__(self, event_handler, **kwargs):
        super().__init__(**kwargs)
        self.handler = event_handler


class OnProcessExit:
    def __init__(self, *, target_action=None, on_exit=None, **kwargs):
        self.target, self.on_exit = target_action, on_exit


class EmitEvent(Action):
    def __init__(self, *, event, **kwargs):
        super().__init__(**kwargs)
        self.event = event


class Shutdown:
    def __init__(self, *, reason='shutdown'):
        self.reason = reason


class LogInfo(Action):
    def __init__(self, *, msg, **kwargs):
        super().__init__(**kwargs)
        self.msg = msg


class LaunchDescription:
    def __init__(self, entities=()):
        self.entities = list(entities)


# --- the fake modules ---------------------------------------------------------------------------------------
def _module(name: str, **attrs) -> types.ModuleType:
    m = types.ModuleType(name)
    m.__dict__.update(attrs)
    return m


def fake_modules() -> dict[str, types.ModuleType]:
    mods = {
        'launch': _module('launch', LaunchDescription=LaunchDescription, Substitution=Substitution),
        'launch.actions': _module('launch.actions', DeclareLaunchArgument=DeclareLaunchArgument, EmitEvent=EmitEvent,
                                  RegisterEventHandler=RegisterEventHandler, LogInfo=LogInfo),
        'launch.conditions': _module('launch.conditions', IfCondition=IfCondition, UnlessCondition=UnlessCondition,
                                     LaunchConfigurationEquals=LaunchConfigurationEquals),
        'launch.event_handlers': _module('launch.event_handlers', OnProcessExit=OnProcessExit),
        'launch.events': _module('launch.events', Shutdown=Shutdown),
        'launch.substitutions': _module('launch.substitutions', LaunchConfiguration=LaunchConfiguration,
                                        PathJoinSubstitution=PathJoinSubstitution, PythonExpression=PythonExpression,
                                        TextSubstitution=TextSubstitution),
        'launch_ros': _module('launch_ros'),
        'launch_ros.actions': _module('launch_ros.actions', Node=Node),
        'launch_ros.parameter_descriptions': _module('launch_ros.parameter_descriptions',
                                                     ParameterValue=ParameterValue, ParameterFile=ParameterFile),
        'launch_ros.substitutions': _module('launch_ros.substitutions', FindPackageShare=FindPackageShare),
    }
    for name, m in mods.items():
        if '.' in name:
            parent, _, child = name.rpartition('.')
            setattr(mods[parent], child, m)
    return mods


# --- running a launch file ------------------------------------------------------------------------------------
@dataclass
class LaunchedNode:
    package: str
    executable: str
    name: str
    namespace: str
    parameters: dict[str, Any]
    """Effective values: every parameter file section that matches, then the dicts, in the order given."""
    parameter_files: list[Path] = field(default_factory=list)
    respawn: bool = False
    respawn_delay: float | None = None

    @property
    def fqn(self) -> str:
        ns = self.namespace.strip('/')
        return f'/{ns}/{self.name}' if ns else f'/{self.name}'


@dataclass
class Launch:
    nodes: list[LaunchedNode]
    arguments: dict[str, str]
    shutdown_on_exit_of: list[str]
    exit_handlers: dict[str, Callable] = field(default_factory=dict)
    """Node name -> the function OnProcessExit calls with (event, context) when that node's process ends."""


@dataclass
class ProcessExited:
    """The event launch hands an ``on_exit`` function (``launch.events.process.ProcessExited``)."""

    action: Any
    process_name: str
    returncode: int


def load_description(launch_file: Path) -> LaunchDescription:
    saved = {k: sys.modules.get(k) for k in fake_modules()}
    sys.modules.update(fake_modules())
    try:
        spec = importlib.util.spec_from_file_location(f'_launch_{launch_file.stem.replace(".", "_")}', launch_file)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module.generate_launch_description()
    finally:
        for k, v in saved.items():
            if v is None:
                sys.modules.pop(k, None)
            else:
                sys.modules[k] = v


def run_launch(launch_file: Path, arguments: Mapping[str, str], find_share: Callable[[str], str]) -> Launch:
    """Execute the description as ``ros2 launch FILE name:=value ...`` would, without starting anything."""
    description = load_description(launch_file)
    context = Context(find_share)
    context.launch_configurations.update(arguments)  # command-line arguments are set before any action runs
    declared: set[str] = set()
    nodes: list[tuple[Node, LaunchedNode]] = []
    shutdown_on: list[str] = []
    exit_handlers: dict[str, Callable] = {}
    for entity in description.entities:
        if entity.condition is not None and not entity.condition.evaluate(context):
            continue
        if isinstance(entity, DeclareLaunchArgument):
            declared.add(entity.name)
            if entity.name not in context.launch_configurations:
                if entity.default is None:
                    raise LaunchError(f'Required launch argument "{entity.name}" was not provided')
                context.launch_configurations[entity.name] = perform(context, entity.default)
            value = context.launch_configurations[entity.name]
            if entity.choices is not None and value not in entity.choices:
                raise LaunchError(f'argument {entity.name}:={value} is not one of {entity.choices}')
        elif isinstance(entity, Node):
            nodes.append((entity, _evaluate_node(entity, context)))
        elif isinstance(entity, RegisterEventHandler):
            target = entity.handler.target
            targets = [launched.name for node, launched in nodes if node is target]
            if not targets:
                raise LaunchError('an exit handler for a node that is not started (its condition is false)')
            if callable(entity.handler.on_exit):
                exit_handlers[targets[0]] = entity.handler.on_exit
            elif any(isinstance(e, EmitEvent) and isinstance(e.event, Shutdown) for e in entity.handler.on_exit or ()):
                shutdown_on += targets
        elif isinstance(entity, LogInfo):
            pass
        else:
            raise LaunchError(f'launch entity not modelled: {type(entity).__name__}')
    unknown = set(arguments) - declared
    if unknown:
        raise LaunchError(f'arguments not declared by the launch file: {sorted(unknown)}')
    return Launch([n for _, n in nodes], dict(context.launch_configurations), shutdown_on, exit_handlers)


def _evaluate_node(node: Node, context: Context) -> LaunchedNode:
    name = perform(context, normalize(node.name)) if node.name is not None else node.executable
    namespace = perform(context, normalize(node.namespace)) if node.namespace else ''
    launched = LaunchedNode(perform(context, normalize(node.package)), perform(context, normalize(node.executable)),
                            name, namespace, {})
    respawn = node.respawn if isinstance(node.respawn, bool) else coerce_to_type(
        perform(context, normalize(node.respawn)), bool)
    launched.respawn, launched.respawn_delay = respawn, node.respawn_delay
    for entry in node.parameters:
        if isinstance(entry, Mapping):
            launched.parameters.update(evaluate_parameter_dict(context, entry))
        else:
            subs = entry.param_file if isinstance(entry, ParameterFile) else normalize(
                str(entry) if isinstance(entry, os.PathLike) else entry)
            path = Path(perform(context, subs))
            launched.parameter_files.append(path)
            launched.parameters.update(parameters_from_file(path, launched.fqn))
    return launched
