"""The long fuzz run (issue 13): every fuzz target with the ``long`` profile, timed, as a benchmark.

Runs each property of every ``tests/fuzz/test_fuzz_*.py`` file but the editor API's (its own long run is
``long_run_editor_api.py``) with ``HYPOTHESIS_PROFILE=long``
(1 000 cases a chunk) in ``--chunks`` chunks of its own seed (``--hypothesis-seed=1..N``, so every chunk
explores new cases and is reproducible), one pytest process per chunk, ``--jobs`` at a time. The default
5 chunks give 5 000 cases per property, at least 20 000 per target (4-5 properties each). Prints one line
per chunk and per target (cases, failing cases, wall time) and rewrites the JSON after each chunk, so a run
cut short still reports what finished. Exit status 1 if any chunk failed.

    .venv/bin/python tests/fuzz/long_run.py [--out FILE.json] [--chunks 5] [--first-seed 1] [--jobs N] [TARGET ...]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
STATS = re.compile(r'(\d+) passing, (\d+) failing, and (\d+) invalid test cases')
PEAK_RSS = re.compile(r'fuzz peak RSS: (\d+) MiB')


def properties(path: Path) -> list[str]:
    out = subprocess.run([sys.executable, '-m', 'pytest', '-q', '--collect-only', '-p', 'no:cacheprovider',
                          str(path)], capture_output=True, text=True, cwd=ROOT).stdout
    return [ln.split('::', 1)[1] for ln in out.splitlines() if '::' in ln]


def run_property(path: Path, prop: str, profile: str, seed: int) -> dict:
    env = {**os.environ, 'HYPOTHESIS_PROFILE': profile}
    started = time.monotonic()
    proc = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider', f'{path}::{prop}',
                           '--hypothesis-show-statistics', f'--hypothesis-seed={seed}'],
                          capture_output=True, text=True, env=env, cwd=ROOT)
    wall = time.monotonic() - started
    passing = failing = invalid = 0
    for m in STATS.finditer(proc.stdout):
        passing, failing, invalid = passing + int(m[1]), failing + int(m[2]), invalid + int(m[3])
    tail = proc.stdout.strip().splitlines()[-1:] if proc.stdout.strip() else [proc.stderr[-300:]]
    rss = PEAK_RSS.search(proc.stdout)
    return {'target': path.name, 'property': prop, 'seed': seed, 'cases': passing + failing, 'failing_cases': failing,
            'invalid_cases': invalid, 'failed': proc.returncode not in (0, 5), 'exit_code': proc.returncode,
            'wall_s': round(wall, 1), 'ms_per_case': round(1000 * wall / max(1, passing + failing), 2),
            'peak_rss_mib': int(rss[1]) if rss else None, 'tail': tail}


def summary(rows: list[dict]) -> dict:
    targets: dict[str, dict] = {}
    for r in rows:
        t = targets.setdefault(r['target'], {'properties': set(), 'cases': 0, 'failing_cases': 0, 'failed': [],
                                             'wall_s': 0.0, 'peak_rss_mib': 0})
        t['peak_rss_mib'] = max(t['peak_rss_mib'], r.get('peak_rss_mib') or 0)
        t['properties'].add(r['property'])
        t['cases'] += r['cases']
        t['failing_cases'] += r['failing_cases']
        t['wall_s'] = round(t['wall_s'] + r['wall_s'], 1)
        if r['failed']:
            t['failed'].append(f'{r["property"]} (seed {r["seed"]})')
    for t in targets.values():
        t['properties'] = len(t['properties'])
    return targets


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('targets', nargs='*', help='fuzz files (default: every tests/fuzz/test_fuzz_*.py)')
    p.add_argument('--profile', default='long')
    p.add_argument('--jobs', type=int, default=1, help='chunks run at once (default 1)')
    p.add_argument('--chunks', type=int, default=5, help='chunks (seeds) per property (default 5)')
    p.add_argument('--first-seed', type=int, default=1,
                   help='seed of the first chunk (default 1): a run cut short goes on where it stopped')
    p.add_argument('--out', default=str(HERE / 'long_run.json'))
    args = p.parse_args(argv)
    # The editor API's properties have their own long run (long_run_editor_api.py: one server, 20 000 cases each).
    targets = [Path(t).resolve() for t in args.targets] or sorted(
        p for p in HERE.glob('test_fuzz_*.py') if p.name != 'test_fuzz_editor_api.py')
    seeds = range(args.first_seed, args.first_seed + args.chunks)
    jobs = [(t, prop, seed) for seed in seeds for t in targets for prop in properties(t)]
    rows: list[dict] = []
    started = time.monotonic()

    def one(job: tuple[Path, str, int]) -> dict:
        row = run_property(*job[:2], args.profile, job[2])
        rows.append(row)
        Path(args.out).write_text(json.dumps({'profile': args.profile, 'properties': rows,
                                              'targets': summary(rows)}, indent=1) + '\n')
        print(f'{row["target"]}::{row["property"]:<45} seed {row["seed"]} {row["cases"]:>6} cases '
              f'{row["failing_cases"]:>3} failing '
              f'{row["wall_s"]:>8.1f} s {row["peak_rss_mib"] or "?":>5} MiB  {"FAILED" if row["failed"] else "ok"}',
              flush=True)
        return row

    with ThreadPoolExecutor(max(1, args.jobs)) as pool:
        list(pool.map(one, jobs))
    targets_summary = summary(rows)
    for name, t in targets_summary.items():
        print(f'{name:<32} {t["properties"]} properties {t["cases"]:>7} cases {t["failing_cases"]:>3} failing '
              f'{t["wall_s"]:>8.1f} s (summed) peak RSS {t["peak_rss_mib"]} MiB  {" ".join(t["failed"]) or "ok"}')
    print(f'total: {sum(t["cases"] for t in targets_summary.values())} cases in {time.monotonic() - started:.0f} s')
    return 1 if any(t['failed'] for t in targets_summary.values()) else 0


if __name__ == '__main__':
    sys.exit(main())
