"""The recognition graph as processes: node specs, their environment, and the launcher behind ``movrec launch``.

Each node runs as its own process with ``--ros-args`` (node name, the YAML
parameter file, and an overrides file for ``--bag``/``--rate``). Their output
is forwarded line by line with a ``[node]`` prefix. :class:`Graph` stops every
node with SIGINT (then SIGKILL after ``stop_timeout``) on Ctrl-C or when the
replay ends (the skeleton source exits 0). The source starts once every other node's latched ``~/ready``
is true (:class:`movement_ros.connections.ReadyWatch`; a recognizer's turns true once its inputs are
connected), never on a log line. A node that dies after it was ready
is started again when the :class:`RespawnPolicy` allows it (with a back-off,
as ``ros2 launch``'s ``respawn=True, respawn_delay``); otherwise, and for a node
that dies before it ever got ready (a configuration error), the graph stops.

DDS stays on loopback unless the caller chose otherwise: ``ROS_AUTOMATIC_DISCOVERY_RANGE`` is
``LOCALHOST`` unless set (a graph split over hosts sets ``SUBNET`` or a discovery server), the caller's
``ROS_DOMAIN_ID`` or, when unset, a free one locked for the life of the command
(:mod:`movement_ros.domains`), and a temporary ``ROS_LOG_DIR`` unless set.
Children are tied to the launcher (``PR_SET_PDEATHSIG``) so a killed launcher
leaves no node behind; a node still running ``node_timeout`` s after its start gets SIGKILL (the node's
own process group, no ``timeout`` wrapper between: a signal reaches the node once).
Used by ``movrec launch``, ``movrec demo`` and ``movrec replay-eval``.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from movement_ros.domains import DomainError, ensure_domain
from movement_ros.model_paths import package_share

from ..errors import CommandError

#: The discovery ranges of ROS 2 (``ROS_AUTOMATIC_DISCOVERY_RANGE``); loopback is the default here.
DISCOVERY_RANGES = ('LOCALHOST', 'SUBNET', 'SYSTEM_DEFAULT', 'OFF')
#: ``movrec demo`` and ``replay-eval``: the source holds back while this many frames (10 s of a 30 Hz bag) ahead
#: of the detector, so a fast replay on a loaded machine never overflows the detector's reliable queue.
DEFAULT_MAX_LAG_FRAMES = 300
#: The package whose share/ holds the launch file and the parameter file (src/movrec_bringup in the checkout).
BRINGUP_PACKAGE = 'movrec_bringup'
PARAMS_DIR = Path('config')


@dataclass
class NodeSpec:
    """One node process: where its executable lives and how it is named."""

    name: str
    package: str
    executable: str
    module: str
    """Fallback: ``python -m module`` when no installed executable is found."""
    args: list[str] = field(default_factory=list)
    ros_args: list[str] = field(default_factory=list)
    source: bool = False
    """The replay: its clean exit ends the run."""
    command_prefix: list[str] = field(default_factory=list)
    """Put before the node's command, e.g. ``['taskset', '-c', '0']`` to pin it to a CPU."""
    group: bool = False
    """A process of several nodes (``motion_detector_group``) that name themselves: no ``__node`` rename."""
    ready_nodes: list[str] | None = None
    """The nodes of the process whose ``~/ready`` the launcher waits for (a group's); default: ``name``."""

    @property
    def ready_names(self) -> list[str]:
        return list(self.ready_nodes) if self.ready_nodes is not None else [self.name]


@dataclass
class RespawnPolicy:
    """When a dead node is started again: only after it had been ready once (a node that dies while starting has
    a configuration error that a restart would only repeat), after ``delay_s`` doubled per quick successive
    death up to ``max_delay_s``; a node that ran ``stable_s`` gets the short delay again. Sources (the replay)
    are never respawned: a restarted replay would start the bag and its clock again."""

    enabled: bool = False
    delay_s: float = 1.0
    max_delay_s: float = 30.0
    stable_s: float = 60.0

    def delay(self, quick_deaths: int) -> float:
        return min(self.max_delay_s, self.delay_s * 2 ** max(0, quick_deaths - 1))


def add_respawn_arguments(p: argparse.ArgumentParser, default: bool = True) -> None:
    """``--respawn``/``--no-respawn`` and ``--respawn-delay`` for the commands that run a graph."""
    p.add_argument('--respawn', action=argparse.BooleanOptionalAction, default=default,
                   help='start a node again when it dies after it was ready (default: '
                        f'{"on" if default else "off"}); a node that dies while starting stops the graph')
    p.add_argument('--respawn-delay', type=float, default=1.0, metavar='S',
                   help='first respawn delay in seconds, doubled per quick successive death up to 30 s (default 1)')


def respawn_policy(args: argparse.Namespace) -> RespawnPolicy:
    if not 0.0 <= args.respawn_delay <= 3600.0:
        raise CommandError('--respawn-delay must be in [0, 3600] s')
    return RespawnPolicy(enabled=args.respawn, delay_s=args.respawn_delay,
                         max_delay_s=max(30.0, args.respawn_delay))


def graph_nodes() -> list[NodeSpec]:
    return [
        NodeSpec('motion_detector', 'motion_detector', 'motion_detector_node', 'motion_detector.node'),
        NodeSpec('dmp_recognizer', 'dmp_recognizer', 'dmp_recognizer_node', 'dmp_recognizer.node'),
        NodeSpec('hmm_recognizer', 'hmm_recognizer', 'hmm_recognizer_node', 'hmm_recognizer.node'),
        # Publishes recognized_letter (and letters): one gated letter per real movement, never a non-letter.
        NodeSpec('house_fusion', 'movement_ros', 'house_fusion', 'movement_ros.house_fusion'),
        NodeSpec('skeleton_source', 'skeleton_source', 'skeleton_source_node', 'skeleton_source.node', source=True),
    ]


def repo_root() -> Path | None:
    """The checkout (the directory holding ``ros2_ws/setup.sh``), from the cwd or this file."""
    for base in (Path.cwd().resolve(), Path(__file__).resolve()):
        for d in (base, *base.parents):
            if (d / 'ros2_ws' / 'setup.sh').is_file():
                return d
    return None


def default_params_file(live: bool = False) -> Path | None:
    """``config/recognition.yaml`` (replay) or ``config/live.yaml`` (live sensors) of movrec_bringup: the
    checkout's (what a developer edits), else the installed one in ``share/movrec_bringup`` (a colcon install
    tree used outside the checkout)."""
    name = PARAMS_DIR / ('live.yaml' if live else 'recognition.yaml')
    root = repo_root()
    for base in (root / 'src' / BRINGUP_PACKAGE if root else None, package_share(BRINGUP_PACKAGE)):
        if base is not None and (base / name).is_file():
            return base / name
    return None


def find_executable(spec: NodeSpec) -> list[str]:
    """Like ``ros2 run``: ``<prefix>/lib/<pkg>/<exe>`` over AMENT_PREFIX_PATH and this venv; then the venv's
    ``bin`` (where editable installs put console scripts) and PATH; last ``python -m <module>``."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p] + [sys.prefix]
    for prefix in prefixes:
        exe = Path(prefix) / 'lib' / spec.package / spec.executable
        if exe.is_file() and os.access(exe, os.X_OK):
            return [str(exe)]
    exe = Path(sys.executable).parent / spec.executable
    if exe.is_file() and os.access(exe, os.X_OK):
        return [str(exe)]
    found = shutil.which(spec.executable)
    if found:
        return [found]
    return [sys.executable, '-m', spec.module]


def ros_environment(log_dir: str | None = None, discovery_range: str | None = None,
                    say: Callable[[str], None] | None = None) -> dict[str, str]:
    """The caller's environment with DDS on loopback unless the caller (``discovery_range`` or the environment)
    chose another range, the caller's domain or a free one (locked while this process lives; ``say`` or stderr
    gets one line naming it), and a log directory."""
    try:
        picked = ensure_domain()
    except DomainError as exc:
        raise CommandError(str(exc)) from None
    if picked is not None:
        (say or (lambda line: print(line, file=sys.stderr, flush=True)))(
            f'[launch] ROS_DOMAIN_ID unset: using free domain {picked} (locked while this runs)')
    env = dict(os.environ)
    if discovery_range is not None:
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = discovery_range
    if env.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '') not in DISCOVERY_RANGES:
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    if not env.get('ROS_LOG_DIR'):
        env['ROS_LOG_DIR'] = log_dir or tempfile.mkdtemp(prefix='movrec-roslog.')
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    env['PYTHONUNBUFFERED'] = '1'
    # One process per node, small matrices: BLAS thread pools in every process only fight over the cores
    # (the HMM node's final recognition took 10 ms p50 with them, 4 ms without, on 2 cores).
    for var in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS'):
        env.setdefault(var, '1')
    env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    return env


def _tie_to_parent() -> None:
    """In the child: get SIGTERM when the launcher dies (Linux), so no node outlives it; SIGINT and SIGTERM at
    their defaults, whatever the launcher inherited (a launcher started with SIGINT ignored, as under nohup or a
    pytest-xdist worker, would otherwise hand that on and its SIGINT would stop nothing)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def write_overrides(path: Path, bags: Sequence[str], rate: float | None,
                    source_params: dict[str, str | int | float] | None = None) -> Path | None:
    """A parameter file with the command-line overrides of the skeleton source (quoted YAML); ``source_params``
    adds more of its parameters (e.g. ``condition``, ``seed``, ``duration`` for ``movrec replay-eval``)."""
    lines = []
    if bags:
        lines.append('    bags: [' + ', '.join(_yaml_str(str(Path(b).resolve())) for b in bags) + ']')
    if rate is not None:
        lines.append(f'    rate: {float(rate)!r}')
    for key, value in (source_params or {}).items():
        lines.append(f'    {key}: {_yaml_str(value) if isinstance(value, str) else repr(value)}')
    if not lines:
        return None
    # /**/: rcl applies a plain 'skeleton_source:' section only in the root namespace (movrec launch --namespace)
    path.write_text('/**/skeleton_source:\n  ros__parameters:\n' + '\n'.join(lines) + '\n', encoding='utf-8')
    return path


def _yaml_str(s: str) -> str:
    return "'" + s.replace("'", "''") + "'"


class Graph:
    """The running processes of one graph: start, forward output, supervise, stop."""

    def __init__(self, specs: Sequence[NodeSpec], params_files: Sequence[Path], env: dict[str, str],
                 out: Callable[[str], None] = print, node_timeout: float | None = None,
                 stop_timeout: float = 5.0, ready_timeout: float = 60.0,
                 respawn: RespawnPolicy | None = None, namespace: str = '',
                 readiness: Callable[[dict[str, str]], object] | None = None):
        self.specs = list(specs)
        self.namespace = namespace
        self.respawn = respawn or RespawnPolicy()
        self.params_files = [Path(p) for p in params_files]
        self.env = env
        self.out = out
        self.node_timeout = node_timeout
        self.stop_timeout = stop_timeout
        self.ready_timeout = ready_timeout
        self.procs: dict[str, subprocess.Popen] = {}
        self.ready: set[str] = set()
        """Processes that were ready once (every node of theirs had ``~/ready`` true)."""
        self.readiness = readiness
        """Makes the watch of the ``~/ready`` topics from the environment (default :class:`ReadyWatch`); it has
        ``watch(name)``, ``poll(timeout_s)``, ``is_ready(name)`` and ``close()``."""
        self._watch = None
        self._timed_out: set[str] = set()
        self._lock = threading.Lock()
        self._threads: list[threading.Thread] = []
        self.failed: list[str] = []
        self.stop_duration_s: float | None = None
        self.restarts: dict[str, int] = {}
        """Node name -> how many times it was started again."""
        self._started_at: dict[str, float] = {}
        self._quick_deaths: dict[str, int] = {}
        self._respawn_due: dict[str, float] = {}
        """Dead nodes waiting for their restart: name -> monotonic time it is due."""

    def command(self, spec: NodeSpec) -> list[str]:
        cmd = [*spec.command_prefix, *find_executable(spec), *spec.args, '--ros-args']
        if not spec.group:
            cmd += ['-r', f'__node:={spec.name}']
        if self.namespace:
            cmd += ['-r', f'__ns:={self.namespace}']
        for p in self.params_files:
            cmd += ['--params-file', str(p)]
        cmd += spec.ros_args
        return cmd

    def _forward(self, name: str, stream) -> None:
        for raw in iter(stream.readline, b''):
            line = raw.decode('utf-8', 'replace').rstrip('\n')
            with self._lock:
                self.out(f'[{name}] {line}')
        stream.close()

    def start(self, spec: NodeSpec) -> None:
        proc = subprocess.Popen(self.command(spec), env=self.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, preexec_fn=_tie_to_parent, start_new_session=True)
        self.procs[spec.name] = proc
        self._started_at[spec.name] = time.monotonic()
        t = threading.Thread(target=self._forward, args=(spec.name, proc.stdout), daemon=True)
        t.start()
        self._threads.append(t)
        if spec.name not in self._respawn_due and spec.name not in self.restarts:
            with self._lock:
                self.out(f'[launch] started {spec.name} (pid {proc.pid})')

    def dead(self) -> list[tuple[str, int]]:
        """Nodes that ended and whose end has not been handled by a scheduled respawn."""
        return [(n, p.returncode) for n, p in self.procs.items()
                if p.poll() is not None and n not in self._respawn_due]

    def _schedule_respawn(self, name: str, code: int) -> bool:
        """Plan the restart of a dead node if the policy allows it; False if the graph must stop instead."""
        spec = next((s for s in self.specs if s.name == name), None)
        if (not self.respawn.enabled or spec is None or spec.source or name not in self.ready
                or name in self._timed_out):
            return False
        now = time.monotonic()
        lived = now - self._started_at.get(name, now)
        quick = 1 if lived >= self.respawn.stable_s else self._quick_deaths.get(name, 0) + 1
        self._quick_deaths[name] = quick
        delay = self.respawn.delay(quick)
        self._respawn_due[name] = now + delay
        with self._lock:
            self.out(f'[launch] {name} died (exit status {code}) after {lived:.1f} s; respawning in {delay:.1f} s '
                     f'(restart {self.restarts.get(name, 0) + 1})')
        return True

    def _respawn_due_nodes(self) -> None:
        now = time.monotonic()
        for name, due in list(self._respawn_due.items()):
            if due <= now:
                del self._respawn_due[name]
                self.restarts[name] = self.restarts.get(name, 0) + 1
                self.start(next(s for s in self.specs if s.name == name))
                with self._lock:
                    self.out(f'[launch] {name} respawned (pid {self.procs[name].pid}, restart {self.restarts[name]})')

    def run(self, poll: Callable[[], None] | None = None, drain_s: float = 1.5,
            drained: Callable[[], bool] | None = None, drain_max_s: float = 10.0) -> int:
        """Start the nodes (the source last, once the others are ready) and supervise until the end.

        After the source ends the graph runs ``drain_s`` more; with ``drained``, until it returns True (the
        nodes have caught up), at most ``drain_max_s`` longer."""
        try:
            self._open_watch()
            others = [s for s in self.specs if not s.source]
            for spec in others:
                self.start(spec)
            if not self._wait_for_ready({s.name for s in others}):
                return self._died()
            if self.ready:
                self.out(f'[launch] ready: {", ".join(sorted(self.ready))}')
            self._pause(0.3)  # the subscriptions have matched; give the publishers' side of the match a moment
            for spec in self.specs:
                if spec.source:
                    self.start(spec)
            sources = {s.name for s in self.specs if s.source}
            while True:
                if poll is not None:
                    poll()
                self._respawn_due_nodes()
                for name, code in self.dead():
                    if name in sources and code == 0:
                        self.out(f'[launch] {name} finished; stopping the graph')
                        end = time.monotonic() + drain_s
                        hard_end = end + (drain_max_s if drained is not None else 0.0)
                        while time.monotonic() < end or (time.monotonic() < hard_end and not drained()):
                            if poll is not None:
                                poll()
                            if [d for d in self.dead() if d[0] not in sources]:
                                return self._died()
                            self._pause(0.05)
                        return self.stop()
                    if not self._schedule_respawn(name, code):
                        return self._died()
                self._pause(0.05)
        except KeyboardInterrupt:
            self.out('[launch] interrupted; stopping the graph')
            self.stop()
            raise
        finally:
            self._close_watch()

    def _open_watch(self) -> None:
        if self._watch is None:
            if self.readiness is not None:
                self._watch = self.readiness(self.env)
            else:
                from movement_ros.connections import ReadyWatch

                self._watch = ReadyWatch(self.env)
        for spec in self.specs:
            if not spec.source:
                for name in spec.ready_names:
                    self._watch.watch(self._ready_name(name))

    def _ready_name(self, node: str) -> str:
        """The node whose ``~/ready`` is watched: in the graph's namespace (``movrec launch --namespace``)."""
        return f'{self.namespace.strip("/")}/{node}' if self.namespace else node

    def _close_watch(self) -> None:
        if self._watch is not None:
            self._watch.close()
            self._watch = None
        self._timed_out: set[str] = set()

    def _pause(self, seconds: float) -> None:
        """Wait ``seconds`` while taking the ``~/ready`` messages that arrive; a process whose nodes all say ready
        joins :attr:`ready`."""
        self._enforce_node_timeout()
        if self._watch is None:
            time.sleep(seconds)
            return
        end = time.monotonic() + seconds
        while True:
            self._watch.poll(max(0.0, min(0.05, end - time.monotonic())))
            for spec in self.specs:
                if (spec.name not in self.ready and not spec.source
                        and all(self._watch.is_ready(self._ready_name(n)) for n in spec.ready_names)):
                    self.ready.add(spec.name)
            if time.monotonic() >= end:
                return

    def _enforce_node_timeout(self) -> None:
        if not self.node_timeout:
            return
        now = time.monotonic()
        for name, p in self.procs.items():
            if p.poll() is None and now - self._started_at.get(name, now) > self.node_timeout:
                with self._lock:
                    self.out(f'[launch] {name} still running after its node timeout of {self.node_timeout:.0f} s; '
                             'killing it')
                self._timed_out.add(name)
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass

    def _wait_for_ready(self, want: set[str]) -> bool:
        """Wait until every process in ``want`` is ready; False if a node died meanwhile. After ``ready_timeout``
        it goes on with a line saying which nodes are late."""
        deadline = time.monotonic() + self.ready_timeout
        while want - self.ready and time.monotonic() < deadline:
            if self.dead():
                return False
            self._pause(0.05)
        if want - self.ready:
            self.out(f'[launch] not ready after {self.ready_timeout:.0f} s: {", ".join(sorted(want - self.ready))}')
        return True

    def _died(self) -> int:
        for name, code in self.dead():
            if name not in self.failed:
                self.failed.append(name)
                self.out(f'[launch] {name} died (exit status {code}); stopping the graph')
        self.stop()
        return 1

    def stop(self) -> int:
        """SIGINT to every live node, SIGKILL after ``stop_timeout``; 0 if all ended cleanly."""
        stop_started = time.monotonic()
        for p in self.procs.values():
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + self.stop_timeout
        for p in self.procs.values():
            try:
                p.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        code = 0
        for name, p in self.procs.items():
            if name in self._respawn_due:
                continue  # its death was handled (and logged) when it happened
            if p.poll() is None:
                self.out(f'[launch] {name} did not stop within {self.stop_timeout:.0f} s; killing it')
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                p.wait()
                code = 1
            elif p.returncode not in (0, -signal.SIGINT, 130):
                if name not in self.failed:
                    self.out(f'[launch] {name} ended with exit status {p.returncode}')
                code = 1
        self.stop_duration_s = round(time.monotonic() - stop_started, 3)
        for t in self._threads:
            t.join(timeout=1.0)
        return 1 if self.failed else code


class NodeLog:
    """Where the nodes' prefixed output goes: a file always, the screen too when ``verbose``."""

    def __init__(self, path: Path, verbose: bool):
        self.path, self.verbose = path, verbose
        self._file = open(path, 'w', encoding='utf-8')  # closed by close()

    def __call__(self, line: str) -> None:
        if self.verbose:
            print(line, flush=True)
        self._file.write(line + '\n')
        self._file.flush()

    def close(self) -> None:
        self._file.close()


def recorder_spec(ros_args: list[str]) -> NodeSpec:
    """The recognition recorder node that ``movrec demo`` and ``movrec replay-eval`` run beside the graph."""
    return NodeSpec('recognition_recorder', 'movement_ros', 'recognition_recorder', 'movement_ros.recorder',
                    ros_args=ros_args)


def keep_recognizers(graph: Graph, recognizers: Sequence[str], workdir: Path | None = None) -> None:
    """Drop the recognizer nodes whose kind is not in ``recognizers`` (missing package or model); with
    ``workdir``, the source then waits only for the ready topics of the recognizers that run."""
    graph.specs = [s for s in graph.specs
                   if not s.name.endswith('_recognizer') or s.name[:-len('_recognizer')] in recognizers]
    if workdir is not None:
        ready = ', '.join(_yaml_str(f'{r}_recognizer/ready') for r in recognizers)
        path = Path(workdir) / 'ready.yaml'
        path.write_text(f'/**/skeleton_source:\n  ros__parameters:\n    wait_for_ready: [{ready}]\n', encoding='utf-8')
        graph.params_files.append(path)


def build_graph(bags: Sequence[str], params: str | None, rate: float | None, workdir: Path,
                extra: Sequence[NodeSpec] = (), out: Callable[[str], None] = print,
                node_timeout: float | None = None,
                source_params: dict[str, str | int | float] | None = None,
                respawn: RespawnPolicy | None = None, only: Sequence[str] | None = None,
                discovery_range: str | None = None, live: bool = False, namespace: str = '') -> Graph:
    """The standard graph (plus ``extra`` nodes) with the YAML parameters and the command-line overrides.
    ``only`` keeps the named nodes (the part of a graph split over hosts that runs on this one); ``live``: without
    the skeleton source (live sensors), with ``live.yaml`` unless ``params`` names a file; ``namespace``: every node
    in it (``-r __ns:=``; relative topics follow, ``/clock`` and ``/diagnostics`` stay global)."""
    namespace = check_namespace(namespace)
    params_file = Path(params) if params else default_params_file(live)
    if params_file is not None and not params_file.is_file():
        raise CommandError(f'{params_file}: parameter file not found')
    files = [params_file] if params_file else []
    override = write_overrides(workdir / 'overrides.yaml', bags, rate, source_params)
    if override:
        files.append(override)
    for b in bags:
        if not Path(b).is_dir():
            raise CommandError(f'{b}: no such bag directory')
    env = ros_environment(str(workdir / 'ros_log'), discovery_range)
    specs = [*(s for s in graph_nodes() if not (live and s.source)), *extra]
    if only is not None:
        unknown = sorted(set(only) - {s.name for s in specs})
        if unknown:
            raise CommandError(f'no such node: {", ".join(unknown)} (nodes: {", ".join(s.name for s in specs)})')
        specs = [s for s in specs if s.name in only]
    return Graph(specs, files, env, out=out, node_timeout=node_timeout, respawn=respawn, namespace=namespace)


def check_namespace(namespace: str) -> str:
    """``kitchen`` or ``/house/kitchen`` as an absolute ROS namespace; CommandError for anything rcl refuses."""
    if not namespace or namespace == '/':
        return ''
    ns = '/' + namespace.strip('/')
    if not re.fullmatch(r'(/[A-Za-z_][A-Za-z0-9_]*)+', ns) or '__' in ns:
        raise CommandError(f'{namespace!r} is no ROS namespace (tokens of letters, digits and _, not starting '
                           'with a digit, separated by /)')
    return ns
