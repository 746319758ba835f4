"""Many flights on a Dask cluster: every key-frame of every flight is one task.

    from distributed import Client
    from skysweep.distributed import run_flights
    run_flights(["flights/"], "out/", client=Client("tcp://HOST:8786"), full=True)

A flight is a folder with sparse/ (COLMAP model) and images/ (the layout `skysweep synth flight`
writes); a folder without them stands for its sub-folders that have them. Each task runs one
key-frame with the library's KeyFrameJob and writes OUT/<flight>/<frame>/ atomically, with the
same bytes as `skysweep run --sparse F/sparse --images F/images --out OUT/<flight>`. When all
key-frames of a flight are done, OUT/<flight>/summary.json and report.html are written.

- Resumable: a key-frame is done when its folder exists and its record
  OUT/.skysweep-distributed/<flight>/<frame>.json (written after the folder) does; a re-run
  skips done key-frames, redoes anything else (a half-written folder is never renamed into
  place, so it is never taken as done).
- Fault tolerant: a worker that dies mid-task loses only that attempt; Dask reruns the task on
  another worker and the outputs are the same bytes.
- Threads: each task's library threads = the host's cores / the Dask threads of the workers on
  that host (at least 1), so workers do not oversubscribe the cores.
- The detector is loaded once per worker process (the library caches it per model); the client
  only checks that the model is there, so it loads no LibTorch.
- Start-up: the workers of a LocalCluster are forked from a fork server (Linux; `start_method`)
  that has skysweep and Dask imported, and a re-run with nothing to do starts no cluster.

Shared storage: the workers read the flights and write OUT at the same paths as the client.
"""

import contextlib
import json
import os
import shutil
import sys
import threading
import time
from dataclasses import dataclass, field

import skysweep

from .progress import ProgressBar

STATE_DIR = ".skysweep-distributed"

# How the worker processes of local_cluster() start. On Linux they are forked from a fork server:
# a fresh interpreter, started once, that imports Dask, numpy and skysweep and holds no threads,
# so each worker (and each replacement of a dead one) is up in a fraction of a second with those
# imports done. Forking the client itself would be faster still but is unsafe: the client runs
# the cluster's event-loop thread and may have run the library (TBB, OpenMP threads), whose
# locks and thread pools a forked child inherits broken, and such a worker can hang.
DEFAULT_START_METHOD = "forkserver" if sys.platform.startswith("linux") else "spawn"

# What the fork server imports before it forks the workers.
_FORKSERVER_PRELOAD = ("distributed", "dask", "numpy", "skysweep", "skysweep.distributed")

# Fields of RunOptions a flight run may set (paths are per flight).
_RUN_FIELDS = (
    "model_path",
    "key_every",
    "score_threshold",
    "detect_scale",
    "full",
    "compare_full",
    "min_depth",
    "max_depth",
    "num_threads",
    "write_report",
)


@dataclass
class KeyFrame:
    flight: str
    name: str  # reference image name
    index: int  # position in the sequence
    out_subdir: str


@dataclass
class Flight:
    name: str  # OUT/<name>
    path: str
    sparse_dir: str
    images_dir: str
    out_dir: str
    rois_dir: str = ""
    key_frames: list = field(default_factory=list)
    done: dict = field(default_factory=dict)  # out_subdir -> record (dict)

    def todo(self):
        return [k for k in self.key_frames if k.out_subdir not in self.done]


@dataclass
class RunReport:
    flights: list
    key_frames_total: int
    key_frames_run: int
    key_frames_skipped: int
    wall_s: float
    compute_s: float  # sum over the tasks run of the time inside the library
    cpu_s: float  # sum of the CPU time of the tasks' threads inside the library
    task_s: float  # sum over the tasks run of the worker-side task time
    retried: int  # tasks rescheduled because their worker died (-1: unknown)
    plan_s: float = 0.0  # planning (reading the flights' models, checking what is done)
    finish_s: float = 0.0  # after the last key-frame: the flights' summary.json / report.html

    @property
    def key_frames_per_s(self):
        return self.key_frames_run / self.wall_s if self.wall_s > 0 else 0.0


def _is_flight(path):
    return os.path.isdir(os.path.join(path, "sparse")) and os.path.isdir(os.path.join(path, "images"))


def find_flights(paths):
    """(name, path) of the flights among `paths`: each a flight folder or a folder of them
    (sorted by name). ValueError for paths that hold no flight or for duplicate names."""
    found = []
    for p in paths:
        p = os.path.abspath(str(p))
        if not os.path.isdir(p):
            raise FileNotFoundError(f"{p}: no such flight folder")
        if _is_flight(p):
            found.append(p)
            continue
        subs = sorted(
            os.path.join(p, d) for d in os.listdir(p) if _is_flight(os.path.join(p, d))
        )
        if not subs:
            raise ValueError(f"{p}: neither a flight (sparse/ and images/) nor a folder of flights")
        found.extend(subs)
    names = {}
    for p in found:
        n = os.path.basename(p)
        if n in names:
            raise ValueError(f"two flights named '{n}': {names[n]} and {p}")
        names[n] = p
    return [(n, p) for n, p in names.items()]


def _record_path(out_dir, flight, out_subdir):
    return os.path.join(out_dir, STATE_DIR, flight, out_subdir + ".json")


def _write_atomically(path, text):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f"{path}.tmp-{os.getpid()}-{threading.get_ident()}"
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _read_record(out_dir, flight, key_frame):
    """The record of a done key-frame, or None (no record, unreadable, or no folder)."""
    path = _record_path(out_dir, flight, key_frame.out_subdir)
    if not os.path.isdir(os.path.join(out_dir, flight, key_frame.out_subdir)):
        return None
    try:
        with open(path) as f:
            rec = json.load(f)
    except (OSError, ValueError):
        return None
    if rec.get("name") != key_frame.name or "summary" not in rec:
        return None
    return rec


def _options_dict(flight, options, num_threads):
    d = {k: v for k, v in options.items() if k in _RUN_FIELDS}
    d.update(
        sparse_dir=flight.sparse_dir,
        images_dir=flight.images_dir,
        out_dir=flight.out_dir,
        rois_dir=flight.rois_dir,
    )
    if num_threads is not None:
        d["num_threads"] = num_threads
    return d


def _make_run_options(d, depth_json):
    o = skysweep.RunOptions(**d)
    if depth_json:
        o.depth = skysweep.DepthOptions.from_json(depth_json)
    return o


# --- worker side ------------------------------------------------------------------------------

# Per process: options key -> (KeyFrameJob, its lock); the detector is cached by the library. A
# KeyFrameJob is not thread-safe: with several Dask threads per worker, the tasks of one job take
# turns (its lock), those of different jobs run side by side.
_JOBS = {}
_JOBS_LOCK = threading.Lock()
_MAX_JOBS = 8


def _job(options, depth_json):
    """The cached (KeyFrameJob, lock) of these options."""
    key = json.dumps([options, depth_json], sort_keys=True)
    with _JOBS_LOCK:
        entry = _JOBS.pop(key, None)
        if entry is None:
            entry = (skysweep.KeyFrameJob(_make_run_options(options, depth_json)),
                     threading.Lock())
        _JOBS[key] = entry  # most recently used last
        while len(_JOBS) > _MAX_JOBS:
            _JOBS.pop(next(iter(_JOBS)))
    return entry


def _worker_address():
    """The address of the Dask worker running this task, or None outside one."""
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return None


def _threads_here(threads_by_worker):
    return threads_by_worker.get(_worker_address(), 1)


# Functions every task calls first, in its worker. Empty in use: a seam for the tests, which
# install one in the running workers with Client.run (a worker that replaces a dead one starts
# without it).
_TASK_HOOKS = []


def run_key_frame(options, depth_json, index, threads_by_worker=None):
    """Dask task: process key-frame `index` of one flight (KeyFrameJob.run) and return its
    record (summary JSON text, timings) and the worker's address."""
    t0 = time.perf_counter()
    if threads_by_worker is not None and "num_threads" not in options:
        options = dict(options, num_threads=_threads_here(threads_by_worker))
    job, lock = _job(options, depth_json)
    for hook in _TASK_HOOKS:
        hook()
    with lock:
        t1, c1 = time.perf_counter(), time.thread_time()
        summary = job.run(index)
        t2, c2 = time.perf_counter(), time.thread_time()
    return {
        "summary": summary,
        "compute_s": t2 - t1,
        "cpu_s": c2 - c1,  # this thread's CPU time (all of it with num_threads = 1)
        "task_s": t2 - t0,
        "pid": os.getpid(),
        "worker": _worker_address(),
    }


def finish_flight(options, depth_json, summaries, total_s, threads_by_worker=None):
    """Dask task: summary.json and report.html of a flight whose key-frames are done; removes
    temporary folders left by attempts that died. Uses the key-frame tasks' job (and detector)
    of this process when there is one."""
    if threads_by_worker is not None and "num_threads" not in options:
        options = dict(options, num_threads=_threads_here(threads_by_worker))
    out_dir = options["out_dir"]
    for entry in os.listdir(out_dir):
        if entry.startswith(".") and ".tmp-" in entry:
            shutil.rmtree(os.path.join(out_dir, entry), ignore_errors=True)
    opts = dict(options)
    job, lock = _job(opts, depth_json)
    with lock:
        job.write_run_files(summaries, total_s)
    return out_dir


# --- client side ------------------------------------------------------------------------------


def _planning_options(d, depth_json):
    """RunOptions that list the key-frames of `d` (they depend only on the images and
    key_every) without loading the detector: checks the model file the tasks will load and
    turns detection off (the job validates the rest, which full=True leaves as it is)."""
    o = _make_run_options(d, depth_json)
    if o.full or o.rois_dir:
        return o
    if not skysweep.HAVE_TORCH:
        raise RuntimeError("this skysweep was built without LibTorch (SKYSWEEP_WITH_TORCH=OFF): "
                           "the detector is unavailable; full-image depth or RoI files need none")
    model = o.model_path or skysweep.default_model_path()
    if not model:
        raise ValueError(
            "model_path is required: no shipped detector model was found (see models/)")
    if not os.path.isfile(model):
        raise FileNotFoundError(f"{model}: cannot open model file")
    o.full = True
    o.compare_full = False
    return o


def plan_flights(flights, out_dir, rois_subdir="", **options):
    """Flights with their key-frames and the records of those already done."""
    out_dir = os.path.abspath(str(out_dir))
    depth_json = options.get("depth_json", "")
    plans = []
    for name, path in find_flights(flights):
        f = Flight(
            name=name,
            path=path,
            sparse_dir=os.path.join(path, "sparse"),
            images_dir=os.path.join(path, "images"),
            out_dir=os.path.join(out_dir, name),
            rois_dir=os.path.join(path, rois_subdir) if rois_subdir else "",
        )
        job = skysweep.KeyFrameJob(_planning_options(_options_dict(f, options, None), depth_json))
        for t in job.plan():
            k = KeyFrame(flight=name, name=t["name"], index=t["index"], out_subdir=t["out_subdir"])
            f.key_frames.append(k)
            rec = _read_record(out_dir, name, k)
            if rec is not None:
                f.done[k.out_subdir] = rec
        plans.append(f)
    return plans


def _threads_by_worker(client):
    """Library threads per task for each worker: host cores / Dask threads on that host."""
    info = client.scheduler_info()["workers"]
    cores = client.run(os.cpu_count)
    per_host = {}
    for addr, w in info.items():
        per_host.setdefault(w["host"], []).append(addr)
    out = {}
    for host, addrs in per_host.items():
        total = sum(info[a]["nthreads"] for a in addrs)
        host_cores = max(cores.get(a) or 1 for a in addrs)
        for a in addrs:
            out[a] = max(1, host_cores // max(1, total))
    return out


@contextlib.contextmanager
def local_cluster(n_workers=1, threads_per_worker=1, dashboard_address=":8787", start_method=None):
    """A LocalCluster of `n_workers` worker processes, each under a nanny that restarts it when
    it dies, as run_flights(local=N) and `--local N` use it; closed when the block ends.
    dashboard_address: Dask's dashboard (when bokeh is installed); None for none.

    start_method: how the worker processes start ('forkserver', 'spawn' or 'fork'); the
    default on Linux forks them from a fork server that has skysweep and Dask imported (a worker
    is up in a fraction of a second) and spawns them elsewhere. 'fork' copies this process and is
    safe only while it has run no library threads (TBB, OpenMP) and holds no locks. The method
    stays in force while the block runs, so restarted workers start the same way.
    """
    import dask
    from distributed import LocalCluster

    method = start_method or DEFAULT_START_METHOD
    with dask.config.set({"distributed.worker.multiprocessing-method": method}):
        start_fork_server(method)
        cluster = LocalCluster(
            n_workers=int(n_workers),
            threads_per_worker=threads_per_worker,
            processes=True,
            dashboard_address=dashboard_address,
        )
        try:
            yield cluster
        finally:
            cluster.close()


def start_fork_server(start_method=None):
    """Starts the fork server of local_cluster's workers now, in the background, when they are
    to be forked from one (the default on Linux): it imports Dask, numpy and skysweep while this
    process goes on, so the workers fork from it at once when the cluster starts. Its modules are
    fixed when it starts (once per process); Dask's own list would lack skysweep. No-op for the
    other start methods or when the server runs."""
    import multiprocessing
    import multiprocessing.forkserver

    if (start_method or DEFAULT_START_METHOD) != "forkserver":
        return
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload([m for m in _FORKSERVER_PRELOAD if _importable(m)])
    multiprocessing.forkserver.ensure_running()


def _importable(module):
    import importlib.util

    return importlib.util.find_spec(module.split(".")[0]) is not None


def _nothing_to_do(plans):
    """True when every key-frame is done and every flight's run files are written."""
    return all(
        not f.todo() and _finished_matches(
            _finished_path(os.path.dirname(f.out_dir), f.name), f)
        for f in plans
    )


def run_flights(
    flights,
    out_dir,
    client=None,
    scheduler=None,
    local=None,
    threads_per_worker=1,
    rois_subdir="",
    depth=None,
    progress=True,
    dashboard_address=":8787",
    start_method=None,
    **options,
):
    """Processes every key-frame of `flights` (flight folders or folders of them) into
    out_dir/<flight>/ on a Dask cluster: `client` (a distributed.Client), or `scheduler` (its
    address), or `local` = number of worker processes of a LocalCluster on this machine.

    options: the fields of RunOptions (full, model_path, key_every, score_threshold,
    detect_scale, compare_full, min_depth, max_depth, write_report; num_threads fixes the
    library threads per task instead of the automatic share). rois_subdir: RoI files in
    <flight>/<rois_subdir>/ instead of the detector. depth: DepthOptions or a dict of its fields.
    dashboard_address and start_method: the LocalCluster of `local` (see local_cluster). Starts
    no cluster when there is nothing to do. Returns a RunReport.
    """
    if depth is not None and not isinstance(depth, skysweep.DepthOptions):
        depth = skysweep.DepthOptions(**depth)
    depth_json = depth.to_json() if depth is not None else ""
    unknown = set(options) - set(_RUN_FIELDS)
    if unknown:
        raise ValueError(f"unknown run options: {', '.join(sorted(unknown))}")
    if depth is not None:  # fail before anything is planned or started
        err = skysweep.RunOptions(sparse_dir="-", images_dir="-", out_dir="-", depth=depth).validate()
        if err:
            raise ValueError(err)

    t_start = time.perf_counter()
    plans = plan_flights(flights, out_dir, rois_subdir=rois_subdir, depth_json=depth_json, **options)
    plan_s = time.perf_counter() - t_start
    total = sum(len(f.key_frames) for f in plans)
    skipped = sum(len(f.done) for f in plans)

    if client is None and _nothing_to_do(plans):
        return RunReport(
            flights=[f.name for f in plans], key_frames_total=total, key_frames_run=0,
            key_frames_skipped=skipped, wall_s=time.perf_counter() - t_start, compute_s=0.0,
            cpu_s=0.0, task_s=0.0, retried=0, plan_s=plan_s,
        )
    if client is None and not scheduler:
        start_fork_server(start_method)  # its imports overlap Dask's import and scheduler start
    from distributed import Client

    with contextlib.ExitStack() as own:
        if client is None:
            if scheduler:
                client = Client(scheduler)
            else:
                cluster = own.enter_context(local_cluster(
                    local or 1, threads_per_worker, dashboard_address, start_method))
                client = Client(cluster)
            own.callback(client.close)  # before the cluster closes
            if progress and client.dashboard_link:
                print(f"Dask dashboard: {client.dashboard_link}", file=sys.stderr)
        report = _run(client, plans, depth_json, options, total, skipped, t_start, progress)
        report.plan_s = plan_s
        return report


def _run(client, plans, depth_json, options, total, skipped, t_start, progress):
    from distributed import as_completed

    out_root = os.path.dirname(plans[0].out_dir) if plans else ""
    threads = None if "num_threads" in options else _threads_by_worker(client)
    bar = ProgressBar("key-frames", total, enabled=progress)
    bar.update(skipped)
    futures = {}
    for f in plans:
        opts = _options_dict(f, options, None)
        for k in f.todo():
            fut = client.submit(
                run_key_frame, opts, depth_json, k.index, threads, pure=False,
                key=f"skysweep-kf-{f.name}-{k.out_subdir}-{os.urandom(4).hex()}",
            )
            futures[fut] = (f, k)
    finish = []
    by_name = {f.name: f for f in plans}
    pending_finish = {f.name for f in plans}
    ran = {f.name for f in plans if f.todo()}

    def maybe_finish(f, worker=None):
        if f.name not in pending_finish or f.todo():
            return
        pending_finish.discard(f.name)
        marker = _finished_path(out_root, f.name)
        if f.name not in ran and _finished_matches(marker, f):
            return  # a second run: nothing to do
        summaries = [f.done[k.out_subdir]["summary"] for k in f.key_frames]
        total_s = time.perf_counter() - t_start
        opts = _options_dict(f, options, None)
        # On the worker of the flight's last key-frame, whose job and detector are loaded.
        fut = client.submit(finish_flight, opts, depth_json, summaries, total_s, threads,
                            pure=False, workers=[worker] if worker else None,
                            allow_other_workers=True)
        finish.append((fut, f, marker))

    for f in plans:
        maybe_finish(f)
    compute_s = task_s = cpu_s = 0.0
    done = skipped
    failures = []
    t_last = time.perf_counter()
    for fut in as_completed(list(futures)):
        f, k = futures[fut]
        try:
            rec = fut.result()
        except Exception as e:  # noqa: BLE001 - reported below, the other key-frames go on
            failures.append(f"{f.name}/{k.name}: {e}")
            pending_finish.discard(f.name)
            continue
        worker = rec.pop("worker", None)
        rec["name"] = k.name
        _write_atomically(_record_path(out_root, f.name, k.out_subdir), json.dumps(rec))
        f.done[k.out_subdir] = rec
        compute_s += rec["compute_s"]
        cpu_s += rec["cpu_s"]
        task_s += rec["task_s"]
        done += 1
        bar.update(done, f"{f.name}/{k.out_subdir}")
        maybe_finish(by_name[f.name], worker)
        t_last = time.perf_counter()
    for fut, f, marker in finish:
        fut.result()
        _write_atomically(marker, json.dumps([k.name for k in f.key_frames]))
    bar.finish()
    if failures:
        raise RuntimeError(
            f"{len(failures)} key-frame(s) failed (the others are done; run again to retry): "
            + "; ".join(failures[:5])
        )
    retried = _count_retries(client, futures)
    end = time.perf_counter()
    return RunReport(
        flights=[f.name for f in plans],
        key_frames_total=total,
        key_frames_run=len(futures),
        key_frames_skipped=skipped,
        wall_s=end - t_start,
        compute_s=compute_s,
        cpu_s=cpu_s,
        task_s=task_s,
        retried=retried,
        finish_s=end - t_last,
    )


def _finished_path(out_root, flight):
    return os.path.join(out_root, STATE_DIR, flight, "finished.json")


def _finished_matches(marker, flight):
    """True when the flight's run files were written for exactly its current key-frames."""
    try:
        with open(marker) as f:
            names = json.load(f)
    except (OSError, ValueError):
        return False
    return names == [k.name for k in flight.key_frames] and os.path.isfile(
        os.path.join(flight.out_dir, "summary.json")
    )


def _count_retries(client, futures):
    """Tasks the scheduler rescheduled because a worker died while it held them."""
    keys = {fut.key for fut in futures}

    def count(dask_scheduler, keys=keys):
        n = 0
        for key in keys:
            ts = dask_scheduler.tasks.get(key)
            if ts is not None and getattr(ts, "suspicious", 0) > 0:
                n += 1
        return n

    try:
        return client.run_on_scheduler(count)
    except Exception:  # an older scheduler without the field: unknown
        return -1
