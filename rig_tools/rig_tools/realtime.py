"""Real-time scheduling of a node's time-critical thread (opt-in).

On a shared machine the 1 ms loops lose their deadlines mostly to the scheduler: a runnable
thread waits behind the other processes of the suite. A lab rig runs such loops under
``SCHED_FIFO`` (ideally on a PREEMPT_RT kernel); this asks for it for the calling thread only.
It needs CAP_SYS_NICE or an ``rtprio`` limit (``ulimit -r``); without them the thread keeps
the normal policy and the returned text says why. Linux throttles real-time threads to
``kernel.sched_rt_runtime_us`` per second (95 % by default), so a runaway loop cannot lock
the machine.
"""

from __future__ import annotations

import os


def request_fifo(priority: int) -> str:
    """Put the calling thread under SCHED_FIFO at ``priority`` (1..99; 0: leave it alone).

    Returns a description of the policy in force, for the log and /diagnostics.
    """
    if not 0 <= priority <= 99:
        raise ValueError(f"realtime_priority = {priority} is out of range: 0 (off) .. 99")
    if priority == 0:
        return "normal"
    if not hasattr(os, "sched_setscheduler"):
        return f"normal (SCHED_FIFO {priority} not available on this platform)"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as exc:
        return (
            f"normal (SCHED_FIFO {priority} refused: {exc.strerror}; needs CAP_SYS_NICE or "
            "an rtprio limit, see docs/rig_sim.md)"
        )
    return f"SCHED_FIFO {priority}"


def raise_other_threads(priority: int) -> int:
    """SCHED_FIFO at ``priority`` for every other thread this process has now (the executor
    and the middleware's receive and event threads); returns how many were raised.

    A FIFO loop that needs the GIL or a middleware lock held by a normal thread waits as long
    as that thread is kept off the CPU by the rest of the suite; below the loop's own priority
    they run as soon as they are runnable. Threads started later keep the normal policy.
    """
    if not 1 <= priority <= 99 or not hasattr(os, "sched_setscheduler"):
        return 0
    import threading

    me = threading.get_native_id()
    raised = 0
    for task in os.listdir("/proc/self/task"):
        tid = int(task)
        if tid == me:
            continue
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
        except OSError:  # refused, or the thread ended meanwhile
            continue
        raised += 1
    return raised
