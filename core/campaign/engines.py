"""Where a campaign's runs execute: a pool of local processes, or a Ray cluster.

Both engines take the same :class:`~core.campaign.spec.CampaignSpec` and run indices, call the same
:func:`~core.campaign.runner.safe_run` for each, and hand every finished row to ``on_row`` as soon as
it exists (the caller appends it to ``results.jsonl``). Rows arrive in completion order.

:class:`LocalEngine` starts ``workers`` processes, each forked from a clean server process that has
imported the simulation once (``forkserver``: no state of the parent leaks in, and a new worker
starts in milliseconds, not the seconds of importing MuJoCo, Pinocchio and Spot). The parent gives each worker one index at a time over its own pipe, so it always knows
which run a worker holds: a worker that dies (a segfault in a native library, ``os._exit``) becomes an
``error`` row for that run naming the exit code, and a new worker takes its place.

:class:`RayEngine` submits one Ray task per run (no retries: a crash is a row, not a second try) to
the cluster at ``address`` (``auto``: the running one; ``local``: a fresh local instance of
``workers`` CPUs; or an already initialised ``ray``) and ships this checkout's ``core`` package with
the job (``runtime_env.py_modules``), so the nodes execute the same code as the driver. Install
with ``pip install 'taskrelax[cluster]'``.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import sys
from multiprocessing.connection import wait
from typing import Callable, Iterable

from core.campaign.runner import error_row, safe_run
from core.campaign.spec import CampaignSpec

RowSink = Callable[[dict], None]


class EngineError(RuntimeError):
    """The engine cannot start (Ray missing, no cluster at the address); the message says how to fix it."""


def _silence_stdout() -> None:
    """Solver chatter in a worker goes nowhere (the parent's stdout carries ``--json``)."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    sys.stdout.flush()
    os.dup2(devnull, 1)
    os.close(devnull)


def _worker(spec: CampaignSpec, conn) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    _silence_stdout()
    while True:
        try:
            index = conn.recv()
        except EOFError:
            return
        if index is None:
            return
        conn.send(safe_run(spec, index))


def _exit_text(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


class LocalEngine:
    """``workers`` local processes (see the module docstring)."""

    name = "local"

    def __init__(self, workers: int):
        self.workers = workers
        self._ctx = mp.get_context("forkserver")
        self._ctx.set_forkserver_preload(["core.campaign.runner"])

    def _start(self, spec: CampaignSpec):
        parent, child = self._ctx.Pipe()
        proc = self._ctx.Process(target=_worker, args=(spec, child), daemon=True)
        proc.start()
        child.close()
        return {"proc": proc, "conn": parent, "index": None}

    def run(self, spec: CampaignSpec, indices: Iterable[int], on_row: RowSink) -> None:
        pending = list(indices)[::-1]
        pool = [self._start(spec) for _ in range(min(self.workers, len(pending)))]
        try:
            while pending or any(w["index"] is not None for w in pool):
                for w in pool:
                    if w["index"] is None and pending:
                        w["index"] = pending.pop()
                        w["conn"].send(w["index"])
                busy = [w for w in pool if w["index"] is not None]
                ready = wait([w["conn"] for w in busy] + [w["proc"].sentinel for w in busy], timeout=1.0)
                for w in busy:
                    if w["conn"] in ready or w["proc"].sentinel in ready:
                        self._collect(spec, pool, w, on_row)
        finally:
            for w in pool:
                self._stop(w)

    def _collect(self, spec: CampaignSpec, pool: list, w: dict, on_row: RowSink) -> None:
        try:
            if w["conn"].poll():
                row = w["conn"].recv()
                w["index"] = None
                on_row(row)
                return
        except (EOFError, OSError):
            pass
        if w["proc"].is_alive():
            return
        w["proc"].join()
        index = w["index"]
        on_row(error_row(spec, index, f"the worker process died while running it ({_exit_text(w['proc'].exitcode)})"))
        w["conn"].close()
        pool[pool.index(w)] = self._start(spec)

    @staticmethod
    def _stop(w: dict) -> None:
        try:
            if w["index"] is None:
                w["conn"].send(None)
        except (OSError, BrokenPipeError):
            pass
        w["proc"].join(timeout=2.0)
        if w["proc"].is_alive():
            w["proc"].terminate()
            w["proc"].join(timeout=2.0)
        w["conn"].close()


def import_ray():
    try:
        import ray
    except ImportError:
        raise EngineError("--ray needs Ray: pip install 'taskrelax[cluster]'") from None
    return ray


class RayEngine:
    """One Ray task per run on the cluster at ``address`` (see the module docstring)."""

    name = "ray"

    def __init__(self, address: str, workers: int):
        self.address = address
        self.workers = workers

    def _connect(self, ray) -> bool:
        """Initialise Ray unless it already is; True when this engine started it."""
        if ray.is_initialized():
            return False
        import core

        kw = dict(runtime_env={"py_modules": [core]}, log_to_driver=False, logging_level="ERROR")
        try:
            if self.address == "local":
                ray.init(num_cpus=self.workers, include_dashboard=False, **kw)
            else:
                ray.init(address=self.address, **kw)
        except (ConnectionError, RuntimeError, ValueError) as e:
            raise EngineError(f"--ray {self.address}: cannot connect to a Ray cluster: {e}") from None
        return True

    def run(self, spec: CampaignSpec, indices: Iterable[int], on_row: RowSink) -> None:
        ray = import_ray()
        started = self._connect(ray)
        try:
            remote = ray.remote(num_cpus=1, max_retries=0)(safe_run)
            spec_ref = ray.put(spec)
            futures = {remote.remote(spec_ref, i): i for i in indices}
            while futures:
                done, _ = ray.wait(list(futures), num_returns=1, timeout=1.0)
                for ref in done:
                    index = futures.pop(ref)
                    try:
                        row = ray.get(ref)
                    except ray.exceptions.RayError as e:
                        last = str(e).strip().splitlines()[-1] if str(e).strip() else type(e).__name__
                        row = error_row(spec, index, f"the Ray worker failed while running it ({type(e).__name__}: {last})")
                    on_row(row)
        finally:
            if started:
                ray.shutdown()
