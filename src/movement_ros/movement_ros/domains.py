"""A ROS domain of one's own: pick a free ``ROS_DOMAIN_ID`` and keep it locked while the run lasts.

Two checkouts on one machine (two CI jobs, a developer beside CI, a demo beside the tests) that share one
fixed domain talk to each other: one's replay feeds the other's recognizers. Every run that is not given
a domain therefore takes one from a pool (``MOVREC_DOMAIN_POOL``, default 30-101: inside 0-101, where
Fast DDS's ports ``7400 + 250 * domain`` stay below Linux's ephemeral range, and above the small ids people
set by hand) that is

- locked: an exclusive ``flock`` on ``<lock dir>/<domain>.lock`` (``MOVREC_DOMAIN_LOCK_DIR``, default
  ``/tmp/movrec-domains``), held as long as the lock's file stays open, so the kernel releases it when the
  holder dies, however it dies; and
- free: no UDP socket on the machine is bound to one of the domain's RTPS ports (someone who set the id by
  hand, without a lock, is seen there).

Used by ``movrec launch``/``demo``/``replay-eval``/``scale-bench`` when ``ROS_DOMAIN_ID`` is unset and by the
test suite's fixtures (``conftest.py``). ROS-free: only the standard library.
"""

from __future__ import annotations

import errno
import fcntl
import os
from collections.abc import Iterable
from pathlib import Path

POOL_ENV = 'MOVREC_DOMAIN_POOL'
LOCK_DIR_ENV = 'MOVREC_DOMAIN_LOCK_DIR'
DEFAULT_POOL = '30-101'
DEFAULT_LOCK_DIR = '/tmp/movrec-domains'
#: RTPS port mapping (DDSI-RTPS 9.6.1.1, Fast DDS defaults): port base and domain gain; a domain's ports are
#: ``[PB + DG * d, PB + DG * (d + 1))``.
PORT_BASE, DOMAIN_GAIN = 7400, 250
#: The largest domain id ROS 2 accepts (its port range must fit in 16 bits).
MAX_DOMAIN = 232


class DomainError(RuntimeError):
    """No free domain in the pool, or a pool that cannot be read."""


def parse_pool(text: str) -> list[int]:
    """``'30-101'`` or ``'30-40,50,60-62'`` -> the ids in order; ValueError with the reason for anything else."""
    ids: list[int] = []
    for part in (p.strip() for p in text.split(',')):
        if not part:
            continue
        lo, sep, hi = part.partition('-')
        try:
            a, b = int(lo), int(hi) if sep else int(lo)
        except ValueError:
            raise ValueError(f'{POOL_ENV}: {part!r} is not a domain id or a range like 30-101') from None
        if not 0 <= a <= b <= MAX_DOMAIN:
            raise ValueError(f'{POOL_ENV}: {part!r} must be ids in 0-{MAX_DOMAIN}, low to high')
        ids.extend(i for i in range(a, b + 1) if i not in ids)
    if not ids:
        raise ValueError(f'{POOL_ENV}: {text!r} names no domain')
    return ids


def domain_ports(domain: int) -> range:
    return range(PORT_BASE + DOMAIN_GAIN * domain, PORT_BASE + DOMAIN_GAIN * (domain + 1))


def udp_ports_in_use(tables: Iterable[str] = ('/proc/net/udp', '/proc/net/udp6')) -> set[int]:
    """Local ports of every UDP socket of the machine's network namespace (empty where /proc has no tables)."""
    ports: set[int] = set()
    for table in tables:
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            if len(fields) > 1 and ':' in fields[1]:
                ports.add(int(fields[1].rsplit(':', 1)[1], 16))
    return ports


class DomainLock:
    """A domain held by this process: the open, ``flock``-ed lock file. :meth:`release` (or the process's end)
    gives it back."""

    def __init__(self, domain: int, path: Path, fd: int):
        self.domain, self.path, self._fd = domain, path, fd

    @property
    def held(self) -> bool:
        return self._fd is not None

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the last descriptor drops the flock
            self._fd = None

    def __enter__(self) -> DomainLock:
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def __repr__(self) -> str:
        return f'DomainLock({self.domain}, {"held" if self.held else "released"})'


def _lock_dir(lock_dir: str | os.PathLike | None) -> Path:
    path = Path(lock_dir or os.environ.get(LOCK_DIR_ENV) or DEFAULT_LOCK_DIR)
    if not path.is_dir():
        path.mkdir(parents=True, exist_ok=True)
        try:
            path.chmod(0o1777)  # shared by every user's runs, like /tmp
        except OSError:
            pass
    return path


def claim_domain(pool: Iterable[int] | str | None = None, lock_dir: str | os.PathLike | None = None,
                 busy_ports: set[int] | None = None) -> DomainLock:
    """Lock the first domain of the pool that no one holds and no socket uses; :class:`DomainError` if none."""
    if pool is None:
        pool = os.environ.get(POOL_ENV) or DEFAULT_POOL
    try:
        ids = parse_pool(pool) if isinstance(pool, str) else list(pool)
    except ValueError as exc:
        raise DomainError(str(exc)) from None
    directory = _lock_dir(lock_dir)
    busy = udp_ports_in_use() if busy_ports is None else busy_ports
    for domain in ids:
        path = directory / f'{domain}.lock'
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        except OSError:
            continue  # another user's lock file we may not open: theirs
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                continue
            raise
        if busy & set(domain_ports(domain)):
            os.close(fd)  # in use by a graph that took it without a lock
            continue
        try:
            os.ftruncate(fd, 0)
            os.write(fd, f'{os.getpid()}\n'.encode())  # who holds it, for a person looking
        except OSError:
            pass
        return DomainLock(domain, path, fd)
    raise DomainError(f'no free ROS domain in {pool!r} (every one locked under {directory} or in use); '
                      f'set ROS_DOMAIN_ID, or a wider {POOL_ENV}')


_PROCESS_LOCK: DomainLock | None = None


def ensure_domain(environ: dict[str, str] | None = None) -> int | None:
    """For a command: when ``ROS_DOMAIN_ID`` is unset (or empty) in ``environ`` (default ``os.environ``), claim a
    free domain for the rest of this process, set it there and return it; None when the caller chose one."""
    global _PROCESS_LOCK
    env = os.environ if environ is None else environ
    if env.get('ROS_DOMAIN_ID', '').strip():
        return None
    if _PROCESS_LOCK is None or not _PROCESS_LOCK.held:
        _PROCESS_LOCK = claim_domain()
    env['ROS_DOMAIN_ID'] = str(_PROCESS_LOCK.domain)
    return _PROCESS_LOCK.domain


def main() -> int:
    """``python -m movement_ros.domains``: print the first free domain (not kept: for a person looking)."""
    with claim_domain() as lock:
        print(lock.domain)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
