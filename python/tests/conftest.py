import os
import shutil
import subprocess

import pytest

# Small flights: 7 frames of 160x96 (three key-frames each), no shadows, no supersampling.
FLIGHT_ARGS = ["--frames", "7", "--width", "160", "--height", "96", "--no-shadows",
               "--supersampling", "1"]


def skysweep_binary():
    b = os.environ.get("SKYSWEEP_BINARY")
    if b and os.path.exists(b):
        return b
    b = shutil.which("skysweep")
    if b is None:
        pytest.skip("the skysweep binary was not found (set SKYSWEEP_BINARY)")
    return b


def synth_flight(out_dir, seed):
    subprocess.run([skysweep_binary(), "synth", "flight", *FLIGHT_ARGS, "--seed", str(seed),
                    "--out", str(out_dir)], check=True, stdout=subprocess.DEVNULL)
    return out_dir


def skysweep_run(flight, out_dir, *extra):
    subprocess.run([skysweep_binary(), "run", "--sparse", str(flight / "sparse"), "--images",
                    str(flight / "images"), "--out", str(out_dir), *extra],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return out_dir


@pytest.fixture(scope="session")
def flight(tmp_path_factory):
    return synth_flight(tmp_path_factory.mktemp("flight") / "strip", seed=5)
