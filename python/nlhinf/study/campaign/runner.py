"""Running a campaign on Dask: the cluster, the chunk tasks, results written as they arrive.

:func:`run_campaign` checks the campaign and designs its controller, opens the output folder
(new, or ``resume=True`` to finish an interrupted one), connects to a Dask cluster — an
embedded :class:`dask.distributed.LocalCluster` (one single-threaded worker process per core, or
``workers``) or the existing scheduler at ``scheduler`` — and submits one task per missing
chunk (:func:`nlhinf.study.campaign.engine.monte_carlo_chunk`). Dask's scheduler places the
tasks, and re-runs those of a worker that dies; this client writes each chunk's Parquet file
the moment its result arrives, so a campaign killed at any point keeps every finished chunk
and ``resume`` recomputes only the rest. Results do not depend on the workers, the chunk size
or the order of completion: run i's values come from its own seed, and each run is simulated
alone.
"""

from __future__ import annotations

import logging
import os
import socket
import uuid
import warnings
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from ... import _validate as check
from ..._files import shown_path
from .engine import evaluate, monte_carlo_chunk
from .plan import CampaignPlan, nlhinf_version
from .progress import CampaignProgress
from .store import LOCK_NAME, CampaignStore, lock_folder
from .summary import write_summary
from .uncertainty import shown_key
from .worst_case import WorstCaseResult, concat_columns, worst_case_search


class CampaignRunError(RuntimeError):
    """The campaign could not run to its end: the cluster is unreachable, has no worker, runs
    another nlhinf version, or a chunk failed. The chunks already written stay on disk."""


class CampaignWarning(UserWarning):
    """Something a resume found and repaired (a damaged or foreign chunk, computed again)."""


#: Chunk tasks in flight per worker: enough to keep every worker busy, few enough that a
#: campaign of any size costs the client and the scheduler the same memory.
IN_FLIGHT_PER_WORKER = 4


@dataclass
class CampaignResult:
    """A finished campaign: its folder, plan, summary (the dict of summary.json) and the
    worst-case search result (None when none was asked)."""

    out: Path
    plan: CampaignPlan
    summary: dict | None
    worst_case: object = None
    computed_chunks: int = 0

    def table(self, columns=None):
        """Every run as one pyarrow Table sorted by run (``columns``: a subset)."""
        return CampaignStore(self.out, self.plan).table(columns)

    def to_pandas(self):
        """The runs as a pandas DataFrame (pandas is optional)."""
        return self.table().to_pandas()


def _brief(exc) -> str:
    """An exception's message on one line, at most 200 characters."""
    text = " ".join(str(exc).split())
    return text if len(text) <= 200 else text[:197] + "..."


def _cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def _worker_probe():
    """Run on every worker (which imports this module, so nlhinf, to run it): its nlhinf."""
    return {"version": nlhinf_version(), "path": str(Path(__file__).resolve().parents[2])}


@contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None, timeout: float = 60.0):
    """A dask.distributed Client: on an embedded LocalCluster (``scheduler=None``; ``workers``
    single-threaded worker processes, default one per core) or on the scheduler at that address
    (waiting for ``workers`` workers, default at least one)."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise CampaignRunError(
            'campaigns need dask.distributed and pyarrow: pip install "nlhinf[campaign]" '
            '(or pip install "dask[distributed]" pyarrow)'
        ) from None
    if scheduler is None:
        n = workers or _cores()
        try:
            with _children_ignore_sigint():
                cluster = LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=":0",
                    silence_logs=logging.CRITICAL,
                )
        except Exception as exc:  # noqa: BLE001 - whatever stops the cluster from starting, say it in one line
            raise CampaignRunError(f"the local Dask cluster did not start: {type(exc).__name__}: {exc}") from None
        try:
            client = Client(cluster)
            try:
                yield client
            finally:
                client.close()
        finally:
            cluster.close()
        return
    _probe_address(scheduler, timeout)
    try:
        client = Client(scheduler, timeout=f"{timeout:g}s")
    except (OSError, TimeoutError) as exc:
        raise CampaignRunError(f"--scheduler {shown_key(scheduler)}: cannot connect ({_brief(exc)})") from None
    except ValueError as exc:
        raise CampaignRunError(f"--scheduler {shown_key(scheduler)}: not a scheduler address ({_brief(exc)})") from None
    try:
        try:
            client.wait_for_workers(workers or 1, timeout=timeout)
        except TimeoutError:
            have = len(client.scheduler_info().get("workers", {}))
            raise CampaignRunError(
                f"--scheduler {shown_key(scheduler)}: {have} worker(s) connected within {timeout:g} s, "
                f"{workers or 1} needed"
            ) from None
        yield client
    finally:
        client.close()


@contextmanager
def _children_ignore_sigint():
    """SIGINT ignored while the embedded cluster starts its worker processes, which inherit
    that (an ignored signal stays ignored across exec, and Python then installs no handler):
    Ctrl-C at a terminal reaches the whole process group, and the workers would each print a
    traceback; this process alone handles it and closes the cluster. Only the main thread can
    change handlers; elsewhere nothing changes."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _probe_address(scheduler: str, timeout: float) -> None:
    """For a ``tcp://host:port`` (or ``host:port``) address: one plain TCP connection first, so
    that a closed port or an unknown host fails at once with its reason (Dask's client retries
    until its timeout). Other protocols are left to Dask."""
    address = scheduler[len("tcp://") :] if scheduler.startswith("tcp://") else scheduler
    if "://" in address:
        return
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit() or not host:
        return  # not host:port: Dask's own message
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=min(timeout, 10.0)):
            pass
    except (OSError, OverflowError) as exc:
        reason = getattr(exc, "strerror", None) or _brief(exc) or type(exc).__name__
        raise CampaignRunError(
            f"--scheduler {shown_key(scheduler)}: cannot connect ({reason}); is a Dask scheduler running there?"
        ) from None


def _check_workers(client) -> None:
    """Every worker must import the same nlhinf as this process."""
    here = _worker_probe()["version"]
    try:
        info = client.run(_worker_probe)
    except Exception as exc:  # noqa: BLE001 - a worker that cannot import nlhinf raises anything
        raise CampaignRunError(
            f"the Dask workers cannot run nlhinf: {type(exc).__name__}: {_brief(exc)} (install nlhinf on every worker)"
        ) from None
    for addr, w in info.items():
        if w["version"] != here:
            raise CampaignRunError(
                f"worker {addr} has nlhinf {w['version']}, this process {here}: install the same "
                "version on every worker"
            )


class DaskEvaluator:
    """Evaluates given points (the worst-case search) as chunk tasks on the cluster."""

    def __init__(self, client, plan: CampaignPlan):
        self.client = client
        self.plan = plan
        self.plan_ref = plan_future(client, plan, uuid.uuid4().hex[:8])

    def __call__(self, runs, seeds, given) -> dict:
        step = self.plan.chunk_runs
        futures = [
            self.client.submit(
                _evaluate_columns,
                self.plan_ref,
                runs[a : a + step],
                seeds[a : a + step],
                given[a : a + step],
                pure=False,
            )
            for a in range(0, len(runs), step)
        ]
        parts = self.client.gather(futures)
        return concat_columns(parts)


def _the_plan(plan):
    return plan


def plan_future(client, plan: CampaignPlan, token: str):
    """The plan as the result of a task: the scheduler keeps it once (not in every chunk task),
    each worker fetches it once, and a worker that dies takes nothing with it that cannot be
    recomputed (unlike scattered data)."""
    return client.submit(_the_plan, plan, key=f"nlhinf-plan-{plan.digest[:12]}-{token}", pure=False)


def _evaluate_columns(plan, runs, seeds, given):
    return evaluate(plan, runs, seeds, given)["columns"]


def checked_cluster_arguments(scheduler, workers, chunk_runs) -> tuple[int | None, int | None]:
    """(workers, chunk_runs) of :func:`~.spec.run_campaign`, checked (TypeError/ParameterError)."""
    if scheduler is not None and not isinstance(scheduler, str):
        raise TypeError(f"scheduler={scheduler!r}: must be an address string like 'tcp://127.0.0.1:8786'")
    if workers is not None:
        workers = check.integer(workers, "workers", minimum=1, maximum=4096)
    if chunk_runs is not None:
        chunk_runs = check.integer(chunk_runs, "chunk_runs", minimum=1, maximum=100_000)
    return workers, chunk_runs


def expected_workers(scheduler: str | None, workers: int | None, client) -> int | None:
    """The workers a plan sizes its chunks for: those asked, else the cores of an embedded
    cluster (None for a cluster that is not ours: its size is not known before it connects)."""
    return workers or (_cores() if scheduler is None and client is None else None)


def run_plan(
    plan: CampaignPlan,
    out,
    *,
    chunk_runs_given: bool = False,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    worst_case: bool = True,
    progress: CampaignProgress | bool | None = None,
    source_text: str | None = None,
    client=None,
    on_chunk=None,
    summarize: bool = True,
    connect_timeout: float = 30.0,
) -> CampaignResult:
    """Run (or, with ``resume``, finish) a planned campaign into the folder ``out``: the
    arguments of :func:`~.spec.run_campaign` (checked there); ``chunk_runs_given``: the chunk
    size was asked for (a resume must then find the same)."""
    out = Path(out)
    if not resume:
        CampaignStore.check_new(out)  # before the lock creates the folder: a refusal writes nothing
    lock, created = lock_folder(out)
    try:
        store, plan = _open_store(out, plan, resume, chunk_runs_given, created)
        run = _Run(plan, out, store, _progress_line(progress, plan.runs), on_chunk)
        want_search = worst_case and plan.worst_case is not None
        try:
            if run.store is not None and not run.store.missing() and not want_search:
                pass  # a finished campaign: only the summary is made again
            elif client is not None:
                run.compute(client, source_text, want_search)
            else:
                with dask_client(scheduler, workers, timeout=connect_timeout) as cl:
                    run.compute(cl, source_text, want_search)
            summary = run.summarize() if summarize else None
        except BaseException:
            if run.store is None:  # no campaign was started here (the cluster failed first): leave nothing
                _remove_lock_and_folders(out, created)
            raise
        finally:
            run.progress.close()
        return CampaignResult(out=out, plan=plan, summary=summary, worst_case=run.search, computed_chunks=run.computed)
    finally:
        lock.close()  # releases the lock


def _open_store(out: Path, plan: CampaignPlan, resume: bool, chunk_runs_given: bool, created: list):
    """(store, plan) once the folder's lock is held: the interrupted campaign's store and its plan
    (with its chunk size) for a resume, else (None, plan) for a new campaign (its store is made
    once the cluster runs). A refusal leaves the folder as it was."""
    try:
        if not resume:
            CampaignStore.check_new(out)  # again, under the lock: another start may have come first
            return None, plan
        store = CampaignStore.open_for_resume(out, plan, chunk_runs_given=chunk_runs_given)
        for path, reason, aside in store.rejected:
            warnings.warn(
                f"{shown_path(path)}: {reason}; computing it again (the file is kept as {aside.name})",
                CampaignWarning,
                stacklevel=4,
            )
        return store, store.plan
    except BaseException:
        if created or not resume:  # no campaign of this process here: leave the folder as it was
            _remove_lock_and_folders(out, created)
        raise


def _progress_line(progress: CampaignProgress | bool | None, runs: int) -> CampaignProgress:
    """The progress line asked for (None: on a terminal only; True: always; False: none)."""
    if progress is None or progress is True:
        return CampaignProgress(runs, enabled=None if progress is None else True)
    if progress is False:
        return CampaignProgress(runs, enabled=False)
    return progress


@dataclass
class _Run:
    """A campaign running in its locked folder: its store once made, what it computed."""

    plan: CampaignPlan
    out: Path
    store: CampaignStore | None
    progress: CampaignProgress
    on_chunk: Callable | None
    computed: int = 0
    search: WorstCaseResult | None = None

    def compute(self, client, source_text: str | None, want_search: bool) -> None:
        """The missing chunks on the cluster (the store made first for a new campaign), then the
        worst-case search when asked."""
        plan = self.plan
        _check_workers(client)
        if self.store is None:
            self.store = CampaignStore.create(self.out, plan, source_text)
        missing = self.store.missing()
        self.progress.start(plan.runs - sum(plan.chunk_range(i)[1] - plan.chunk_range(i)[0] for i in missing))
        self.computed = _run_chunks(client, plan, self.store, missing, self.progress, self.on_chunk)
        if want_search:
            self.progress.note("worst-case search: first generation")
            self.search = worst_case_search(
                plan, self.store.table(), evaluator=DaskEvaluator(client, plan), progress=self.progress
            )

    def summarize(self) -> dict:
        """summary.md/.json and the figures; the files of an earlier summary it no longer makes
        (e.g. worst_case.* after --no-worst-case) removed."""
        self.progress.note("campaign: summary")
        before = _summary_files(self.out)
        summary = write_summary(self.out, self.plan, self.store, self.search)
        for name in sorted(before - set(summary["files"])):
            (self.out / name).unlink(missing_ok=True)
        return summary


def _summary_files(out: Path) -> set:
    """The files the folder's previous summary.json lists (as written by write_summary): plain
    names of files in ``out`` only, so nothing else is ever removed."""
    import json

    try:
        listed = json.loads((out / "summary.json").read_text()).get("files", [])
    except (OSError, ValueError, AttributeError):
        return set()
    return {
        n for n in listed if isinstance(n, str) and n == Path(n).name and not n.startswith(".") and (out / n).is_file()
    }


def _remove_lock_and_folders(out: Path, created: list) -> None:
    """A start that made no campaign leaves nothing: the lock file and the folders made for it
    (removed while the lock is still held)."""
    (out / LOCK_NAME).unlink(missing_ok=True)
    for d in reversed(created):
        try:
            d.rmdir()
        except OSError:
            pass


def _run_chunks(client, plan: CampaignPlan, store: CampaignStore, missing: list, progress, on_chunk) -> int:
    """Submit the missing chunks, write each as it completes; returns how many were written."""
    from dask.distributed import as_completed

    if not missing:
        return 0
    token = uuid.uuid4().hex[:8]
    plan_ref = plan_future(client, plan, token)
    meta: dict = {}
    pending = iter(missing)

    def submit():
        i = next(pending, None)
        if i is None:
            return None
        start, stop = plan.chunk_range(i)
        fut = client.submit(
            monte_carlo_chunk,
            plan_ref,
            start,
            stop,
            key=f"nlhinf-campaign-{plan.digest[:12]}-{token}-{i}",
            pure=False,
            priority=-i,
        )
        meta[fut.key] = (i, stop - start, fut)
        return fut

    # a bounded window of chunks in flight, refilled as they complete: submitting every chunk at
    # once would cost memory in proportion to the campaign (a million futures before the first result)
    try:
        n_workers = max(1, len(client.scheduler_info().get("workers", {})))
    except Exception:  # noqa: BLE001 - a client without scheduler info: a modest window
        n_workers = 1
    window = [f for f in (submit() for _ in range(IN_FLIGHT_PER_WORKER * n_workers)) if f is not None]
    written = 0
    queue = as_completed(window)
    try:
        for fut in queue:
            i, count, _ = meta.pop(fut.key)
            first, last = plan.chunk_range(i)
            try:
                # fetched here, not by as_completed: if the worker holding the result dies before it
                # arrives, the scheduler computes the chunk again and result() waits for it
                result = fut.result()
            except Exception as exc:  # noqa: BLE001 - the task's own error (or a cancellation), named
                raise CampaignRunError(
                    f"chunk {i} (runs {first}..{last - 1}) failed: {type(exc).__name__}: "
                    f"{_brief(exc)}; the finished chunks are on disk: fix the cause and resume"
                ) from None
            path = store.write_chunk(i, result)
            written += 1
            fut.release()
            nxt = submit()
            if nxt is not None:
                queue.add(nxt)
            progress.update(count)
            if on_chunk is not None:
                on_chunk(i, path)
    except (CampaignRunError, OSError, KeyboardInterrupt):
        raise
    except Exception as exc:  # noqa: BLE001 - the scheduler went away, a comm broke: one line, and resume
        raise CampaignRunError(
            f"the Dask cluster failed after {written} of {len(missing)} chunks: {type(exc).__name__}: "
            f"{_brief(exc)}; the finished chunks are on disk: resume"
        ) from None
    finally:
        for _, _, fut in meta.values():
            if not fut.done():
                fut.cancel()
    return written
