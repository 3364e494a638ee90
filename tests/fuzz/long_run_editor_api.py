"""The long fuzz run of the tag editor's API (issue 13): every property of test_fuzz_editor_api.py, N cases each.

    .venv/bin/python tests/fuzz/long_run_editor_api.py                    # 20 000 cases per target
    .venv/bin/python tests/fuzz/long_run_editor_api.py --cases 2000 --only merge,json_body --json out.json
    .venv/bin/python tests/fuzz/long_run_editor_api.py --cases 5000 --only op_sequence --seed 3   # one of 4 parts

Prints, per target, the cases run, the time and the failures (a failure prints hypothesis's shrunk example),
and exits 1 if any target failed. Derandomized as in CI, so a run is reproducible; CI runs the same properties
with a few hundred cases each.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import sys
import threading
import time
import traceback
from pathlib import Path

import hypothesis

HERE = Path(__file__).resolve().parent
TARGETS = {  # target name -> test function of the fuzz module
    'json_body': 'test_json_body_parses_within_limits_or_answers_400',
    'api_body': 'test_any_body_to_any_route_gets_a_clean_answer',
    'op_sequence': 'test_operation_sequences_keep_the_rules_and_save_what_the_editor_shows',
    'raw_http': 'test_raw_requests_without_the_token_change_nothing',
    'merge': 'test_a_merge_keeps_every_change_of_both_editors_or_is_a_conflict',
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--cases', type=int, default=20_000, help='cases per target (default 20 000)')
    ap.add_argument('--only', default='', help=f'comma-separated targets ({", ".join(TARGETS)})')
    ap.add_argument('--json', help='also write the figures to this JSON file')
    ap.add_argument('--seed', type=int, help='explore the cases of this seed instead of the derandomized ones, so '
                                             'processes of different seeds split a long run between cores')
    args = ap.parse_args(argv)
    only = [t for t in args.only.split(',') if t] or list(TARGETS)
    unknown = set(only) - set(TARGETS)
    if unknown:
        ap.error(f'unknown target(s) {", ".join(sorted(unknown))}')
    os.environ['MOVREC_FUZZ_EXAMPLES'] = str(args.cases)  # read when the module's decorators run
    if args.seed is not None:
        os.environ['MOVREC_FUZZ_SEED'] = str(args.seed)
    spec = importlib.util.spec_from_file_location('fuzz_editor_api', HERE / 'test_fuzz_editor_api.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    results = []
    progress = threading.Event()

    def report_progress(name: str, began: float) -> None:  # a long run killed by a time limit still says how far
        while not progress.wait(60):
            print(f'{name:12s} {module.CASES[name]:7d} cases  {time.perf_counter() - began:8.1f} s  so far, '
                  'no failure', flush=True)

    try:
        for name in only:
            began, failure = time.perf_counter(), ''
            progress.clear()
            threading.Thread(target=report_progress, args=(name, began), daemon=True).start()
            try:
                test = getattr(module, TARGETS[name])
                (test if args.seed is None else hypothesis.seed(args.seed)(test))()
            except Exception:  # hypothesis re-raises the shrunk failing example
                failure = traceback.format_exc()
                print(failure, file=sys.stderr)
            progress.set()
            seconds = time.perf_counter() - began
            results.append({'target': name, 'seed': args.seed, 'cases': module.CASES[name],
                            'seconds': round(seconds, 1),
                            'failures': 1 if failure else 0, 'failure': failure[-2000:]})
            print(f'{name:12s} {module.CASES[name]:7d} cases  {seconds:8.1f} s  '
                  f'{"FAILED" if failure else "no failure"}', flush=True)
    finally:
        while module._EDITOR:
            module._EDITOR.pop().close()
    if args.json:
        Path(args.json).write_text(json.dumps({'cases_asked': args.cases, 'targets': results}, indent=2) + '\n')
    return 1 if any(r['failures'] for r in results) else 0


if __name__ == '__main__':
    sys.exit(main())
