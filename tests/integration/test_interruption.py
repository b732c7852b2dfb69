"""A sweep killed part-way (SIGKILL, no chance to clean up) and rerun loses nothing,
recomputes nothing, and ends with the dataset of an uninterrupted run, bit for bit.

The sweep runs as ``python -m iadsim sweep`` in its own process group with two local worker
processes (the CLI default on two cores).  The grid has four soft cases, which the plan
puts first, and three stiff ones (kappa_hat >= 1e6: ~1e4 Tsit5 steps, 0.3-0.6 s each here,
against milliseconds for a soft one): the kill lands once three chunk files exist, while
the stiff chunks are still being integrated.  The rerun uses one process: where a chunk
runs does not change it.
"""

import hashlib
import os
import re
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from iadsim.sweep import dataset as sweep_dataset
from iadsim.sweep import load, run_sweep
from iadsim.sweep.store import default_directory

SPEC_TOML = textwrap.dedent("""\
    [case]
    preset = "constant-velocity"
    duration_s = 1.0
    [vehicle]
    preset = "paper"
    cmq = "stable"
    [interface]
    eta_hat = 0.5

    [sweep]
    chunk_size = 1
    [[sweep.axis]]
    path = "interface.kappa_hat"
    values = [0.1, 1.0, 10.0, 100.0, 1.0e6, 2.0e6, 4.0e6]
    [sweep.solver]
    solver = "tsit5"
    """)
CASES = 7
#: Kill once this many chunks are stored: soft ones done, the stiff ones in flight.
KILL_AFTER_CHUNKS = 3
START_TIMEOUT_S = 180.0


def sweep_command(spec_path, output, workers):
    return [sys.executable, "-m", "iadsim", "sweep", str(spec_path), "-o", str(output),
            "--workers", str(workers), "--no-progress", "--no-csv"]


def environment():
    return {**os.environ, "OPENBLAS_NUM_THREADS": "1", "JAX_PLATFORMS": "cpu"}


#: Runs argv[1:] (exec: same process) with SIGINT as in a terminal's foreground job.  A
#: process started with SIGINT ignored keeps ignoring it (POSIX; CPython then installs no
#: KeyboardInterrupt handler), and a test worker may have inherited or set SIG_IGN (another
#: test's cluster or pool), which let the sweep run to the end.  (A ``preexec_fn`` would do
#: the same after a fork of this multithreaded JAX process.)
DEFAULT_SIGINT = ("import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); "
                  "os.execv(sys.argv[1], sys.argv[1:])")


def interactive(command):
    return [sys.executable, "-c", DEFAULT_SIGINT, *command]


def chunk_files(output):
    directory = default_directory(output)
    return sorted(directory.glob("chunk-*.npz")) if directory.exists() else []


def fingerprint(paths):
    """name -> (inode, mtime in ns, SHA-256 of the bytes)."""
    out = {}
    for path in paths:
        stat = path.stat()
        out[path.name] = (stat.st_ino, stat.st_mtime_ns,
                          hashlib.sha256(path.read_bytes()).hexdigest())
    return out


def kill_part_way(command, output, sig=signal.SIGKILL):
    process = subprocess.Popen(interactive(command), env=environment(),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               start_new_session=True)
    deadline = time.monotonic() + START_TIMEOUT_S
    try:
        while len(chunk_files(output)) < KILL_AFTER_CHUNKS:
            if process.poll() is not None:
                pytest.fail(f"the sweep ended before it could be killed: rc {process.returncode}\n"
                            f"{process.stderr.read().decode()}")
            if time.monotonic() > deadline:
                pytest.fail("too few chunk files within the start-up timeout")
            time.sleep(0.005)
        os.killpg(process.pid, sig)  # the CLI and its worker processes, as Ctrl-C would
    finally:
        if process.poll() is None:
            try:
                os.killpg(process.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        process.communicate(timeout=120 if sig != signal.SIGKILL else None)
    return process.returncode


def resumed_counts(stdout):
    match = re.search(r"(\d+) cases \((\d+) computed(?:, (\d+) resumed)?\), (\d+) failed", stdout)
    assert match, stdout
    cases, computed, resumed, failed = match.groups()
    return int(cases), int(computed), int(resumed or 0), int(failed)


def test_killed_sweep_resumes_to_the_uninterrupted_dataset(tmp_path, assert_datasets_identical):
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(SPEC_TOML)
    spec = load(spec_path)
    assert spec.size == CASES
    output = tmp_path / "killed" / "sweep.nc"
    output.parent.mkdir()

    returncode = kill_part_way(sweep_command(spec_path, output, workers=2), output)
    assert returncode == -signal.SIGKILL
    survivors = chunk_files(output)
    before = fingerprint(survivors)
    # Interrupted part-way: some chunks but not all, and no dataset yet.
    print(f"chunks that survived the kill: {len(before)} of {CASES}")
    assert KILL_AFTER_CHUNKS <= len(before) < CASES, sorted(before)
    assert not output.exists()
    for path in survivors:  # every surviving chunk is complete and readable
        with np.load(path, allow_pickle=False) as chunk:
            assert chunk["case_index"].shape == (1,)
            assert set(chunk.files) >= set(sweep_dataset.RESULTS)

    rerun = subprocess.run(sweep_command(spec_path, output, workers=1), env=environment(),
                           capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    cases, computed, resumed, failed = resumed_counts(rerun.stdout)
    # Nothing finished was recomputed, nothing was lost.
    assert (cases, resumed, computed, failed) == (CASES, len(before), CASES - len(before), 0)
    assert fingerprint(survivors) == before  # the survivors were not rewritten
    assert len(chunk_files(output)) == CASES

    # The uninterrupted run: in this process, serially, in a fresh store.
    reference_path = tmp_path / "reference" / "sweep.nc"
    dataset, summary = run_sweep(spec, reference_path, workers=1)
    assert summary.complete and summary.computed_cases == CASES
    resumed_dataset = sweep_dataset.read(output)
    assert set(resumed_dataset["status"].values) == {"success"}
    assert_datasets_identical(sweep_dataset.read(reference_path), resumed_dataset)


def test_ctrl_c_keeps_the_finished_chunks_and_says_so(tmp_path):
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(SPEC_TOML)
    output = tmp_path / "sweep.nc"
    command = sweep_command(spec_path, output, workers=2)
    process = subprocess.Popen(interactive(command), env=environment(),
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               start_new_session=True)
    deadline = time.monotonic() + START_TIMEOUT_S
    while len(chunk_files(output)) < KILL_AFTER_CHUNKS:
        assert process.poll() is None, process.stderr.read().decode()
        assert time.monotonic() < deadline, "too few chunk files within the start-up timeout"
        time.sleep(0.005)
    os.killpg(process.pid, signal.SIGINT)  # Ctrl-C: the whole foreground group
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr.decode()
    kept = len(chunk_files(output))  # one case per chunk
    message = re.search(r"interrupted; (\d+) of (\d+) cases are kept in (\S+):",
                        stderr.decode())
    assert message, stderr.decode()
    assert (int(message.group(1)), int(message.group(2))) == (kept, CASES)
    assert "Traceback" not in stderr.decode() and not output.exists()
    rerun = subprocess.run(sweep_command(spec_path, output, workers=1), env=environment(),
                           capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert resumed_counts(rerun.stdout) == (CASES, CASES - kept, kept, 0)


def test_a_wait_on_a_runner_closed_with_cancel_ends_instead_of_hanging():
    """A running chunk whose future will never finish once its runner is closed with cancel
    (a process pool whose workers died of the same Ctrl-C): ``as_completed`` keeps waiting
    while the runner is open, and raises ``CancelledError`` within a poll once it is closed
    (a map thread of ``iadsim reproduce`` waiting for ever kept the process from exiting)."""
    import threading
    import time
    from concurrent.futures import CancelledError

    from iadsim.sweep.distributed import ThreadRunner

    release = threading.Event()
    runner = ThreadRunner(1)
    outcome = {}

    def consume():
        try:
            outcome["results"] = list(runner.as_completed([runner.submit(release.wait, 60)]))
        except CancelledError as error:
            outcome["error"] = error
            outcome["at"] = time.perf_counter()

    waiter = threading.Thread(target=consume)
    waiter.start()
    time.sleep(4 * runner.POLL_S)
    assert waiter.is_alive() and not outcome  # open: still waiting for the chunk
    closed = time.perf_counter()
    runner.close(cancel=True)
    waiter.join(timeout=20 * runner.POLL_S)
    release.set()  # (lets the chunk's thread end)
    assert not waiter.is_alive()
    assert "runner was closed with 1 chunk(s) unfinished" in str(outcome["error"])
    assert outcome["at"] - closed < 4 * runner.POLL_S
