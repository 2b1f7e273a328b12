"""What the benchmarks measure with: the peak memory of a process tree, and the median of
repeated runs and calls.  Below every bench module."""

import statistics
import threading
import time


def vm_hwm(pid):
    """Peak resident set (bytes) of ``pid``'s address space from /proc, 0 if unavailable."""
    try:
        with open(f"/proc/{pid}/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


class RssSampler(threading.Thread):
    """Samples the summed RSS of a process and its descendants every ``period`` s."""

    def __init__(self, pid, period=0.05):
        super().__init__(daemon=True)
        self.pid, self.period = pid, period
        self.peak_tree = 0
        self.peak_main = 0
        #: VmHWM of the process (Linux): the kernel's high-water mark of its own address
        #: space, monotone, so the last sample is exact up to the final ~period.  Unlike
        #: wait4's ru_maxrss it does not include the parent's RSS at fork time (exec keeps
        #: the pre-exec peak in ru_maxrss, so a child of a large process reads large).
        self.hwm_main = 0
        self._stop_event = threading.Event()

    def run(self):
        import psutil

        try:
            main = psutil.Process(self.pid)
        except psutil.Error:
            return
        while not self._stop_event.is_set():
            try:
                rss_main = main.memory_info().rss
                tree = rss_main
                for child in main.children(recursive=True):
                    try:
                        tree += child.memory_info().rss
                    except psutil.Error:
                        pass
            except psutil.Error:
                break
            self.peak_main = max(self.peak_main, rss_main)
            self.peak_tree = max(self.peak_tree, tree)
            self.hwm_main = max(self.hwm_main, vm_hwm(self.pid))
            time.sleep(self.period)

    def stop(self):
        self._stop_event.set()
        self.join()


def median_run(rows, key):
    """A copy of the row of median ``key`` among repeats of one case (its other columns
    are that run's), with the number of ``runs``."""
    ranked = sorted(rows, key=lambda r: r[key])
    row = dict(ranked[len(ranked) // 2])
    row["runs"] = len(rows)
    return row


def median_time(fn, repeats):
    """(result of the last call, median wall time [s], median CPU time of this thread [s])
    of ``repeats`` calls of ``fn``."""
    times, cpu, out = [], [], None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.thread_time()
        out = fn()
        cpu.append(time.thread_time() - c0)
        times.append(time.perf_counter() - t0)
    return out, statistics.median(times), statistics.median(cpu)
