"""The long fuzz run (issue 13): every fuzz target with the ``long`` profile, timed, as a benchmark.

Runs each ``tests/fuzz/test_fuzz_*.py`` file in its own pytest process with ``HYPOTHESIS_PROFILE=long``
(5 000 cases per property, 4-5 properties a target: at least 20 000 cases a target) and hypothesis's
statistics, then prints one line per target (properties, cases run, failing cases, wall time) and writes
them as JSON. Exit status 1 if any property failed.

    .venv/bin/python tests/fuzz/long_run.py [--out FILE.json] [--profile long] [TARGET ...]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
STATS = re.compile(r'(\d+) passing, (\d+) failing, and (\d+) invalid test cases')


def run_target(path: Path, profile: str) -> dict:
    env = {**os.environ, 'HYPOTHESIS_PROFILE': profile}
    started = time.monotonic()
    proc = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider', str(path),
                           '--hypothesis-show-statistics', '-o', 'addopts=--import-mode=importlib'],
                          capture_output=True, text=True, env=env, cwd=HERE.parents[1])
    wall = time.monotonic() - started
    passing = failing = invalid = 0
    for m in STATS.finditer(proc.stdout):
        passing, failing, invalid = passing + int(m[1]), failing + int(m[2]), invalid + int(m[3])
    properties = len(re.findall(r'^tests/fuzz/\S+::\S+:$', proc.stdout, re.M)) or proc.stdout.count('::test_')
    failed = re.findall(r'^FAILED (\S+)', proc.stdout, re.M)
    return {'target': path.name, 'properties': properties, 'cases': passing + failing, 'failing_cases': failing,
            'invalid_cases': invalid, 'failed_properties': failed, 'exit_code': proc.returncode,
            'wall_s': round(wall, 1), 'ms_per_case': round(1000 * wall / max(1, passing + failing), 2),
            'tail': proc.stdout.strip().splitlines()[-1:] if proc.stdout.strip() else proc.stderr[-500:]}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('targets', nargs='*', help='fuzz files (default: every tests/fuzz/test_fuzz_*.py)')
    p.add_argument('--profile', default='long')
    p.add_argument('--out', default=str(HERE / 'long_run.json'))
    args = p.parse_args(argv)
    targets = [Path(t) for t in args.targets] or sorted(HERE.glob('test_fuzz_*.py'))
    rows = []
    for t in targets:
        row = run_target(t.resolve(), args.profile)
        rows.append(row)
        print(f'{row["target"]:<32} {row["properties"]:>3} properties {row["cases"]:>7} cases '
              f'{row["failing_cases"]:>3} failing  {row["wall_s"]:>8.1f} s  ({row["ms_per_case"]} ms/case)  '
              f'{" ".join(row["failed_properties"]) or "ok"}', flush=True)
    total = {'cases': sum(r['cases'] for r in rows), 'wall_s': round(sum(r['wall_s'] for r in rows), 1),
             'failed': sum(bool(r['failed_properties']) or r['exit_code'] not in (0, 5) for r in rows)}
    print(f'{"total":<32} {total["cases"]:>23} cases, {total["wall_s"]} s, {total["failed"]} target(s) failing')
    Path(args.out).write_text(json.dumps({'profile': args.profile, 'targets': rows, 'total': total}, indent=1) + '\n')
    return 1 if total['failed'] else 0


if __name__ == '__main__':
    sys.exit(main())
