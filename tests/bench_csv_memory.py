"""Benchmark (issue 13, item 11): peak memory of ``movrec train`` on a 2-million-row trajectory CSV.

Writes a labelled directory (class ``a``: one CSV of ``--rows`` rows ``t,x,y``; class ``b``: two small
letters), then runs ``movrec train --recognizer dmp`` in a child process and reads the child's peak RSS
(``wait4``). A baseline child trains on the small letters alone. Prints the file size, peak RSS, and the
ratios peak/file and (peak - baseline)/file, and writes them as JSON. ``--pythonpath`` runs another
checkout's code (e.g. the old main) for a before/after figure.

    .venv/bin/python tests/bench_csv_memory.py [--rows 2000000] [--pythonpath DIRS] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def write_data(root: Path, rows: int) -> Path:
    """``root/full``: class a = one big CSV, class b = two small letters; ``root/small``: small letters only."""
    s = np.linspace(0, 2, 60)
    small = {'a': ['t,x,y'] + [f'{v:.6f},{np.sin(v):.6f},{v:.6f}' for v in s],
             'b': ['t,x,y'] + [f'{v:.6f},{v:.6f},{np.cos(v):.6f}' for v in s]}
    for sub in ('full', 'small'):
        for label, lines in small.items():
            (root / sub / label).mkdir(parents=True)
            for k in range(2):
                if not (sub == 'full' and label == 'a'):
                    (root / sub / label / f'{label}{k}.csv').write_text('\n'.join(lines) + '\n')
    big = root / 'full' / 'a' / 'big.csv'
    t = np.arange(rows) / 30.0
    with open(big, 'w') as fh:
        fh.write('t,x,y\n')
        for k in range(0, rows, 100_000):
            seg = t[k:k + 100_000]
            np.savetxt(fh, np.column_stack([seg, np.sin(seg / 50), np.cos(seg / 70)]), fmt='%.6f', delimiter=',')
    return big


def peak_rss(data: Path, out: Path, pythonpath: str | None) -> tuple[int, float, int]:
    """Peak RSS (bytes), wall time and exit code of one ``movrec train`` child."""
    env = dict(os.environ)
    if pythonpath:
        env['PYTHONPATH'] = pythonpath
    code = ('import sys; from movrec.cli import main; '
            f'sys.exit(main(["train", "--recognizer", "dmp", "--data", {str(data)!r}, "--split", "all", '
            f'"--out", {str(out)!r}]))')
    started = time.monotonic()
    proc = subprocess.Popen([sys.executable, '-c', code], env=env, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    return usage.ru_maxrss * 1024, time.monotonic() - started, os.waitstatus_to_exitcode(status)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--rows', type=int, default=2_000_000)
    p.add_argument('--pythonpath', help='PYTHONPATH of the code to measure (default: this checkout)')
    p.add_argument('--json', help='write the figures here')
    args = p.parse_args()
    with tempfile.TemporaryDirectory(prefix='movrec-bench-csv.') as tmp:
        root = Path(tmp)
        big = write_data(root, args.rows)
        size = big.stat().st_size
        base, _base_s, base_code = peak_rss(root / 'small', root / 'small.npz', args.pythonpath)
        peak, wall, code = peak_rss(root / 'full', root / 'm.npz', args.pythonpath)
    res = {'rows': args.rows, 'file_bytes': size, 'peak_rss_bytes': peak, 'baseline_rss_bytes': base,
           'peak_over_file': round(peak / size, 2), 'net_over_file': round((peak - base) / size, 2),
           'train_wall_s': round(wall, 1), 'exit_code': code, 'baseline_exit_code': base_code,
           'code': args.pythonpath or 'this checkout'}
    print(f'{args.rows} rows, file {size / 2**20:.1f} MiB: peak RSS {peak / 2**20:.0f} MiB '
          f'({res["peak_over_file"]}x the file; {res["net_over_file"]}x above the {base / 2**20:.0f} MiB baseline), '
          f'train {wall:.1f} s, exit {code} [{res["code"]}]')
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1) + '\n')
    return 0 if code == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
