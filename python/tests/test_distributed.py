"""skysweep.distributed on a LocalCluster of two worker processes over two small flights:
byte-identical to `skysweep run`, a worker dying mid-task loses nothing (its replacement is
forked as `--local` forks its workers), a re-run does nothing and starts no cluster."""

import functools
import json
import os
import re
import shutil
import subprocess
import sys
import threading

import pytest

distributed = pytest.importorskip("distributed")

import skysweep  # noqa: E402
from skysweep.distributed import STATE_DIR, find_flights, local_cluster, run_flights  # noqa: E402
from conftest import skysweep_run, synth_flight  # noqa: E402

FLIGHTS = ("north", "south")
KEY_FRAMES = ("000002", "000003", "000004")


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    root = tmp_path_factory.mktemp("flights")
    for seed, name in enumerate(FLIGHTS, start=11):
        synth_flight(root / name, seed)
    return root


@pytest.fixture(scope="module")
def reference(flights, tmp_path_factory):
    ref = tmp_path_factory.mktemp("reference")
    for name in FLIGHTS:
        skysweep_run(flights / name, ref / name, "--full")
    return ref


def _crash_once(marker):
    """When this attempt claims `marker` (rename), its worker exits `delay` seconds (the file's
    content) into the task."""
    claimed = f"{marker}.claimed-{os.getpid()}"
    try:
        os.rename(marker, claimed)
    except OSError:
        return
    with open(claimed) as f:
        delay = float(f.read().strip() or 0)
    threading.Timer(delay, lambda: os._exit(3)).start()


def _arm_fault(marker):
    """Runs in each worker (Client.run): every task first tries to claim the marker."""
    import skysweep.distributed as d
    d._TASK_HOOKS.append(functools.partial(_crash_once, marker))


@pytest.fixture(scope="module")
def fault_marker(tmp_path_factory):
    return tmp_path_factory.mktemp("fault") / "crash-once"  # claimed by one attempt


@pytest.fixture(scope="module")
def client(fault_marker):
    # The cluster `--local 2` starts (workers forked from a fork server on Linux, so is the
    # restart of a dead one).
    with local_cluster(2, dashboard_address=None) as cluster:
        c = distributed.Client(cluster)
        c.run(_arm_fault, str(fault_marker))
        yield c
        c.close()


def report_images(path):
    return re.findall(r"data:image/png;base64,[A-Za-z0-9+/=]+", path.read_text())


def assert_same_as_reference(out, reference):
    for name in FLIGHTS:
        # `skysweep run` keeps its record for --resume in .skysweep/; not an output.
        ref_entries = sorted(e for e in os.listdir(reference / name) if e != ".skysweep")
        assert sorted(os.listdir(out / name)) == ref_entries  # no temporary folders left
        for k in KEY_FRAMES:
            files = sorted(os.listdir(reference / name / k))
            assert sorted(os.listdir(out / name / k)) == files
            for f in files:
                assert (out / name / k / f).read_bytes() == (reference / name / k / f).read_bytes(), \
                    f"{name}/{k}/{f} differs"
        got = json.loads((out / name / "summary.json").read_text())
        want = json.loads((reference / name / "summary.json").read_text())
        assert [k["name"] for k in got["key_frames"]] == [k["name"] for k in want["key_frames"]]
        for g, w in zip(got["key_frames"], want["key_frames"]):
            assert g["depth_range"] == w["depth_range"] and g["num_rois"] == w["num_rois"]
            assert g["roi_area_share"] == w["roi_area_share"]
        assert got["frames_seen"] == want["frames_seen"] == 7
        assert report_images(out / name / "report.html") == report_images(
            reference / name / "report.html")


def test_find_flights(flights, tmp_path):
    assert [n for n, _ in find_flights([flights])] == list(FLIGHTS)
    assert [n for n, _ in find_flights([flights / "south"])] == ["south"]
    with pytest.raises(ValueError, match="two flights named"):
        find_flights([flights, flights / "north"])
    with pytest.raises(ValueError, match="neither a flight"):
        find_flights([tmp_path])
    with pytest.raises(FileNotFoundError):
        find_flights([tmp_path / "missing"])


def test_identical_to_skysweep_run_despite_a_dying_worker(client, flights, reference, tmp_path,
                                                          fault_marker):
    fault_marker.write_text("0")  # the claiming attempt exits at once, inside the task
    out = tmp_path / "out"
    r = run_flights([flights], out, client=client, full=True, progress=False)
    claimed = [p for p in os.listdir(fault_marker.parent) if p.startswith("crash-once.claimed")]
    assert len(claimed) == 1 and not fault_marker.exists()  # one attempt died
    assert r.key_frames_total == r.key_frames_run == 6 and r.key_frames_skipped == 0
    assert r.retried == -1 or r.retried >= 1  # tasks rescheduled off the dead worker
    assert_same_as_reference(out, reference)

    # A second run does nothing: no task, no file rewritten.
    stamps = {p: os.stat(p).st_mtime_ns for p in out.rglob("*")}
    r2 = run_flights([flights], out, client=client, full=True, progress=False)
    assert r2.key_frames_run == 0 and r2.key_frames_skipped == 6
    assert {p: os.stat(p).st_mtime_ns for p in out.rglob("*")} == stamps

    # A key-frame whose record is missing (its worker died after writing) is redone, and the
    # stale temporary folder of a dead attempt is removed; the result is the same bytes.
    os.remove(out / STATE_DIR / "south" / "000003.json")
    (out / "south" / "000003" / "depth.pfm").write_bytes(b"half-written")
    (out / "south" / ".000004.tmp-99999").mkdir()
    r3 = run_flights([flights], out, client=client, full=True, progress=False)
    assert r3.key_frames_run == 1
    assert_same_as_reference(out, reference)


def test_cli_local_cluster(flights, reference, tmp_path, monkeypatch):
    env = dict(os.environ)
    out = tmp_path / "cli"
    p = subprocess.run([sys.executable, "-m", "skysweep.distributed", "--local", "2",
                        str(flights / "north"), str(flights / "south"), "--out", str(out),
                        "--full"], env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert "6 key-frames (6 run, 0 already done)" in p.stdout
    assert "key-frames" in p.stderr  # the progress bar
    assert_same_as_reference(out, reference)
    # Nothing left to do: no cluster is started and nothing is rewritten.
    stamps = {p: os.stat(p).st_mtime_ns for p in out.rglob("*")}

    def no_cluster(*args, **kwargs):
        raise AssertionError("a cluster was started with nothing to do")

    monkeypatch.setattr(skysweep.distributed, "local_cluster", no_cluster)
    r = run_flights([flights], out, local=2, full=True, progress=False)
    assert r.key_frames_run == 0 and r.key_frames_skipped == 6
    assert {p: os.stat(p).st_mtime_ns for p in out.rglob("*")} == stamps
    bad = subprocess.run([sys.executable, "-m", "skysweep.distributed", "--local", "1",
                          str(tmp_path / "none"), "--out", str(out)], env=env,
                         capture_output=True, text=True, timeout=600)
    assert bad.returncode == 1 and "no such flight folder" in bad.stderr
    shutil.rmtree(out)


@pytest.mark.skipif(not skysweep.HAVE_TORCH, reason="built without LibTorch")
def test_detector_key_frames_identical(client, tmp_path):
    model = skysweep.default_model_path()
    if not model:
        pytest.skip("no shipped detector model")
    flight = tmp_path / "flights" / "town"
    skysweep.synth.write_flight(str(flight), seed=1, frames=5, width=640, height=360,
                                render={"shadows": False, "supersampling": 1})
    # Key-frame tasks run the detector on each key-frame, as `skysweep run --detect-every 1`.
    skysweep_run(flight, tmp_path / "ref", "--threads", "1", "--model", model, "--detect-every", "1")
    r = run_flights([flight], tmp_path / "out", client=client, progress=False, num_threads=1,
                    model_path=model)
    assert r.key_frames_run == 1
    rois = json.loads((tmp_path / "ref" / "000002" / "rois.json").read_text())["rois"]
    assert rois  # the detector found buildings: the selective path ran
    for f in os.listdir(tmp_path / "ref" / "000002"):
        assert (tmp_path / "out" / "town" / "000002" / f).read_bytes() == \
            (tmp_path / "ref" / "000002" / f).read_bytes(), f
