"""Ctrl-C: SIGINT sent to a process in a long run ends the run within a second, raises
KeyboardInterrupt and leaves no output (the directory is not created, no staging directory
is left beside it)."""

import signal
import subprocess
import sys
import time

# The child restores Python's own SIGINT handler first: a process started in the background by
# a shell without job control (`(cmd &)`, as a CI script may be) inherits SIGINT ignored, and
# Python keeps an inherited SIG_IGN, so the signal would never reach the run (seen 18 Dec: the
# run then finished, exit 0). What is tested is the bindings' response to Python's handler.
CHILD = r"""
import signal, sys, time, saltation
signal.signal(signal.SIGINT, signal.default_int_handler)
scene = saltation.Scene.from_toml(sys.argv[1]).with_(
    {"duration": 10000.0, "collision.beta_max": 1.0})
print("running", flush=True)
try:
    saltation.run(scene, out=sys.argv[2])
except KeyboardInterrupt:
    print("interrupted", time.time(), flush=True)
    sys.exit(130)
print("finished", flush=True)
"""


def test_sigint_ends_a_long_run_within_a_second_and_leaves_no_output(root, tmp_path):
    out = tmp_path / "out"
    p = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(root / "scenes/paper-multi.toml"), str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "running"
        time.sleep(1.5)  # well inside the run (30 grains x 10^4 s: about 15 s on 18 Dec)
        assert p.poll() is None
        sent = time.time()
        p.send_signal(signal.SIGINT)
        stdout, stderr = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, stderr
    word, at = stdout.split()
    assert word == "interrupted"
    latency = float(at) - sent
    print(f"KeyboardInterrupt {latency:.3f} s after SIGINT")
    # The run checks between windows (5 ms of simulated time); the caller polls every 50 ms.
    assert latency < 1.0, latency
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [], list(tmp_path.iterdir())
