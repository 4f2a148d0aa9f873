"""The loop's process at real-time priority, as ros2_control's realtime_tools does it:
SCHED_FIFO, memory locked, and where there are cores to spare, pinned to some of them.

Called before rclpy starts (``ros_spin.spin`` with ``--realtime``), so that every thread
the process makes afterwards (the DDS receive threads, the executor's) inherits the
policy: in Python one thread holds the interpreter at a time, so the whole process is
the loop. Linux keeps 5 % of each second for other work (``sched_rt_runtime_us``), so
a runaway loop cannot lock the machine up.

A user without real-time rights (no root, no ``rtprio`` limit) gets one line per thing
refused, and the process carries on at normal priority. The limits that give them,
in ``/etc/security/limits.conf`` (then log in again)::

    @realtime  -  rtprio   98
    @realtime  -  memlock  unlimited

No ROS here: it is tested anywhere.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os

# ros2_control's controller_manager runs its loop at 50: above every normal process,
# below the kernel's own real-time threads (migration, watchdog: 99).
PRIORITY = 50
MCL_CURRENT, MCL_FUTURE = 1, 2  # <sys/mman.h> on Linux
LIMITS = 'docs/ros2.md, "Real-time"'


def go_realtime(priority: int = PRIORITY, cpus: set[int] | None = None) -> list[str]:
    """SCHED_FIFO at ``priority``, all memory locked, and the process on ``cpus`` (None: any).
    Returns what was refused, one line each, in words a user can act on (empty: all done)."""
    if not 1 <= priority <= 99:
        raise ValueError(f'real-time priority {priority}: SCHED_FIFO takes 1 to 99')
    refused = []
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        refused.append(f'SCHED_FIFO priority {priority} refused: this user may not run at '
                       f'real-time priority (an rtprio limit in /etc/security/limits.conf, '
                       f'{LIMITS})')
    libc = ctypes.CDLL(ctypes.util.find_library('c'), use_errno=True)
    if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
        refused.append(f'memory not locked: {os.strerror(ctypes.get_errno())} (a memlock '
                       f'limit in /etc/security/limits.conf, {LIMITS})')
    if cpus:
        try:
            os.sched_setaffinity(0, cpus)
        except OSError as exc:
            refused.append(f'CPUs {sorted(cpus)} refused: {exc.strerror} (this machine has '
                           f'{sorted(os.sched_getaffinity(0))})')
    return refused


def parse_cpus(text: str) -> set[int] | None:
    """``'1'``, ``'0,1'`` or ``'2-3'`` to a CPU set; ``''`` to None (any CPU)."""
    if not text.strip():
        return None
    cpus = set()
    try:
        for part in text.split(','):
            low, _, high = part.strip().partition('-')
            cpus.update(range(int(low), int(high or low) + 1))
    except ValueError:
        raise ValueError(f"CPUs {text!r}: give numbers, ranges or both, as '1' or '0,2-3'")
    return cpus
