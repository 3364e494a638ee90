"""``movrec``: the workspace's command line (train, evaluate, experiments, bags, launch, ...).

Each sub-command lives in a module of :mod:`movrec.commands` that defines
``register(subparsers)``; the parser it adds sets ``func`` to the function
that runs it. Expected failures (bad data, bad model or bag files, bad
arguments) are raised as :class:`CommandError` or one of the project's error
types and end as one ``movrec: error: ...`` line and exit status 2, never a
traceback. Warnings (skipped folders, labels a model never saw) are one
``movrec: warning: ...`` line each. SIGTERM unwinds like Ctrl-C, so temporary
files and half-written bags are removed either way (exit status 143).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings

from .errors import CommandError  # re-exported: commands raise it as movrec.cli.CommandError

#: Sub-command modules, in the order ``movrec --help`` lists them. Every one is imported to build the parser, so
#: each imports its work (the lab, tagging, ROS, synthesis) inside the function that runs it: ``movrec --help``
#: and every command start without loading the others' dependencies.
COMMAND_MODULES = (
    'movrec.commands.train',
    'movrec.commands.install_models',
    'movrec.commands.evaluate',
    'movrec.commands.experiment',
    'movrec.commands.bench',
    'movrec.commands.scale_bench',
    'movrec.commands.recordings',
    'movrec.commands.launch',
    'movrec.commands.demo',
    'movrec.commands.replay_eval',
    'movrec.commands.tag_editor',
    'movrec.commands.autotag',
    'movrec.commands.house_eval',
)
#: The module that registers each sub-command: running one builds the parser of its module only (every module's
#: imports were 0.5 s before ``movrec autotag`` began). A command missing here still runs, every module imported
#: (tests/test_cli_core.py checks the table against what the modules register).
COMMANDS = {
    'train': 'movrec.commands.train', 'install-models': 'movrec.commands.install_models',
    'evaluate': 'movrec.commands.evaluate', 'experiment': 'movrec.commands.experiment',
    'bench': 'movrec.commands.bench', 'scale-bench': 'movrec.commands.scale_bench',
    **dict.fromkeys(('make-bag', 'import-csv', 'import-utkinect', 'import-msr-action3d', 'import-pku-mmd',
                     'import-mocap-csv', 'bag'), 'movrec.commands.recordings'),
    'launch': 'movrec.commands.launch', 'demo': 'movrec.commands.demo', 'replay-eval': 'movrec.commands.replay_eval',
    'tag-editor': 'movrec.commands.tag_editor', 'autotag': 'movrec.commands.autotag',
    'house-eval': 'movrec.commands.house_eval',
}



def expected_errors() -> tuple[type[BaseException], ...]:
    from movement_common.datasets import DataError
    from movement_common.model_io import ModelFileError
    from movement_common.outputs import OutputError
    from movement_common.trajectory import TrajectoryError

    errors: list[type[BaseException]] = [CommandError, DataError, ModelFileError, OutputError, TrajectoryError,
                                         ValueError]
    try:
        from movement_common.bags import BagError  # recordings support, when installed
        errors.append(BagError)
    except ImportError:
        pass
    return tuple(errors)


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The command line's parser; for ``argv`` that names a known sub-command first, with only that sub-command
    (its module alone imported), else with all of them (``movrec --help``, a mistyped command)."""
    parser = argparse.ArgumentParser(
        prog='movrec', description='Online human movement recognition: tools of the ROS 2 workspace.')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    sub.required = True
    command = next(iter(argv or ()), '')
    for name in (COMMANDS[command],) if command in COMMANDS else COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f'movrec: warning: {message}', file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    from movement_common.outputs import Terminated, exit_on_sigterm, remove_unfinished

    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    restore_sigterm = exit_on_sigterm()
    warnings.showwarning = _show_warning
    try:
        return int(args.func(args) or 0)
    except expected_errors() as exc:
        print(f'movrec: error: {exc}', file=sys.stderr)
        return 2
    except Terminated:
        remove_unfinished()
        print('movrec: terminated', file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        remove_unfinished()
        print('movrec: interrupted', file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (``movrec ... | head``): not an error of ours; silence the flush at exit.
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        restore_sigterm()


if __name__ == '__main__':
    sys.exit(main())
